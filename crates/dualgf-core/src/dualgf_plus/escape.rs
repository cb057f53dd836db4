//! The escape's parts: the follower of the support field's level sets, its options and the
//! headings a circling follower weighs.

use super::*;

/// Headings a circling follower's lookahead weighs, as angles from the target's direction
/// towards the boundary's normal: every 45°.
pub(super) const RAY_HEADINGS: usize = 8;

/// An option the lookahead weighs for a follower.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Choice {
    /// Go on along the committed direction.
    Keep,
    /// Turn round.
    Turn,
    /// Leave the boundary for the nominal step.
    Leave,
    /// Hold the `k`-th of the [`RAY_HEADINGS`] headings ([`ray_heading`]).
    Ray(usize),
}

/// The options of a circling follower: going on, or one of the headings.
pub(super) const RAY_CHOICES: [Choice; RAY_HEADINGS + 1] = {
    let mut choices = [Choice::Keep; RAY_HEADINGS + 1];
    let mut k = 0;
    while k < RAY_HEADINGS {
        choices[k + 1] = Choice::Ray(k);
        k += 1;
    }
    choices
};

/// The `k`-th of [`RAY_HEADINGS`] unit headings in the plane of the target's direction `u`
/// and the boundary normal `n`: `cos θ u + sin θ w`, `θ = 2πk / RAY_HEADINGS`, `w` the unit
/// part of `n` orthogonal to `u` (or a fixed axis when `n` is parallel to `u` or absent).
pub(super) fn ray_heading(k: usize, g_tar: &[f32], normal: &[f32], out: &mut [f32], w: &mut [f32]) {
    let norm = g_tar.iter().map(|g| g * g).sum::<f32>().sqrt();
    if norm.is_nan() || norm <= ZERO_GRADIENT {
        out.fill(0.0);
        return;
    }
    // `out` holds u until it is turned by θ.
    out.iter_mut().zip(g_tar).for_each(|(u, g)| *u = g / norm);
    unit_tangent(normal, out, w);
    let theta = std::f32::consts::TAU * k as f32 / RAY_HEADINGS as f32;
    let (sin, cos) = theta.sin_cos();
    out.iter_mut()
        .zip(w.iter())
        .for_each(|(u, b)| *u = cos * *u + sin * b);
}

/// One environment's escape state.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Follow {
    /// The committed direction of motion (unit), carried from step to step.
    pub(super) direction: Vec<f32>,
    /// `L` at the stall.
    pub(super) start_log_density: f32,
    /// Steps since the stall or the last turn.
    pub(super) steps: usize,
    /// Steps before the next turn.
    pub(super) timeout: usize,
    /// Started at this step, its side not yet chosen by the lookahead.
    pub(super) fresh: bool,
    /// Agent parts of the last up to `W_o + 1` states while following, oldest first.
    pub(super) trail: VecDeque<Vec<f32>>,
    /// Holding the fixed heading `direction` instead of following a level set.
    pub(super) heading: bool,
    /// Found circling: the lookahead weighs headings at its next call.
    pub(super) circled: bool,
}

impl Follow {
    /// The course it steers.
    pub(super) fn course(&self) -> Course<'_> {
        if self.heading {
            Course::Heading(&self.direction)
        } else {
            Course::Follow(&self.direction)
        }
    }

    /// Records the agent part `x` and says whether the follower is circling: over its last
    /// `W_o` steps it moved less than `ρ_o` of their path length.
    pub(super) fn circling(&mut self, x: &[f32], escape: Escape) -> bool {
        if escape.circling_window == 0 {
            return false;
        }
        let mut oldest = if self.trail.len() > escape.circling_window {
            self.trail.pop_front().expect("a full trail")
        } else {
            Vec::with_capacity(x.len())
        };
        oldest.clear();
        oldest.extend_from_slice(x);
        self.trail.push_back(oldest);
        if self.trail.len() <= escape.circling_window {
            return false;
        }
        let gap = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| (p - q) * (p - q))
                .sum::<f32>()
                .sqrt()
        };
        let path: f32 = self
            .trail
            .iter()
            .zip(self.trail.iter().skip(1))
            .map(|(a, b)| gap(a, b))
            .sum();
        let net = gap(&self.trail[0], &self.trail[self.trail.len() - 1]);
        path > 0.0 && net < escape.circling_ratio * path
    }
}

//! DualGF+: a planner that reads only the two fields, neither collides nor stalls (ours; it
//! addresses the paper's own limits, App. D.6's local minima and D.7's unstable λ, and the
//! exploration it names as future work, §7).
//!
//! Per environment and step, with `g_tar`, `g_sup` at noise level `t` (`s = σ(t)`), all in
//! normalised units, and the step length `ε = v_max·Δt / scale`:
//!
//! ```text
//! 1. boundary  m = ‖g_sup‖, n = g_sup / m,  u = r⁻¹(s·m),  d̂ = s·u       (clearance estimate)
//! 2. settle    if σ²‖g_tar‖ ≤ ε: Δ = σ² g_tar                           (Tweedie, as DualGF's Settle)
//! 3. nominal   Δ = ε · (g_tar + λ g_sup) / ‖·‖                          (Eq. 8, λ by its rule)
//! 4. stall     L_t = Σ ½⟨g_tar(s_k) + g_tar(s_{k+1}), s_{k+1} − s_k⟩   (≈ log p_tar(s_t) − log p_tar(s_0))
//!              stalled ⇔ L_t − L_{t−W} < ρ · ‖g_tar‖ · ε · W  and  d̂ < d_near
//! 5. escape    follow the support field's level set: Δ = ε (√(1−c²) τ + c n),
//!              τ the committed tangent, c = clip(k (d_f − d̂)/ε, ±0.7);
//!              leave when L > L_stall + margin and ⟨g_tar, n⟩ > 0; flip τ after a timeout;
//!              side: τ = ±(g_tar's tangent part), the sign the target leans to, or (with
//!              a lookahead K) the option whose imagined K-step rollout on the fields gains
//!              most L: a side at the stall, then every W steps go on / turn / leave;
//!              circling  ‖x_t − x_{t−W_o}‖ < ρ_o Σ‖x_{k+1} − x_k‖ while following: go on, or
//!              hold one of 8 headings cos θ u + sin θ w for K steps (u = ĝ_tar, w ⊥ u in
//!              span(u, n)), whichever imagined rollout gains most L
//! 6. barrier   if ⟨n, Δ⟩ < −α (d̂ − d_safe): set ⟨n, Δ⟩ to that bound and refill the
//!              tangential part to length ε                              (a control barrier function)
//! ```
//!
//! **The clearance estimate.** The support density is uniform over the free space `F` of the
//! agent part (App. A, D.8); smoothed by the noise, `p_t = 1_F / |F| * N(0, s² I)`. Near one
//! face of `F`'s boundary, at signed distance `d` (positive inside `F`) and far from the
//! others, the convolution factorises along the face's normal `n` in any dimension:
//! `p_t ∝ Φ(d / s)`, so `∇ log p_t = n · φ(u) / (s Φ(u))` with `u = d / s`. The inverse
//! Mills ratio `r(u) = φ(u) / Φ(u)` falls monotonically from `+∞` to 0, so the score's
//! magnitude gives `d̂ = s · r⁻¹(s ‖g_sup‖)` and its direction the normal. Between two faces
//! (a gap, a corner) the magnitudes partly cancel or add; the estimate is then only a
//! local reading, which is what the safety margin `d_safe` absorbs.
//!
//! **The lookahead.** Which way round an obstacle is shorter is not visible in the fields at
//! the stall: the target's tangential lean points to the side nearer the goal's direction,
//! which in a pocket or along the arena wall is often the long way. With a lookahead of K
//! steps, a new stall rolls the follower out on the fields alone for K steps to each side
//! (imagined states: the fields are evaluated there, nothing is simulated), leaving the
//! boundary by the same rule as the real follower and then following the nominal step, and
//! keeps the side whose imagined path gains more target log-density `Σ ⟨g_tar, Δ⟩`. Every W
//! steps of following, going on, turning round and leaving are weighed the same way; after
//! leaving, no stall is detected for W steps.
//!
//! **Circling.** Where two boundaries are close (a narrow pocket between a box and a wall,
//! the mouth of a narrow passage), the smoothed support density has a local maximum and the
//! level set the follower keeps is a small closed curve round it: the follower circles in
//! place until the episode ends, and turning round only circles the other way. It is seen
//! from the agent's own trail: over the last `W_o` steps of following, a net displacement
//! below `ρ_o` of the path length. The lookahead then weighs going on against holding a
//! fixed heading for K steps, with the barrier still applying (so a heading slides along a
//! boundary instead of circling it), for 8 headings in the plane of the target direction
//! and the boundary normal (in any state dimension), and the one that gains most `L` is
//! held (its reviews every W steps, as a follower's, may still leave or turn it); then the
//! nominal step takes over, with no new stall for W steps.
//!
//! Everything reads the fields alone: no geometry, no collision model, any state
//! dimension. Each step evaluates each field once, as DualGF does; with the lookahead on, a
//! decision costs K − 1 evaluations of two (a new stall), three (a review) or nine
//! (circling) rows more: the first imagined step is the real state, whose fields the step
//! has read ([`DualGfPlusState::evaluations`] counts them).

use std::collections::VecDeque;

use dualgf_sim::interrupt::Watch;
use nalgebra::{DVectorView, DVectorViewMut};
use rayon::prelude::*;

use crate::FieldPair;
use crate::dualgf::{
    DualGfConfig, DualGfState, StepNorm, ZERO_GRADIENT, dual_step_with, settle_step,
};

/// The barrier's settings: the step never enters the layer `d̂ < d_safe` faster than the
/// rate `α` allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier {
    /// `d_safe`, in units of the noise's standard deviation `s`.
    pub safe_clearance: f32,
    /// `α ∈ (0, 1]`: the fraction of the remaining clearance a step may use.
    pub rate: f32,
    /// `k`: 0 reads one boundary from the whole support score; `k > 0` reads the agent part
    /// as consecutive objects of `k` entries (a ball's position) and bounds each object's
    /// step by the boundary its own part of the score shows (see [`apply_object_barriers`]).
    pub object_dim: usize,
}

impl Barrier {
    /// The least `⟨n, dir⟩` a unit step `dir` may have at clearance `d̂`:
    /// `⟨n, Δ⟩ ≥ −α (d̂ − d_safe)` with `Δ = ε·dir` (`d_safe` in units of `s`).
    fn bound(&self, clearance: f32, config: &DualGfPlusConfig) -> f32 {
        -self.rate * (clearance - self.safe_clearance * config.noise_std) / config.step_length
    }
}

/// The escape's settings: stall detection and the boundary follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Escape {
    /// `W`: steps over which progress of the target log-density is measured.
    pub window: usize,
    /// `ρ`: progress below this fraction of a straight run's (`‖g_tar‖·ε·W`) is a stall.
    pub min_progress: f32,
    /// `d_near` (units of `s`): a stall counts only this close to a boundary.
    pub near_boundary: f32,
    /// `d_f` (units of `s`): the clearance the follower keeps.
    pub follow_clearance: f32,
    /// `k`: gain of the follower's pull towards `d_f`.
    pub follow_gain: f32,
    /// Steps of following after which the follower turns around (doubling each time).
    pub timeout: usize,
    /// The follower leaves once the target log-density is this far above its value at
    /// the stall.
    pub exit_margin: f32,
    /// `K`: steps of the imagined rollouts that choose the follower's side and course (0:
    /// the side the target leans to, and no reviews).
    pub lookahead: usize,
    /// `W_o` (0: off; needs the lookahead): a follower whose last `W_o` steps moved it
    /// less than `ρ_o` of their path length is circling a closed level set, and the
    /// lookahead weighs going on against holding one of [`RAY_HEADINGS`] headings.
    pub circling_window: usize,
    /// `ρ_o`: the net displacement over `W_o` steps, as a fraction of their path length,
    /// below which the follower is circling.
    pub circling_ratio: f32,
}

/// Headings a circling follower's lookahead weighs, as angles from the target's direction
/// towards the boundary's normal: every 45°.
const RAY_HEADINGS: usize = 8;

/// How a step is chosen before the barrier.
#[derive(Debug, Clone, Copy)]
enum Course<'a> {
    /// The nominal dual step.
    Nominal,
    /// Along the support field's level set at the clearance `d_f`, on the side of the
    /// committed direction.
    Follow(&'a [f32]),
    /// The fixed heading `direction`.
    Heading(&'a [f32]),
}

/// Settings of DualGF+.
#[derive(Debug, Clone, PartialEq)]
pub struct DualGfPlusConfig {
    /// The nominal dual step: `v_max`, λ and its rule, and the settling step.
    pub dual: DualGfConfig,
    /// `s = σ(t)` of the fields' noise level, normalised units.
    pub noise_std: f32,
    /// `ε = v_max·Δt / scale`: one full step in normalised units.
    pub step_length: f32,
    /// The safety-aware step, if on.
    pub barrier: Option<Barrier>,
    /// Stall detection and escape, if on.
    pub escape: Option<Escape>,
}

/// What a step did, as bit flags (recorded per step and environment).
pub mod mode {
    /// The settling step (Tweedie's).
    pub const SETTLE: u8 = 1;
    /// The barrier changed the step.
    pub const BARRIER: u8 = 2;
    /// The boundary follower chose the step.
    pub const FOLLOW: u8 = 4;
    /// The follower was found circling this step.
    pub const CIRCLING: u8 = 8;
    /// The escape held a fixed heading (with [`FOLLOW`]).
    pub const HEADING: u8 = 16;
}

/// The factor `c` of the follower's normal component is clipped to `±MAX_NORMAL_SHARE`, so
/// that it always moves along the boundary too.
const MAX_NORMAL_SHARE: f32 = 0.7;
/// Range of `u = d̂ / s` the estimate returns; above `U_FAR` the boundary is out of the
/// field's reach (`r(4) ≈ 1.3e-4`), below `U_DEEP` the state is well inside an obstacle.
const U_FAR: f64 = 4.0;
const U_DEEP: f64 = -8.0;

/// `r(u) = φ(u) / Φ(u)`, the inverse Mills ratio, accurate for `u ∈ [−8, 8]`.
pub fn mills_ratio(u: f64) -> f64 {
    let pdf = (-0.5 * u * u).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let cdf = 0.5 * libm::erfc(-u / std::f64::consts::SQRT_2);
    pdf / cdf
}

/// `u = r⁻¹(ratio)`, clipped to `[U_DEEP, U_FAR]`.
///
/// Newton's method on `log r(u) = log ratio` (`(log r)′ = −(u + r) < 0`, so `log r` is
/// monotone and the step is always defined), kept inside a bisection bracket: a step that
/// would leave the bracket bisects instead. It converges in about five iterations where a
/// plain bisection to the same precision takes 48 (each one an `erfc`); the lookahead
/// reads the clearance on every imagined state, so this is most of the planner's own work.
pub fn inverse_mills_ratio(ratio: f64) -> f64 {
    if ratio.is_nan() || ratio <= mills_ratio(U_FAR) {
        return U_FAR;
    }
    if ratio >= mills_ratio(U_DEEP) {
        return U_DEEP;
    }
    let target = ratio.ln();
    let (mut lo, mut hi) = (U_DEEP, U_FAR);
    let mut u = 0.0;
    for _ in 0..MAX_NEWTON_STEPS {
        let r = mills_ratio(u);
        if r > ratio {
            lo = u;
        } else {
            hi = u;
        }
        let next = u + (r.ln() - target) / (u + r);
        let next = if next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
        if (next - u).abs() <= NEWTON_TOLERANCE * (1.0 + u.abs()) {
            return next;
        }
        u = next;
    }
    u
}

/// Iteration cap and relative step tolerance of [`inverse_mills_ratio`] (the cap is never
/// reached on `[U_DEEP, U_FAR]`; tested).
const MAX_NEWTON_STEPS: usize = 64;
const NEWTON_TOLERANCE: f64 = 1e-13;

/// The boundary read from a support score: the estimated clearance `d̂` (normalised units)
/// and writes the unit normal into `normal` (zero when the score vanishes: no boundary in
/// reach).
pub fn boundary_estimate(g_sup: &[f32], noise_std: f32, normal: &mut [f32]) -> f32 {
    let magnitude = g_sup.iter().map(|g| g * g).sum::<f32>().sqrt();
    if !(magnitude > ZERO_GRADIENT && magnitude.is_finite()) {
        normal.fill(0.0);
        return noise_std * U_FAR as f32;
    }
    for (n, g) in normal.iter_mut().zip(g_sup) {
        *n = g / magnitude;
    }
    let u = inverse_mills_ratio(f64::from(noise_std) * f64::from(magnitude));
    noise_std * u as f32
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Writes the unit part of `v` orthogonal to the unit vector `n` into `out`; when it
/// vanishes, the part of the coordinate axis most orthogonal to `n` (a fixed rule, so runs
/// repeat). Returns `false` only if `n` spans everything (dimension 1).
fn unit_tangent(v: &[f32], n: &[f32], out: &mut [f32]) -> bool {
    out.copy_from_slice(v);
    if project_to_unit_tangent(n, out) {
        return true;
    }
    let axis = (0..n.len())
        .min_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()))
        .unwrap_or(0);
    out.fill(0.0);
    out[axis] = 1.0;
    project_to_unit_tangent(n, out)
}

/// Removes from `v` its part along the unit vector `n` and normalises it, in place;
/// `false` (and `v` left unnormalised) when nothing is left.
fn project_to_unit_tangent(n: &[f32], v: &mut [f32]) -> bool {
    let along = dot(v, n);
    for (x, m) in v.iter_mut().zip(n) {
        *x -= along * m;
    }
    let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if norm > 1e-6 {
        v.iter_mut().for_each(|x| *x /= norm);
        true
    } else {
        false
    }
}

/// The barrier (step 6): returns whether it changed the unit direction `dir`.
fn apply_barrier(
    barrier: Barrier,
    clearance: f32,
    normal: &[f32],
    config: &DualGfPlusConfig,
    tangent: &mut [f32],
    dir: &mut [f32],
) -> bool {
    let bound = barrier.bound(clearance, config);
    let along = dot(normal, dir);
    if along >= bound || normal.iter().all(|n| *n == 0.0) {
        return false;
    }
    let c = bound.clamp(-1.0, 1.0);
    let has_tangent = unit_tangent(dir, normal, tangent);
    let share = if has_tangent {
        (1.0 - c * c).max(0.0).sqrt()
    } else {
        0.0
    };
    for ((d, t), n) in dir.iter_mut().zip(tangent.iter()).zip(normal) {
        *d = share * t + c * n;
    }
    true
}

/// The barrier read per object (`k = object_dim > 0`): for each object `o`, its part of the
/// support score gives a clearance `d̂_o` and a normal `n_o` as the whole score does, and its
/// part of the step is held to `⟨n_o, Δ_o⟩ ≥ −α (d̂_o − d_safe)` by adding the missing
/// normal component. The whole step is then shortened to at most `ε`. Returns whether it
/// changed `dir`.
///
/// Why per object: many objects near boundaries at once (a crowd of balls) add their parts
/// of the score, so the whole score's magnitude reads a boundary far nearer than any one
/// object's (√m nearer for m equal contacts), and the whole-state barrier pushes every
/// crowd apart. Each object's own part reads its own nearest boundary.
fn apply_object_barriers(
    barrier: Barrier,
    g_sup: &[f32],
    config: &DualGfPlusConfig,
    normal: &mut [f32],
    dir: &mut [f32],
    step_norm: StepNorm,
) -> bool {
    let k = barrier.object_dim;
    let mut changed = false;
    for ((g, n), d) in g_sup
        .chunks_exact(k)
        .zip(normal.chunks_exact_mut(k))
        .zip(dir.chunks_exact_mut(k))
    {
        let bound = barrier.bound(boundary_estimate(g, config.noise_std, n), config);
        let along = dot(n, d);
        if along < bound && n.iter().any(|x| *x != 0.0) {
            d.iter_mut()
                .zip(n.iter())
                .for_each(|(x, m)| *x += (bound - along) * m);
            changed = true;
        }
    }
    // The raised normal parts may lengthen the step past the controller's unit.
    let norm = step_norm.length(dir);
    if norm > 1.0 {
        dir.iter_mut().for_each(|x| *x /= norm);
    }
    changed
}

/// The unit direction of a step into `scratch.dir` (the normal already in `scratch.normal`,
/// read from `g_sup` with the clearance `clearance`): the follower's along `following` (its
/// committed direction) or the nominal dual step, then the barrier. Returns the [`mode`]
/// flags it set.
fn step_direction(
    config: &DualGfPlusConfig,
    g_tar: &[f32],
    g_sup: &[f32],
    lambda: f32,
    course: Course<'_>,
    clearance: f32,
    scratch: &mut Scratch,
) -> u8 {
    let Scratch {
        normal,
        dir,
        tangent,
    } = scratch;
    let mut flags = 0;
    match course {
        Course::Heading(direction) => {
            dir.copy_from_slice(direction);
            flags |= mode::FOLLOW | mode::HEADING;
        }
        Course::Follow(direction) => {
            let escape = config.escape.expect("following needs the escape settings");
            unit_tangent(direction, normal, tangent);
            let c = (escape.follow_gain * (escape.follow_clearance * config.noise_std - clearance)
                / config.step_length)
                .clamp(-MAX_NORMAL_SHARE, MAX_NORMAL_SHARE);
            let share = (1.0 - c * c).sqrt();
            for ((d, t), n) in dir.iter_mut().zip(tangent.iter()).zip(normal.iter()) {
                *d = share * t + c * n;
            }
            flags |= mode::FOLLOW;
        }
        Course::Nominal => {
            let sup = config.dual.uses_support().then_some(g_sup);
            dual_step_with(g_tar, sup, lambda, 1.0, config.dual.step_norm, dir);
        }
    }
    if let Some(barrier) = config.barrier
        && dir.iter().any(|d| *d != 0.0)
    {
        let changed = if barrier.object_dim > 0 {
            // The whole-state normal is not needed after this step: reuse it as scratch.
            apply_object_barriers(barrier, g_sup, config, normal, dir, config.dual.step_norm)
        } else {
            apply_barrier(barrier, clearance, normal, config, tangent, dir)
        };
        if changed {
            flags |= mode::BARRIER;
        }
    }
    flags
}

/// The velocity command `v_max · dir` (SI) of a unit direction.
fn write_command(dir: &[f32], v_max: f32, action: &mut [f32]) {
    let da = dir.len();
    let mut a = DVectorViewMut::from_slice(action, da);
    a.copy_from(&DVectorView::from_slice(dir, da));
    a.scale_mut(v_max);
}

/// An option the lookahead weighs for a follower.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Choice {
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
const RAY_CHOICES: [Choice; RAY_HEADINGS + 1] = {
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
fn ray_heading(k: usize, g_tar: &[f32], normal: &[f32], out: &mut [f32], w: &mut [f32]) {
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
struct Follow {
    /// The committed direction of motion (unit), carried from step to step.
    direction: Vec<f32>,
    /// `L` at the stall.
    start_log_density: f32,
    /// Steps since the stall or the last turn.
    steps: usize,
    /// Steps before the next turn.
    timeout: usize,
    /// Started at this step, its side not yet chosen by the lookahead.
    fresh: bool,
    /// Agent parts of the last up to `W_o + 1` states while following, oldest first.
    trail: VecDeque<Vec<f32>>,
    /// Holding the fixed heading `direction` instead of following a level set.
    heading: bool,
    /// Found circling: the lookahead weighs headings at its next call.
    circled: bool,
}

impl Follow {
    /// The course it steers.
    fn course(&self) -> Course<'_> {
        if self.heading {
            Course::Heading(&self.direction)
        } else {
            Course::Follow(&self.direction)
        }
    }

    /// Records the agent part `x` and says whether the follower is circling: over its last
    /// `W_o` steps it moved less than `ρ_o` of their path length.
    fn circling(&mut self, x: &[f32], escape: Escape) -> bool {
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

/// Batches from this size on plan their environments over rayon's pool (each is planned
/// the same way either way, so the results do not change).
const PARALLEL_MIN_BATCH: usize = 256;

/// Scratch vectors of one environment's step, reused across environments.
struct Scratch {
    normal: Vec<f32>,
    dir: Vec<f32>,
    tangent: Vec<f32>,
}

impl Scratch {
    fn new(da: usize) -> Self {
        Scratch {
            normal: vec![0.0; da],
            dir: vec![0.0; da],
            tangent: vec![0.0; da],
        }
    }
}

/// What one environment's step reads: its fields, `L_t`, `L_{t−W}` once the window is full,
/// and its λ.
struct EnvStep<'a> {
    agent: &'a [f32],
    g_tar: &'a [f32],
    g_sup: &'a [f32],
    log_density: f32,
    window_start: Option<f32>,
    lambda: f32,
}

impl EnvStep<'_> {
    /// Plans this environment's step into `action` (SI); returns its [`mode`] flags.
    fn plan(
        &self,
        config: &DualGfPlusConfig,
        follow: &mut Option<Follow>,
        cooldown: &mut usize,
        action: &mut [f32],
        scratch: &mut Scratch,
    ) -> u8 {
        let (gt, gs) = (self.g_tar, self.g_sup);
        let clearance = boundary_estimate(gs, config.noise_std, &mut scratch.normal);
        if let Some(settle) = config.dual.settle
            && settle_step(gt, settle, &config.dual, action)
        {
            *follow = None;
            return mode::SETTLE;
        }
        let mut flags = 0;
        let target_norm = gt.iter().map(|g| g * g).sum::<f32>().sqrt();
        if let Some(escape) = config.escape {
            flags |= self.leave_or_turn(follow, escape, &scratch.normal, cooldown);
            if *cooldown == 0 {
                self.detect_stall(
                    follow,
                    escape,
                    clearance,
                    target_norm,
                    &scratch.normal,
                    config,
                );
            }
        }
        let course = follow.as_ref().map_or(Course::Nominal, Follow::course);
        flags |= step_direction(config, gt, gs, self.lambda, course, clearance, scratch);
        if let Some(follow) = follow
            && !follow.heading
        {
            follow.direction.copy_from_slice(&scratch.dir);
        }
        write_command(&scratch.dir, config.dual.v_max, action);
        flags
    }

    fn detect_stall(
        &self,
        follow: &mut Option<Follow>,
        escape: Escape,
        clearance: f32,
        target_norm: f32,
        normal: &[f32],
        config: &DualGfPlusConfig,
    ) {
        // The window is full once W steps have been taken since the start.
        let Some(window_start) = self.window_start else {
            return;
        };
        if follow.is_some() || target_norm <= ZERO_GRADIENT {
            return;
        }
        let progress = self.log_density - window_start;
        let straight = target_norm * config.step_length * escape.window as f32;
        let near = clearance < escape.near_boundary * config.noise_std;
        if progress < escape.min_progress * straight && near {
            let mut direction = vec![0.0; self.g_tar.len()];
            unit_tangent(self.g_tar, normal, &mut direction);
            *follow = Some(Follow {
                direction,
                start_log_density: self.log_density,
                steps: 0,
                timeout: escape.timeout,
                fresh: escape.lookahead > 0,
                trail: VecDeque::new(),
                heading: false,
                circled: false,
            });
        }
    }

    /// Ends, turns or keeps the follower; returns [`mode::CIRCLING`] when it was found
    /// circling (the lookahead then weighs headings), else 0.
    fn leave_or_turn(
        &self,
        follow: &mut Option<Follow>,
        escape: Escape,
        normal: &[f32],
        cooldown: &mut usize,
    ) -> u8 {
        let Some(current) = follow else {
            return 0;
        };
        let gained = self.log_density > current.start_log_density + escape.exit_margin;
        if gained && dot(self.g_tar, normal) > 0.0 {
            *follow = None;
            return 0;
        }
        current.steps += 1;
        if current.heading {
            // A heading is held for the K steps the lookahead weighed it over, then the
            // nominal step takes over, with no new stall until the window has refilled.
            if current.steps > escape.lookahead {
                *follow = None;
                // This step and the next W (the count falls after each planned step).
                *cooldown = escape.window + 1;
            }
            return 0;
        }
        if current.circling(self.agent, escape) {
            current.trail.clear();
            current.circled = true;
            return mode::CIRCLING;
        }
        if current.steps > current.timeout {
            current.direction.iter_mut().for_each(|d| *d = -*d);
            current.steps = 0;
            current.timeout *= 2;
        }
        0
    }
}

/// The per-environment state of DualGF+ across an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct DualGfPlusState {
    /// λ and the support sum of the nominal dual step.
    pub dual: DualGfState,
    /// `L_t` per environment: the target log-density gained since the start.
    pub log_density: Vec<f32>,
    /// What each environment's last step did ([`mode`] flags).
    pub modes: Vec<u8>,
    /// Field rows the last step evaluated beyond the batch's own (the lookahead's imagined
    /// states).
    pub evaluations: usize,
    /// Steps during which no stall is detected, per environment (after the lookahead left a
    /// boundary).
    cooldown: Vec<usize>,
    /// `L` of the last `W + 1` steps, oldest first (the stall window).
    history: VecDeque<Vec<f32>>,
    previous: Option<(Vec<f32>, Vec<f32>)>,
    follow: Vec<Option<Follow>>,
}

impl DualGfPlusConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), String> {
        self.dual.validate()?;
        // The follower and the whole-state barrier refill a step to Euclidean length ε.
        let per_object = self.barrier.is_none_or(|b| b.object_dim > 0);
        if self.dual.step_norm != StepNorm::Euclidean && (self.escape.is_some() || !per_object) {
            return Err(
                "DualGF+ with the step norm 'inf' needs the escape off and, if the \
                 barrier is on, the per-object barrier (object_dim > 0)"
                    .into(),
            );
        }
        let mut checks = vec![
            ("noise_std", self.noise_std, self.noise_std > 0.0),
            ("step_length", self.step_length, self.step_length > 0.0),
        ];
        if let Some(b) = self.barrier {
            checks.push(("safe_clearance", b.safe_clearance, b.safe_clearance >= 0.0));
            checks.push(("barrier_rate", b.rate, b.rate > 0.0 && b.rate <= 1.0));
        }
        if let Some(e) = self.escape {
            checks.extend([
                ("stall_progress", e.min_progress, e.min_progress >= 0.0),
                ("near_boundary", e.near_boundary, e.near_boundary > 0.0),
                (
                    "follow_clearance",
                    e.follow_clearance,
                    e.follow_clearance >= 0.0,
                ),
                ("follow_gain", e.follow_gain, e.follow_gain >= 0.0),
                ("exit_margin", e.exit_margin, true),
                (
                    "circling_ratio",
                    e.circling_ratio,
                    e.circling_ratio > 0.0 && e.circling_ratio <= 1.0,
                ),
            ]);
            if e.window == 0 || e.timeout == 0 {
                return Err("stall_window and follow_timeout must be at least 1".into());
            }
            if e.circling_window > 0 && e.lookahead == 0 {
                return Err(
                    "circling_window needs a lookahead (the headings are weighed by it)".into(),
                );
            }
        }
        for (name, value, ok) in checks {
            if !value.is_finite() || !ok {
                return Err(format!("{name} = {value} is out of range"));
            }
        }
        Ok(())
    }
}

impl DualGfPlusState {
    /// The start of an episode in `batch` environments.
    pub fn new(config: &DualGfPlusConfig, batch: usize) -> Self {
        DualGfPlusState {
            dual: DualGfState::new(&config.dual, batch),
            log_density: vec![0.0; batch],
            modes: vec![0; batch],
            evaluations: 0,
            cooldown: vec![0; batch],
            history: VecDeque::new(),
            previous: None,
            follow: vec![None; batch],
        }
    }

    /// Plans one step for every environment from the fields at the current states, whose
    /// agent parts are `agent` (`B × d_a`); writes velocity commands (SI) into `actions`.
    pub fn plan(
        &mut self,
        config: &DualGfPlusConfig,
        g_tar: &[f32],
        g_sup: &[f32],
        agent: &[f32],
        actions: &mut [f32],
    ) {
        let b = self.log_density.len();
        let da = g_tar.len() / b;
        // L_t: the trapezoid rule along the states actually reached.
        if let Some((g_prev, x_prev)) = &self.previous {
            for i in 0..b {
                let r = i * da..(i + 1) * da;
                let gain: f32 = (0..da)
                    .map(|k| {
                        let j = r.start + k;
                        0.5 * (g_prev[j] + g_tar[j]) * (agent[j] - x_prev[j])
                    })
                    .sum();
                self.log_density[i] += gain;
            }
        }
        let window = config.escape.map_or(0, |e| e.window);
        let mut current = if self.history.len() > window {
            self.history.pop_front().expect("a full window")
        } else {
            Vec::with_capacity(b)
        };
        current.clone_from(&self.log_density);
        self.history.push_back(current);
        // Each environment's step reads only its own rows, so the batch can be split freely.
        let window_start = (self.history.len() > window).then(|| &self.history[0]);
        let log_density = &self.log_density;
        let lambda = &self.dual.lambda;
        let one = |i: usize,
                   mode: &mut u8,
                   follow: &mut Option<Follow>,
                   cooldown: &mut usize,
                   action: &mut [f32],
                   scratch: &mut Scratch| {
            let r = i * da..(i + 1) * da;
            let env = EnvStep {
                agent: &agent[r.clone()],
                g_tar: &g_tar[r.clone()],
                g_sup: &g_sup[r],
                log_density: log_density[i],
                window_start: window_start.map(|h| h[i]),
                lambda: lambda[i],
            };
            *mode = env.plan(config, follow, cooldown, action, scratch);
        };
        let modes = &mut self.modes;
        let follows = &mut self.follow;
        let cooldowns = &mut self.cooldown;
        if b < PARALLEL_MIN_BATCH {
            let mut scratch = Scratch::new(da);
            for (i, (((mode, follow), cooldown), action)) in modes
                .iter_mut()
                .zip(follows.iter_mut())
                .zip(cooldowns.iter_mut())
                .zip(actions.chunks_exact_mut(da))
                .enumerate()
            {
                one(i, mode, follow, cooldown, action, &mut scratch);
            }
        } else {
            modes
                .par_iter_mut()
                .zip(follows.par_iter_mut())
                .zip(cooldowns.par_iter_mut())
                .zip(actions.par_chunks_exact_mut(da))
                .enumerate()
                .for_each_init(
                    || Scratch::new(da),
                    |scratch, (i, (((mode, follow), cooldown), action))| {
                        one(i, mode, follow, cooldown, action, scratch)
                    },
                );
        }
        // A cool-down (set after leaving a boundary) lasts W planned steps.
        self.cooldown
            .iter_mut()
            .for_each(|c| *c = c.saturating_sub(1));
        let (g_prev, x_prev) = self.previous.get_or_insert_with(Default::default);
        g_prev.clear();
        g_prev.extend_from_slice(g_tar);
        x_prev.clear();
        x_prev.extend_from_slice(agent);
    }

    /// The lookahead (see the module docs): for each environment at a decision point, its
    /// options rolled out on `fields` for `K` imagined steps from the current `states`
    /// (`B × d`, agent part at `agent_columns`), and the option whose path gains the most
    /// target log-density taken: this step's command in `actions` is re-planned for it. A
    /// follower that has just started chooses its side; one that has followed for a multiple
    /// of `W` steps chooses between going on, turning round and leaving. Call after
    /// [`plan`](Self::plan) with the fields it read. Sets [`evaluations`](Self::evaluations).
    #[allow(clippy::too_many_arguments)]
    pub fn lookahead<F: FieldPair>(
        &mut self,
        config: &DualGfPlusConfig,
        fields: &mut F,
        states: &[f32],
        agent_columns: &[usize],
        g_tar: &[f32],
        g_sup: &[f32],
        actions: &mut [f32],
    ) -> Result<(), F::Error> {
        self.evaluations = 0;
        let Some(escape) = config.escape.filter(|e| e.lookahead > 0) else {
            return Ok(());
        };
        // (environment, its options), options in order of preference on a tie.
        let decisions: Vec<(usize, &[Choice])> = self
            .follow
            .iter()
            .enumerate()
            .filter_map(|(i, f)| {
                let f = f.as_ref()?;
                if f.circled {
                    Some((i, &RAY_CHOICES[..]))
                } else if f.fresh {
                    Some((i, &[Choice::Keep, Choice::Turn][..]))
                } else if f.steps > 0 && f.steps % escape.window == 0 {
                    Some((i, &[Choice::Keep, Choice::Leave, Choice::Turn][..]))
                } else {
                    None
                }
            })
            .collect();
        if decisions.is_empty() {
            return Ok(());
        }
        let b = self.follow.len();
        let (d, da) = (states.len() / b, g_tar.len() / b);
        let rows: Vec<(usize, Choice)> = decisions
            .iter()
            .flat_map(|&(i, options)| options.iter().map(move |&c| (i, c)))
            .collect();
        let n = rows.len();
        let mut imagined = Vec::with_capacity(n * d);
        let mut committed = Vec::with_capacity(n * da);
        let mut following = Vec::with_capacity(n);
        let mut heading = Vec::with_capacity(n);
        let mut scratch = Scratch::new(da);
        for &(i, choice) in &rows {
            imagined.extend_from_slice(&states[i * d..(i + 1) * d]);
            let follow = self.follow[i].as_ref().expect("a decision follows");
            if let Choice::Ray(k) = choice {
                let rr = i * da..(i + 1) * da;
                boundary_estimate(&g_sup[rr.clone()], config.noise_std, &mut scratch.normal);
                ray_heading(
                    k,
                    &g_tar[rr],
                    &scratch.normal,
                    &mut scratch.dir,
                    &mut scratch.tangent,
                );
                committed.extend_from_slice(&scratch.dir);
            } else {
                let sign = if choice == Choice::Turn { -1.0 } else { 1.0 };
                committed.extend(follow.direction.iter().map(|x| sign * x));
            }
            heading.push(matches!(choice, Choice::Ray(_)) || follow.heading);
            following.push(choice != Choice::Leave);
        }
        let mut gained = vec![0.0f32; n];
        let (mut gt, mut gs) = (vec![0.0; n * da], vec![0.0; n * da]);
        // Cut short by an interrupt, the decision is made on fewer steps; the rollout's
        // own watch (older) sees the interrupt too and discards the step.
        let watch = Watch::start();
        for step in 0..escape.lookahead {
            if watch.interrupted() {
                break;
            }
            if step == 0 {
                // Every option starts from its environment's state, where the real step has
                // just read both fields (finite: the rollout checked them).
                for (r, &(i, _)) in rows.iter().enumerate() {
                    let (rr, ri) = (r * da..(r + 1) * da, i * da..(i + 1) * da);
                    gt[rr.clone()].copy_from_slice(&g_tar[ri.clone()]);
                    gs[rr].copy_from_slice(&g_sup[ri]);
                }
            } else {
                fields.evaluate(&imagined, n, &mut gt, Some(&mut gs))?;
                self.evaluations += n;
            }
            for (r, &(i, _)) in rows.iter().enumerate() {
                let (gt_r, gs_r) = (&gt[r * da..(r + 1) * da], &gs[r * da..(r + 1) * da]);
                if gained[r] == f32::NEG_INFINITY {
                    continue;
                }
                if !gt_r.iter().chain(gs_r).all(|g| g.is_finite()) {
                    // A bad imagined value rules the option out; the real step's checks
                    // stand for the states actually reached.
                    gained[r] = f32::NEG_INFINITY;
                    continue;
                }
                let clearance = boundary_estimate(gs_r, config.noise_std, &mut scratch.normal);
                if following[r]
                    && gained[r] > escape.exit_margin
                    && dot(gt_r, &scratch.normal) > 0.0
                {
                    following[r] = false;
                }
                let row = &committed[r * da..(r + 1) * da];
                let course = match (following[r], heading[r]) {
                    (false, _) => Course::Nominal,
                    (true, true) => Course::Heading(row),
                    (true, false) => Course::Follow(row),
                };
                let lambda = self.dual.lambda[i];
                step_direction(config, gt_r, gs_r, lambda, course, clearance, &mut scratch);
                if following[r] && !heading[r] {
                    committed[r * da..(r + 1) * da].copy_from_slice(&scratch.dir);
                }
                // Δ = ε·dir; the gain ⟨g_tar, Δ⟩ (a left Riemann sum, alike for every option).
                let row = &mut imagined[r * d..(r + 1) * d];
                for (k, &column) in agent_columns.iter().enumerate() {
                    let delta = config.step_length * scratch.dir[k];
                    row[column] += delta;
                    gained[r] += gt_r[k] * delta;
                }
            }
        }
        let mut r = 0;
        for &(i, options) in &decisions {
            let scores = &gained[r..r + options.len()];
            r += options.len();
            let best = (0..options.len())
                .fold(0, |best, k| if scores[k] > scores[best] { k } else { best });
            let follow = self.follow[i].as_mut().expect("a decision follows");
            follow.fresh = false;
            follow.circled = false;
            let choice = options[best];
            match choice {
                Choice::Keep => continue,
                Choice::Turn => {
                    follow.direction.iter_mut().for_each(|x| *x = -*x);
                    follow.steps = 0;
                }
                Choice::Ray(_) => {
                    let k = r - options.len() + best;
                    follow
                        .direction
                        .copy_from_slice(&committed[k * da..(k + 1) * da]);
                    follow.heading = true;
                    follow.steps = 0;
                }
                Choice::Leave => {
                    self.follow[i] = None;
                    // No new stall until the window has refilled with steps of the new course.
                    self.cooldown[i] = escape.window;
                }
            }
            let rr = i * da..(i + 1) * da;
            let clearance =
                boundary_estimate(&g_sup[rr.clone()], config.noise_std, &mut scratch.normal);
            let course = self.follow[i]
                .as_ref()
                .map_or(Course::Nominal, Follow::course);
            let flags = step_direction(
                config,
                &g_tar[rr.clone()],
                &g_sup[rr.clone()],
                self.dual.lambda[i],
                course,
                clearance,
                &mut scratch,
            );
            if let Some(follow) = self.follow[i].as_mut()
                && !follow.heading
            {
                follow.direction.copy_from_slice(&scratch.dir);
            }
            write_command(&scratch.dir, config.dual.v_max, &mut actions[rr]);
            self.modes[i] = flags | (self.modes[i] & mode::CIRCLING);
        }
        Ok(())
    }

    /// After the environments moved from `before` to `after` (agent parts), updates λ of
    /// the nominal step (Eq. 12).
    pub fn update(
        &mut self,
        config: &DualGfPlusConfig,
        g_sup: &[f32],
        before: &[f32],
        after: &[f32],
    ) {
        let sup = config.dual.uses_support().then_some(g_sup);
        self.dual.update(&config.dual, sup, before, after);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dualgf::LambdaRule;

    fn config(barrier: bool, escape: bool) -> DualGfPlusConfig {
        DualGfPlusConfig {
            dual: DualGfConfig {
                v_max: 0.3,
                lambda0: 0.0,
                mu_lambda: 0.01,
                c_prime: 0.0,
                lambda_grad_clip: 10.0,
                rule: LambdaRule::Zero,
                step_norm: StepNorm::Euclidean,
                settle: None,
            },
            noise_std: 0.1,
            step_length: 0.05,
            barrier: barrier.then_some(Barrier {
                safe_clearance: 1.0,
                rate: 0.5,
                object_dim: 0,
            }),
            escape: escape.then_some(Escape {
                window: 5,
                min_progress: 0.2,
                near_boundary: 2.5,
                follow_clearance: 1.1,
                follow_gain: 0.5,
                timeout: 60,
                exit_margin: 0.0,
                lookahead: 0,
                circling_window: 0,
                circling_ratio: 0.3,
            }),
        }
    }

    /// The exact smoothed score of a uniform density on the half-plane `y > 0`.
    fn half_plane_score(y: f32, s: f32) -> [f32; 2] {
        [0.0, (mills_ratio(f64::from(y / s)) / f64::from(s)) as f32]
    }

    #[test]
    fn the_clearance_estimate_inverts_the_half_plane_score() {
        let s = 0.1;
        for d in [-0.05f32, 0.0, 0.02, 0.1, 0.25, 0.35] {
            let g = half_plane_score(d, s);
            let mut n = [0.0; 2];
            let est = boundary_estimate(&g, s, &mut n);
            assert!((est - d).abs() < 1e-4, "d = {d}: estimated {est}");
            assert_eq!(n, [0.0, 1.0]);
        }
        // Out of reach and zero scores read as far away, with no normal.
        let mut n = [1.0; 2];
        assert_eq!(boundary_estimate(&[0.0, 0.0], s, &mut n), 0.4);
        assert_eq!(n, [0.0, 0.0]);
    }

    #[test]
    fn the_inverse_mills_ratio_matches_a_fine_bisection() {
        let bisect = |ratio: f64| {
            let (mut lo, mut hi) = (U_DEEP, U_FAR);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mills_ratio(mid) > ratio {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        };
        for k in 0..=1200 {
            let u = U_DEEP + (U_FAR - U_DEEP) * f64::from(k) / 1200.0;
            let ratio = mills_ratio(u);
            let newton = inverse_mills_ratio(ratio);
            assert!((newton - bisect(ratio)).abs() < 1e-9, "u = {u}: {newton}");
            assert!((newton - u).abs() < 1e-7, "u = {u}: {newton}");
        }
        assert_eq!(inverse_mills_ratio(f64::NAN), U_FAR);
        assert_eq!(inverse_mills_ratio(1e9), U_DEEP);
        assert_eq!(inverse_mills_ratio(0.0), U_FAR);
    }

    #[test]
    fn the_barrier_turns_a_step_into_the_wall_along_it() {
        let cfg = config(true, false);
        let mut state = DualGfPlusState::new(&cfg, 1);
        // At clearance 0.05 < d_safe = 0.1, a target straight into the wall (−y) with a
        // little +x: the step's normal part becomes −α(d − d_safe)/ε = +0.5 and the rest
        // slides along +x at full length.
        let g_sup = half_plane_score(0.05, 0.1);
        let mut action = [0.0; 2];
        state.plan(&cfg, &[0.1, -10.0], &g_sup, &[0.0, 0.05], &mut action);
        assert_eq!(state.modes[0], mode::BARRIER);
        assert!((action[1] - 0.3 * 0.5).abs() < 1e-4, "{action:?}");
        assert!(
            (action[0] - 0.3 * 0.75f32.sqrt()).abs() < 1e-4,
            "{action:?}"
        );
        // Far from the wall the nominal step passes unchanged.
        let g_sup = half_plane_score(0.35, 0.1);
        state.plan(&cfg, &[0.0, -10.0], &g_sup, &[0.0, 0.35], &mut action);
        assert_eq!(state.modes[0], 0);
        assert!((action[1] + 0.3).abs() < 1e-6 && action[0] == 0.0);
    }

    #[test]
    fn the_object_barrier_holds_each_object_to_its_own_boundary() {
        // Two objects, each at clearance 0.05 < d_safe = 0.1 from its own wall (object 0:
        // below it, −y; object 1: left of it, −x), stepping straight into it. Read as one
        // state, the two parts add up to a score √2 larger, a clearance nearer than
        // either; read per object, each is held to its own bound.
        let mut cfg = config(true, false);
        let barrier = cfg.barrier.as_mut().unwrap();
        barrier.object_dim = 2;
        let [_, gy] = half_plane_score(0.05, 0.1);
        let g_sup = [0.0, gy, gy, 0.0];
        let mut state = DualGfPlusState::new(&cfg, 1);
        let mut action = [0.0; 4];
        state.plan(
            &cfg,
            &[0.0, -1.0, -1.0, 0.0],
            &g_sup,
            &[0.0; 4],
            &mut action,
        );
        assert_eq!(state.modes[0], mode::BARRIER);
        // Object 0's normal part, −1/√2 (its share of the unit step), is raised to the
        // bound −α(d̂ − d_safe)/ε = +0.5: it backs off its wall; likewise object 1 along x.
        // The step's length, 1/√2, stays under 1.
        let expected = 0.3 * 0.5;
        assert!((action[1] - expected).abs() < 1e-3, "{action:?}");
        assert!((action[2] - expected).abs() < 1e-3, "{action:?}");
        assert!(
            action[0].abs() < 1e-6 && action[3].abs() < 1e-6,
            "{action:?}"
        );
        // An object far from every boundary is not touched, the other still is.
        let [_, far] = half_plane_score(0.35, 0.1);
        let g_sup = [0.0, gy, far, 0.0];
        state.plan(
            &cfg,
            &[0.0, -1.0, -1.0, 0.0],
            &g_sup,
            &[0.0; 4],
            &mut action,
        );
        assert!(action[1] > 0.0 && action[2] < 0.0, "{action:?}");
    }

    #[test]
    fn the_largest_component_controller_moves_each_object_at_up_to_full_speed() {
        // The same two objects as above with the controller `v_max · g / ‖g‖_∞`: the free
        // object 1 moves at v_max, not v_max/√2; object 0, at its wall, is still held to
        // its bound (+0.5 of a unit step), which is within the unit, so nothing rescales.
        let mut cfg = config(true, false);
        cfg.dual.step_norm = StepNorm::LargestComponent;
        cfg.barrier.as_mut().unwrap().object_dim = 2;
        let [_, gy] = half_plane_score(0.05, 0.1);
        let [_, far] = half_plane_score(0.35, 0.1);
        let mut state = DualGfPlusState::new(&cfg, 1);
        let mut action = [0.0; 4];
        state.plan(
            &cfg,
            &[0.0, -1.0, -1.0, 0.0],
            &[0.0, gy, far, 0.0],
            &[0.0; 4],
            &mut action,
        );
        assert_eq!(state.modes[0], mode::BARRIER);
        assert!((action[1] - 0.3 * 0.5).abs() < 1e-3, "{action:?}");
        assert!((action[2] + 0.3).abs() < 1e-3, "{action:?}");
        assert!(action.iter().all(|a| a.abs() <= 0.3 + 1e-6), "{action:?}");
    }

    #[test]
    fn a_stall_in_front_of_a_wall_starts_the_follower_and_progress_ends_it() {
        let cfg = config(true, true);
        let mut state = DualGfPlusState::new(&cfg, 1);
        let g_sup = half_plane_score(0.1, 0.1);
        let mut action = [0.0; 2];
        // The target pulls straight into the wall and the agent does not move: after the
        // window the follower takes over and moves along the wall.
        for _ in 0..=cfg.escape.unwrap().window {
            state.plan(&cfg, &[0.0, -10.0], &g_sup, &[0.0, 0.1], &mut action);
        }
        assert_eq!(state.modes[0] & mode::FOLLOW, mode::FOLLOW);
        assert!(action[0].abs() > 0.2, "{action:?}");
        // Once the target log-density has risen and the target points away from the wall,
        // the follower lets go.
        state.plan(&cfg, &[0.0, 10.0], &g_sup, &[0.0, 0.2], &mut action);
        state.plan(&cfg, &[0.0, 10.0], &g_sup, &[0.0, 0.3], &mut action);
        assert_eq!(state.modes[0] & mode::FOLLOW, 0);
    }

    /// A target that leans to +x at the wall y = 0.1 but rises steeply to the left of
    /// x = −0.02 (and always pulls into the wall): the long way round is the lean's side.
    fn lean_wrong_target(x: f32) -> [f32; 2] {
        [if x > -0.02 { 0.1 } else { -2.0 }, -10.0]
    }

    fn lean_wrong_fields() -> impl FieldPair<Error = ()> {
        crate::FnFields {
            target: |states: &[f32], _: usize, out: &mut [f32]| {
                for (row, g) in states.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
                    g.copy_from_slice(&lean_wrong_target(row[0]));
                }
                Ok(())
            },
            support: |states: &[f32], _: usize, out: &mut [f32]| {
                for (row, g) in states.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
                    g.copy_from_slice(&half_plane_score(row[1], 0.1));
                }
                Ok(())
            },
        }
    }

    /// A wall below (`y = 0`, the half-plane support score) and a target the same at every
    /// state, `target()` at each call.
    fn wall_fields(target: impl Fn() -> [f32; 2]) -> impl FieldPair<Error = ()> {
        crate::FnFields {
            target: move |_: &[f32], _: usize, out: &mut [f32]| {
                out.chunks_exact_mut(2)
                    .for_each(|g| g.copy_from_slice(&target()));
                Ok(())
            },
            support: |states: &[f32], _: usize, out: &mut [f32]| {
                for (row, g) in states.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
                    g.copy_from_slice(&half_plane_score(row[1], 0.1));
                }
                Ok(())
            },
        }
    }

    #[test]
    fn the_lookahead_takes_the_side_whose_imagined_path_gains_more() {
        for (lookahead, side) in [(0, 1.0f32), (10, -1.0)] {
            let mut cfg = config(true, true);
            cfg.escape.as_mut().unwrap().lookahead = lookahead;
            let mut state = DualGfPlusState::new(&cfg, 1);
            let mut fields = lean_wrong_fields();
            let at = [0.0f32, 0.1];
            let (g_tar, g_sup) = (lean_wrong_target(at[0]), half_plane_score(at[1], 0.1));
            let mut action = [0.0; 2];
            for _ in 0..=cfg.escape.unwrap().window {
                state.plan(&cfg, &g_tar, &g_sup, &at, &mut action);
                state
                    .lookahead(&cfg, &mut fields, &at, &[0, 1], &g_tar, &g_sup, &mut action)
                    .unwrap();
            }
            assert_eq!(state.modes[0] & mode::FOLLOW, mode::FOLLOW);
            assert!(action[0] * side > 0.2, "lookahead {lookahead}: {action:?}");
            // Both sides were imagined for K steps at the stall, the first at the real state
            // (none without a lookahead).
            assert_eq!(state.evaluations, 2 * lookahead.saturating_sub(1));
            // The next step follows the chosen side without imagining again.
            state.plan(&cfg, &g_tar, &g_sup, &at, &mut action);
            state
                .lookahead(&cfg, &mut fields, &at, &[0, 1], &g_tar, &g_sup, &mut action)
                .unwrap();
            assert!(
                action[0] * side > 0.2 && state.evaluations == 0,
                "{action:?}"
            );
        }
    }

    #[test]
    fn a_review_leaves_the_boundary_when_the_imagined_nominal_path_gains_most() {
        use std::cell::Cell;
        let mut cfg = config(true, true);
        cfg.escape.as_mut().unwrap().lookahead = 10;
        let window = cfg.escape.unwrap().window;
        // Into the wall until `away` is set; then back from it and to −x.
        let away = Cell::new(false);
        let target = |away: bool| if away { [-1.0f32, 0.2] } else { [0.0, -10.0] };
        let mut fields = wall_fields(|| target(away.get()));
        let mut state = DualGfPlusState::new(&cfg, 1);
        let at = [0.0f32, 0.1];
        let g_sup = half_plane_score(at[1], 0.1);
        let mut action = [0.0; 2];
        let step = |state: &mut DualGfPlusState, fields: &mut _, action: &mut [f32; 2]| {
            let g_tar = target(away.get());
            state.plan(&cfg, &g_tar, &g_sup, &at, action);
            state
                .lookahead(&cfg, fields, &at, &[0, 1], &g_tar, &g_sup, action)
                .unwrap();
        };
        // The stall starts the follower; it follows until its first review.
        while state.follow[0]
            .as_ref()
            .is_none_or(|f| f.steps + 1 < window)
        {
            step(&mut state, &mut fields, &mut action);
        }
        assert_eq!(state.modes[0] & mode::FOLLOW, mode::FOLLOW);
        away.set(true);
        step(&mut state, &mut fields, &mut action);
        // The review took the nominal step: off the boundary, towards −x, and no new stall
        // is detected for a window.
        assert!(state.follow[0].is_none(), "{:?}", state.follow[0]);
        assert_eq!(state.modes[0] & mode::FOLLOW, 0);
        assert!(action[0] < -0.25 && action[1] > 0.0, "{action:?}");
        assert_eq!(state.evaluations, 3 * (10 - 1));
        assert_eq!(state.cooldown[0], window);
    }

    #[test]
    fn a_follower_is_circling_when_its_trail_closes_and_not_when_it_runs_straight() {
        let mut escape = config(true, true).escape.unwrap();
        escape.circling_window = 12;
        let follower = || Follow {
            direction: vec![1.0, 0.0],
            start_log_density: 0.0,
            steps: 0,
            timeout: 60,
            fresh: false,
            trail: VecDeque::new(),
            heading: false,
            circled: false,
        };
        let (mut round, mut straight) = (follower(), follower());
        let mut found = (false, false);
        for k in 0..=12 {
            let angle = std::f32::consts::TAU * k as f32 / 12.0;
            found.0 |= round.circling(&[0.1 * angle.cos(), 0.1 * angle.sin()], escape);
            found.1 |= straight.circling(&[0.05 * k as f32, 0.01 * k as f32], escape);
            // Not before W_o steps have been recorded.
            assert!(k == 12 || !found.0, "step {k}");
        }
        assert_eq!(found, (true, false));
        escape.circling_window = 0;
        assert!(!follower().circling(&[0.0, 0.0], escape));
    }

    #[test]
    fn a_circling_follower_takes_the_heading_whose_imagined_path_gains_most() {
        let mut cfg = config(true, true);
        let k = 10;
        {
            let escape = cfg.escape.as_mut().unwrap();
            escape.lookahead = k;
            escape.circling_window = 12;
            // No review of the course within the 13 steps of the loop below.
            escape.window = 30;
        }
        let window = cfg.escape.unwrap().window;
        // A wall below (y = 0), the target into it and leaning to +x.
        let target = [1.0f32, -10.0];
        let mut fields = wall_fields(|| target);
        let mut state = DualGfPlusState::new(&cfg, 1);
        let mut action = [0.0; 2];
        let at = [0.0f32, 0.1];
        let g_sup = half_plane_score(at[1], 0.1);
        for _ in 0..=window {
            state.plan(&cfg, &target, &g_sup, &at, &mut action);
            state
                .lookahead(
                    &cfg,
                    &mut fields,
                    &at,
                    &[0, 1],
                    &target,
                    &g_sup,
                    &mut action,
                )
                .unwrap();
        }
        assert!(state.follow[0].is_some());
        // Say it went the wrong way (−x) and came round in a closed loop of 12 steps.
        let follow = state.follow[0].as_mut().unwrap();
        follow.direction = vec![-1.0, 0.0];
        follow.steps = 0;
        let mut found = false;
        for step in 0..=12 {
            let angle = std::f32::consts::TAU * step as f32 / 12.0;
            let here = [0.01 * angle.cos(), 0.1 + 0.01 * angle.sin()];
            state.plan(&cfg, &target, &g_sup, &here, &mut action);
            found |= state.modes[0] & mode::CIRCLING != 0;
            state
                .lookahead(
                    &cfg,
                    &mut fields,
                    &here,
                    &[0, 1],
                    &target,
                    &g_sup,
                    &mut action,
                )
                .unwrap();
            if found {
                break;
            }
        }
        assert!(found);
        // Going on and the eight headings were imagined for K steps each. A heading that
        // leans to +x won (the barrier slides it along the wall, where going on loses).
        assert_eq!(state.evaluations, (RAY_HEADINGS + 1) * (k - 1));
        let follow = state.follow[0].as_ref().unwrap();
        assert!(follow.heading && follow.direction[0] > 0.0, "{follow:?}");
        assert_eq!(state.modes[0] & mode::HEADING, mode::HEADING);
        assert!(action[0] > 0.2, "{action:?}");
        let held = follow.direction.clone();
        // It holds that heading for K steps, then hands over to the nominal step with a
        // cool-down of W steps.
        for _ in 0..k {
            state.plan(&cfg, &target, &g_sup, &at, &mut action);
            assert_eq!(state.follow[0].as_ref().unwrap().direction, held);
        }
        state.plan(&cfg, &target, &g_sup, &at, &mut action);
        assert!(state.follow[0].is_none());
        assert_eq!(state.cooldown[0], window);
    }

    #[test]
    fn zero_fields_hold_still() {
        for (barrier, escape) in [(false, false), (true, true)] {
            let cfg = config(barrier, escape);
            let mut state = DualGfPlusState::new(&cfg, 2);
            let mut actions = [f32::NAN; 4];
            for _ in 0..20 {
                state.plan(&cfg, &[0.0; 4], &[0.0; 4], &[0.0; 4], &mut actions);
                assert_eq!(actions, [0.0; 4]);
            }
        }
    }

    #[test]
    fn settings_are_checked() {
        let mut cfg = config(true, true);
        assert!(cfg.validate().is_ok());
        cfg.barrier = Some(Barrier {
            safe_clearance: 1.0,
            rate: 0.0,
            object_dim: 0,
        });
        assert!(cfg.validate().is_err());
        let mut cfg = config(true, true);
        cfg.dual.step_norm = StepNorm::LargestComponent;
        assert!(cfg.validate().is_err());
        // The largest-component controller: with the escape off and a per-object barrier
        // (or none), not with the whole-state barrier, which refills to Euclidean length.
        cfg.escape = None;
        assert!(cfg.validate().is_err());
        cfg.barrier.as_mut().unwrap().object_dim = 2;
        assert!(cfg.validate().is_ok());
        cfg.barrier = None;
        assert!(cfg.validate().is_ok());
        // Circling is answered by the lookahead, so it needs one.
        let mut cfg = config(true, true);
        cfg.escape.as_mut().unwrap().circling_window = 12;
        assert!(cfg.validate().is_err());
        cfg.escape.as_mut().unwrap().lookahead = 10;
        assert!(cfg.validate().is_ok());
        cfg.escape.as_mut().unwrap().circling_ratio = 0.0;
        assert!(cfg.validate().is_err());
    }
}

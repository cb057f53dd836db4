//! DualGF+'s settings: the barrier, the escape, and the whole; what a step did.

use super::*;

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
    pub(super) fn bound(&self, clearance: f32, config: &DualGfPlusConfig) -> f32 {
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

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

mod barrier;
mod boundary;
mod config;
mod escape;
mod lookahead;
mod state;
mod step;
#[cfg(test)]
mod tests;

use barrier::*;
use boundary::*;
use escape::*;
use step::*;

pub use boundary::{boundary_estimate, inverse_mills_ratio, mills_ratio};
pub use config::{Barrier, DualGfPlusConfig, Escape, mode};
pub use state::DualGfPlusState;

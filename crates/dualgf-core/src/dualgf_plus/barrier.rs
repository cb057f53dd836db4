//! The barrier: the step never enters the layer `d̂ < d_safe` faster than the rate allows
//! (one boundary from the whole support score, or one per object).

use super::*;

/// The barrier (step 6): returns whether it changed the unit direction `dir`.
pub(super) fn apply_barrier(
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
pub(super) fn apply_object_barriers(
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

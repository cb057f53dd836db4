//! Reading the boundary from the support score: the clearance estimate `d̂ = s · r⁻¹(s ‖g_sup‖)`
//! (Mills' ratio and its inverse) and the normal and tangent directions it gives.

use super::*;

/// Range of `u = d̂ / s` the estimate returns; above `U_FAR` the boundary is out of the
/// field's reach (`r(4) ≈ 1.3e-4`), below `U_DEEP` the state is well inside an obstacle.
pub(super) const U_FAR: f64 = 4.0;
pub(super) const U_DEEP: f64 = -8.0;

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
pub(super) const MAX_NEWTON_STEPS: usize = 64;
pub(super) const NEWTON_TOLERANCE: f64 = 1e-13;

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

pub(super) fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Writes the unit part of `v` orthogonal to the unit vector `n` into `out`; when it
/// vanishes, the part of the coordinate axis most orthogonal to `n` (a fixed rule, so runs
/// repeat). Returns `false` only if `n` spans everything (dimension 1).
pub(super) fn unit_tangent(v: &[f32], n: &[f32], out: &mut [f32]) -> bool {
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
pub(super) fn project_to_unit_tangent(n: &[f32], v: &mut [f32]) -> bool {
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

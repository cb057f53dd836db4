//! TarGF's joint ∞-norm speed limit.
//!
//! TarGF (and the ball environment's action handling) limits a joint velocity by one common
//! factor for all agents, chosen so that the largest component is at most the limit:
//! `v ← v · min(1, v_max / (max_k |v_k| + 1e-7))`. Unlike per-agent clipping it keeps every
//! direction and every ratio between agents. TarGF(ORCA) applies it twice: to the target
//! score that becomes the preferred velocities (the `'inf'` normalisation), and to ORCA's
//! outputs before they are sent to the environment.

use dualgf_sim::balls::world::joint_scale;

/// Scales all of `v` (any number of agents, flat) by `min(1, limit / (max_k |v_k| + 1e-7))`.
///
/// The factor is the ball environment's [`joint_scale`] (the one definition of the rule, in
/// `f32`), so that a planner's limited command is the one the environment applies. The
/// factor only ever shrinks, a `v` whose largest component is below `limit` is returned
/// unchanged, and because of the `1e-7` one whose largest component is exactly `limit` is
/// still shrunk by a relative `1e-7 / limit`. Empty and all-zero slices are left as they
/// are. `limit` should be positive and `v` finite; a NaN component is ignored when looking
/// for the largest.
pub fn scale_joint_inf_norm(v: &mut [f32], limit: f32) {
    let factor = joint_scale(v, limit);
    if factor < 1.0 {
        for x in v.iter_mut() {
            *x *= factor;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_factor_for_all_agents_by_the_largest_component() {
        let mut v = [0.6f32, -0.3, 0.1, 0.0];
        scale_joint_inf_norm(&mut v, 0.3);
        let f = 0.3 / (0.6 + 1e-7);
        let expected = [0.6 * f, -0.3 * f, 0.1 * f, 0.0];
        for (a, b) in v.iter().zip(expected) {
            assert!((*a as f64 - b).abs() < 1e-7, "{v:?}");
        }
        // The largest component lands (just below) the limit.
        assert!(v[0] <= 0.3 && v[0] > 0.3 - 1e-6);
    }

    #[test]
    fn small_zero_and_empty_velocities_are_unchanged() {
        let mut v = [0.1f32, -0.2999];
        scale_joint_inf_norm(&mut v, 0.3);
        assert_eq!(v, [0.1, -0.2999]);
        let mut zero = [0.0f32; 4];
        scale_joint_inf_norm(&mut zero, 0.3);
        assert_eq!(zero, [0.0; 4]);
        scale_joint_inf_norm(&mut [], 0.3);
    }
}

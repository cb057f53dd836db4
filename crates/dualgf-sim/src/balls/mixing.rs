//! Metropolis hard-disc Monte Carlo: turns a collision-free scene into a draw from the
//! uniform distribution over collision-free scenes (ours, Metropolis et al. 1953).
//!
//! **Why.** The paper defines support examples as "uniformly sampled from the free space"
//! (§3) and draws them, for balls, as uniform positions followed by physics that removes the
//! overlaps (App. A.2). That procedure is not uniform on the free space: every overlapping
//! pair is pushed apart to touching, and every ball drawn past the wall is clipped onto it.
//! On 20,000 support examples the pair density at 0–5 mm beyond contact is 4.9× its bulk
//! value. Smoothed by the planner's noise (σ(0.01) ≈ 2.8 cm), that excess mass at contact
//! nearly fills the hole the exclusion leaves inside contact, so the smoothed score of the
//! procedure's density has almost no ball–ball repulsion: a score network trained on those
//! examples, however well, cannot keep balls apart (`experiments/probe_ball_support.py`).
//!
//! **What.** Each sweep proposes, for every ball in turn, a displacement uniform in the
//! square `[−δ, δ]²` and accepts it when the ball stays inside the walls and clear of every
//! other ball. The proposal is symmetric and the target is uniform on the collision-free
//! set, so that distribution is invariant (detailed balance); at the support examples'
//! packing fraction (0.16) most proposals are accepted and a few sweeps decorrelate the
//! contacts the physics left (the pair density at contact settles at the hard-disc
//! value ≈ 1.3 × bulk within about 50 sweeps).

use rand::RngExt;

use super::BallConfig;
use crate::seeding::Rng;

/// Runs `sweeps` Metropolis sweeps over `positions` (metres) in place, each ball proposing
/// a move uniform in `±step` per coordinate. A move is accepted only if the ball's centre
/// stays within `±(wall_bound − ball_radius)` and it overlaps no other ball, so a
/// collision-free scene stays collision-free; a ball that starts in a (tolerated) overlap
/// may leave it but never enters a new one.
pub fn mix_hard_discs(
    config: &BallConfig,
    positions: &mut [[f32; 2]],
    sweeps: usize,
    step: f32,
    rng: &mut Rng,
) {
    let limit = config.position_scale();
    let contact2 = (2.0 * config.ball_radius).powi(2);
    for _ in 0..sweeps {
        for i in 0..positions.len() {
            let proposal = [
                positions[i][0] + rng.random_range(-step..=step),
                positions[i][1] + rng.random_range(-step..=step),
            ];
            if proposal.iter().any(|c| c.abs() > limit) {
                continue;
            }
            let clear = positions.iter().enumerate().all(|(j, other)| {
                j == i
                    || (proposal[0] - other[0]).powi(2) + (proposal[1] - other[1]).powi(2)
                        >= contact2
            });
            if clear {
                positions[i] = proposal;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::super::env::draw_initial_scene;
    use super::super::scene::closest_pair;
    use super::*;

    /// The ratio of the pair density in the first 5 mm beyond contact to the bulk density
    /// at 2–4 cm beyond contact, over `count` 30-ball scenes mixed by `sweeps` sweeps.
    fn contact_excess(sweeps: usize, count: u64) -> f64 {
        let config = BallConfig::default();
        let d = 2.0 * config.ball_radius;
        let (mut near, mut bulk) = (0usize, 0usize);
        for seed in 0..count {
            let rng = &mut Rng::seed_from_u64(seed);
            let mut positions = draw_initial_scene(&config, 30, rng).unwrap().positions;
            mix_hard_discs(&config, &mut positions, sweeps, config.ball_radius, rng);
            for (i, a) in positions.iter().enumerate() {
                for b in &positions[i + 1..] {
                    let r = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                    if r < d + 0.005 {
                        near += 1;
                    } else if (d + 0.02..d + 0.04).contains(&r) {
                        bulk += 1;
                    }
                }
            }
        }
        // Shell areas ∝ r dr.
        let shell = |a: f32, b: f32| f64::from(b * b - a * a);
        (near as f64 / shell(d, d + 0.005)) / (bulk as f64 / shell(d + 0.02, d + 0.04))
    }

    #[test]
    fn mixing_removes_the_contact_peak_that_overlap_removal_leaves() {
        let settled = contact_excess(0, 300);
        let mixed = contact_excess(50, 300);
        assert!(
            settled > 3.0,
            "overlap removal leaves a contact peak: {settled}"
        );
        // Uniform hard discs at packing fraction η = 0.16 have a contact value of the pair
        // distribution g(σ) ≈ (1 − 7η/16) / (1 − η)² ≈ 1.32 (Henderson 1975), not 1.
        assert!((1.0..1.7).contains(&mixed), "uniform hard discs: {mixed}");
    }

    #[test]
    fn mixed_scenes_stay_inside_and_apart_and_are_seeded() {
        let config = BallConfig::default();
        let run = |seed| {
            let rng = &mut Rng::seed_from_u64(seed);
            let mut positions = draw_initial_scene(&config, 30, rng).unwrap().positions;
            mix_hard_discs(&config, &mut positions, 10, config.ball_radius, rng);
            positions
        };
        for seed in 0..50 {
            let positions = run(seed);
            // Overlap removal may leave a ball up to the tolerance past the wall.
            let limit = config.position_scale() + config.scene_overlap_tolerance;
            assert!(positions.iter().flatten().all(|c| c.abs() <= limit));
            let (gap, _, _) = closest_pair(&positions, config.ball_radius).unwrap();
            assert!(gap >= -config.scene_overlap_tolerance, "gap {gap}");
        }
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }
}

//! Seeded samplers of initial states, target examples and support examples (App. A.2).
//!
//! Each sample is drawn from its own indexed stream (see [`crate::seeding`]), so results
//! are identical for any number of threads; work is spread over cores with rayon. Every
//! sampled state goes through the same overlap removal by simulation
//! ([`settle`](super::world::settle)), as in EbOR.

use std::f32::consts::{PI, TAU};

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use super::env::draw_initial_scene;
use super::mixing::mix_hard_discs;
use super::world::settle;
use super::{BallConfig, BallScene, BallTask, CLUSTER_ASSIGNMENTS, NUM_CLASSES, encoding};
use crate::interrupt::Watch;
use crate::seeding::{Rng, salt, stream};
use crate::{ExampleSet, SimError, SimResult, SupportProcedure};

fn check_count(count: usize) -> SimResult<()> {
    if count == 0 {
        return Err(SimError::out_of_range("count", ">= 1", count));
    }
    Ok(())
}

/// Encodes `count` scenes of `n` balls drawn by `draw(i)` into an example set, in parallel.
fn collect<F>(config: &BallConfig, n: usize, count: usize, draw: F) -> SimResult<ExampleSet>
where
    F: Fn(usize) -> SimResult<BallScene> + Sync,
{
    config.validate()?;
    check_count(count)?;
    let layout = encoding::layout(n);
    let d = layout.dim();
    let mut states = vec![0.0; count * d];
    let watch = Watch::start();
    states
        .par_chunks_exact_mut(d)
        .enumerate()
        .try_for_each(|(i, row)| {
            watch.check()?;
            let scene = draw(i)?;
            encoding::encode(config, &scene.positions, &scene.classes, row);
            Ok(())
        })?;
    Ok(ExampleSet { layout, states })
}

/// `count` initial states of `task` (the same distribution for every task): state `i` is
/// the one a [`BallEnv`](super::BallEnv) created or reset with seed `seed + i` starts from.
pub fn initial_states(
    config: &BallConfig,
    _task: BallTask,
    count: usize,
    seed: u64,
) -> SimResult<ExampleSet> {
    let n = config.num_balls();
    collect(config, n, count, |i| {
        draw_initial_scene(
            config,
            n,
            &mut Rng::seed_from_u64(seed.wrapping_add(i as u64)),
        )
    })
}

/// `count` target examples of `task`, 21 balls each: [`target_positions`], then overlap
/// removal.
pub fn target_examples(
    config: &BallConfig,
    task: BallTask,
    count: usize,
    seed: u64,
) -> SimResult<ExampleSet> {
    let n = config.num_balls();
    let classes = config.classes(n);
    collect(config, n, count, |i| {
        let rng = &mut stream(seed, salt::TARGET, i as u64);
        let positions = settle(config, target_positions(config, task, n, rng)?, &classes)?;
        Ok(BallScene {
            positions,
            classes: classes.clone(),
        })
    })
}

/// `count` support examples: 30 balls (3 × 10, A.2) drawn as initial states are, overlaps
/// removed (A.2, [`SupportProcedure::Paper`]), then, for [`SupportProcedure::Uniform`],
/// [`BallConfig::support_mixing_sweeps`] sweeps of hard-disc Monte Carlo
/// ([`mix_hard_discs`]) that make them uniform over the collision-free scenes. Their
/// layout has 30 ball segments.
pub fn support_examples(
    config: &BallConfig,
    count: usize,
    procedure: SupportProcedure,
    seed: u64,
) -> SimResult<ExampleSet> {
    let n = config.num_support_balls();
    collect(config, n, count, |i| {
        let rng = &mut stream(seed, salt::SUPPORT, i as u64);
        let mut scene = draw_initial_scene(config, n, rng)?;
        if procedure == SupportProcedure::Uniform {
            let sweeps = config.support_mixing_sweeps;
            mix_hard_discs(
                config,
                &mut scene.positions,
                sweeps,
                config.ball_radius,
                rng,
            );
        }
        Ok(scene)
    })
}

/// Target positions of `n` balls of `task` (classes in class-major order, see
/// [`BallConfig::classes`]), before overlap removal.
pub fn target_positions(
    config: &BallConfig,
    task: BallTask,
    n: usize,
    rng: &mut Rng,
) -> SimResult<Vec<[f32; 2]>> {
    match task {
        BallTask::Circling => circling_positions(config, n, rng),
        BallTask::Clustering => Ok(clustering_positions(config, n, rng)),
        BallTask::CirclingClustering => circling_clustering_positions(config, n, rng),
    }
}

/// A random circle for `n` balls (EbOR 2023 `sample_circle_positions`): the usable bound
/// is `b = wall_bound·(1 − circle_margin)` (0.27 m); the radius `R ~ U(r_min, b − r)` with
/// `r_min = r / sin(π/n)`, the radius at which neighbours touch; the centre
/// `~ U(±(b − r − R))²`; a rotation `~ U(0, 2π)`. Returns the `n` slot positions
/// (slot `k` at angle `rotation + 2πk/n`), clipped to `±(b − r)`.
pub fn circle_slots(config: &BallConfig, n: usize, rng: &mut Rng) -> SimResult<Vec<[f32; 2]>> {
    let bound = config.wall_bound * (1.0 - config.circle_margin);
    let r = config.ball_radius;
    let r_min = if n >= 2 {
        r / (PI / n as f32).sin()
    } else {
        0.0
    };
    let r_max = bound - r;
    if r_min > r_max {
        return Err(SimError::SamplingFailed(format!(
            "{n} balls of radius {r} m need a circle of radius {r_min} m; at most {r_max} m \
             fits inside the circling bound"
        )));
    }
    let radius = rng.random_range(r_min..=r_max);
    let c = (bound - r - radius).max(0.0);
    let centre = [rng.random_range(-c..=c), rng.random_range(-c..=c)];
    let rotation = rng.random_range(0.0..TAU);
    let limit = bound - r;
    Ok((0..n)
        .map(|k| {
            let a = rotation + TAU * k as f32 / n as f32;
            [
                (centre[0] + radius * a.cos()).clamp(-limit, limit),
                (centre[1] + radius * a.sin()).clamp(-limit, limit),
            ]
        })
        .collect())
}

/// Circling: the slots of [`circle_slots`], randomly permuted over the balls (colours in
/// any order).
pub fn circling_positions(
    config: &BallConfig,
    n: usize,
    rng: &mut Rng,
) -> SimResult<Vec<[f32; 2]>> {
    let slots = circle_slots(config, n, rng)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(rng);
    Ok(order.into_iter().map(|k| slots[k]).collect())
}

/// Circling + Clustering: the slots of [`circle_slots`], each class on a contiguous arc.
/// The colour order around the circle is R-G-B or R-B-G with probability 1/2 each; the
/// class in place `j` of that order takes slots `[j·m, (j + 1)·m)` (`m = n / 3`), shuffled
/// among its balls (as the original EbOR), so that ball indices within a class carry no
/// meaning. The circle's random rotation places the arcs anywhere.
pub fn circling_clustering_positions(
    config: &BallConfig,
    n: usize,
    rng: &mut Rng,
) -> SimResult<Vec<[f32; 2]>> {
    let slots = circle_slots(config, n, rng)?;
    let order: [u8; 3] = if rng.random_bool(0.5) {
        [0, 1, 2]
    } else {
        [0, 2, 1]
    };
    let classes = config.classes(n);
    let mut positions = vec![[0.0; 2]; n];
    for (place, class) in order.iter().enumerate() {
        let balls: Vec<usize> = (0..n).filter(|&i| classes[i] == *class).collect();
        let first = balls.len() * place;
        let mut arc: Vec<usize> = (first..first + balls.len()).collect();
        arc.shuffle(rng);
        for (ball, slot) in balls.into_iter().zip(arc) {
            positions[ball] = slots[slot % n];
        }
    }
    Ok(positions)
}

/// The six cluster configurations of Eq. 15 ([`CLUSTER_ASSIGNMENTS`]): every assignment of
/// the three classes to the centres at 0°, 120° and 240° on the `cluster_radius` circle.
/// Entry `[m][c]` is class `c`'s centre in mode `m`, in metres.
pub fn cluster_modes(config: &BallConfig) -> [[[f32; 2]; NUM_CLASSES]; 6] {
    CLUSTER_ASSIGNMENTS.map(|p| {
        p.map(|slot| {
            let a = TAU * slot as f32 / 3.0;
            [
                config.cluster_radius * a.cos(),
                config.cluster_radius * a.sin(),
            ]
        })
    })
}

/// Clustering: one of the six modes of [`cluster_modes`] with probability 1/6 each (EbOR
/// 2023 `sample_centers`), then each ball at its class centre + `N(0, cluster_std²)` per
/// coordinate, clipped to `±position_scale`.
pub fn clustering_positions(config: &BallConfig, n: usize, rng: &mut Rng) -> Vec<[f32; 2]> {
    let centres = cluster_modes(config)[rng.random_range(0..6)];
    let normal = Normal::new(0.0f32, config.cluster_std).expect("validated std");
    let s = config.position_scale();
    config
        .classes(n)
        .into_iter()
        .map(|c| {
            let centre = centres[usize::from(c)];
            [
                (centre[0] + normal.sample(rng)).clamp(-s, s),
                (centre[1] + normal.sample(rng)).clamp(-s, s),
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balls::BallEnv;
    use crate::balls::scene::closest_pair;
    use crate::{Environment, StateLayout};
    use std::sync::Arc;

    fn cfg() -> BallConfig {
        BallConfig::default()
    }

    /// Every row: no overlapping pair (gap ≥ −0.1 mm), positions in [-1, 1], classes in
    /// class-major order.
    fn check_rows(c: &BallConfig, set: &ExampleSet, n: usize) {
        assert_eq!(set.layout, encoding::layout(n));
        for i in 0..set.count() {
            let row = set.row(i);
            let scene = encoding::decode(c, row);
            assert_eq!(scene.classes, c.classes(n), "row {i}");
            for (k, v) in row.iter().enumerate() {
                if k % 3 != 2 {
                    assert!(v.abs() <= 1.0, "row {i}: {v}");
                }
            }
            let (gap, a, b) = closest_pair(&scene.positions, c.ball_radius).unwrap();
            assert!(gap >= -1e-4, "row {i}: balls {a}, {b} overlap by {}", -gap);
        }
    }

    #[test]
    fn same_seed_same_arrays_different_seed_different() {
        let c = cfg();
        for task in BallTask::ALL {
            let a = target_examples(&c, task, 40, 1).unwrap();
            assert_eq!(a, target_examples(&c, task, 40, 1).unwrap());
            assert_ne!(a, target_examples(&c, task, 40, 2).unwrap());
        }
        let s = support_examples(&c, 20, SupportProcedure::Uniform, 3).unwrap();
        assert_eq!(
            s,
            support_examples(&c, 20, SupportProcedure::Uniform, 3).unwrap()
        );
        assert_ne!(
            s,
            support_examples(&c, 20, SupportProcedure::Uniform, 4).unwrap()
        );
        let task = BallTask::Circling;
        let i = initial_states(&c, task, 20, 5).unwrap();
        assert_eq!(i, initial_states(&c, task, 20, 5).unwrap());
        assert_ne!(i, initial_states(&c, task, 20, 6).unwrap());
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let c = cfg();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let serial = one.install(|| target_examples(&c, BallTask::Clustering, 30, 8).unwrap());
        assert_eq!(
            serial,
            target_examples(&c, BallTask::Clustering, 30, 8).unwrap()
        );
        let serial =
            one.install(|| support_examples(&c, 30, SupportProcedure::Uniform, 8).unwrap());
        assert_eq!(
            serial,
            support_examples(&c, 30, SupportProcedure::Uniform, 8).unwrap()
        );
    }

    #[test]
    fn sampled_states_are_apart_and_in_range() {
        let c = cfg();
        for task in BallTask::ALL {
            check_rows(&c, &target_examples(&c, task, 150, 7).unwrap(), 21);
        }
        check_rows(
            &c,
            &initial_states(&c, BallTask::Clustering, 150, 7).unwrap(),
            21,
        );
        let support = support_examples(&c, 150, SupportProcedure::Uniform, 7).unwrap();
        assert_eq!(support.layout.objects, 30);
        assert_eq!(support.layout.dim(), 90);
        check_rows(&c, &support, 30);
    }

    #[test]
    fn initial_state_i_is_where_an_env_seeded_seed_plus_i_starts() {
        let c = Arc::new(cfg());
        let set = initial_states(&c, BallTask::CirclingClustering, 5, 40).unwrap();
        let layout: &StateLayout = &set.layout;
        for i in 0..5 {
            let env = BallEnv::new(c.clone(), BallTask::CirclingClustering, 40 + i as u64).unwrap();
            let mut s = vec![0.0; layout.dim()];
            env.observe(&mut s);
            assert_eq!(s, set.row(i), "state {i}");
        }
    }

    /// Radii of `positions` around their centroid, and the angles, sorted.
    fn polar(positions: &[[f32; 2]]) -> (Vec<f32>, Vec<f32>) {
        let n = positions.len() as f32;
        let cx = positions.iter().map(|p| p[0]).sum::<f32>() / n;
        let cy = positions.iter().map(|p| p[1]).sum::<f32>() / n;
        let radii = positions
            .iter()
            .map(|p| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt())
            .collect();
        let mut angles: Vec<f32> = positions
            .iter()
            .map(|p| (p[1] - cy).atan2(p[0] - cx))
            .collect();
        angles.sort_by(f32::total_cmp);
        (radii, angles)
    }

    #[test]
    fn circles_have_equal_radii_and_even_spacing() {
        let c = cfg();
        let r_min = c.ball_radius / (PI / 21.0).sin();
        let bound = c.wall_bound * (1.0 - c.circle_margin);
        let mut spread = [f32::INFINITY, f32::NEG_INFINITY];
        for i in 0..200 {
            let rng = &mut stream(9, salt::TARGET, i);
            let positions = circling_positions(&c, 21, rng).unwrap();
            let (radii, angles) = polar(&positions);
            let r = radii[0];
            assert!(radii.iter().all(|x| (x - r).abs() < 2e-5), "{radii:?}");
            assert!(
                r >= r_min - 1e-5 && r <= bound - c.ball_radius + 1e-5,
                "{r}"
            );
            for w in angles.windows(2) {
                assert!((w[1] - w[0] - TAU / 21.0).abs() < 1e-4, "{angles:?}");
            }
            assert!(
                positions
                    .iter()
                    .flatten()
                    .all(|x| x.abs() <= bound - c.ball_radius)
            );
            spread = [spread[0].min(r), spread[1].max(r)];
        }
        assert!(
            spread[0] < 0.18 && spread[1] > 0.23,
            "radii drawn over the range"
        );
    }

    #[test]
    fn circling_clustering_puts_each_class_on_one_arc_in_both_orders() {
        let c = cfg();
        let classes = c.classes(21);
        let mut orders = std::collections::HashSet::new();
        for i in 0..100 {
            let rng = &mut stream(11, salt::TARGET, i);
            let positions = circling_clustering_positions(&c, 21, rng).unwrap();
            let (radii, _) = polar(&positions);
            assert!(radii.iter().all(|x| (x - radii[0]).abs() < 2e-5));
            // Classes in angular order around the centroid: three cyclic runs of 7.
            let n = positions.len() as f32;
            let cx = positions.iter().map(|p| p[0]).sum::<f32>() / n;
            let cy = positions.iter().map(|p| p[1]).sum::<f32>() / n;
            let mut by_angle: Vec<(f32, u8)> = positions
                .iter()
                .zip(&classes)
                .map(|(p, &k)| ((p[1] - cy).atan2(p[0] - cx), k))
                .collect();
            by_angle.sort_by(|a, b| a.0.total_cmp(&b.0));
            let seq: Vec<u8> = by_angle.iter().map(|x| x.1).collect();
            let changes = (0..21).filter(|&k| seq[k] != seq[(k + 1) % 21]).count();
            assert_eq!(changes, 3, "{seq:?}");
            // The class after red, going counter-clockwise.
            let last_red = (0..21)
                .find(|&k| seq[k] == 0 && seq[(k + 1) % 21] != 0)
                .unwrap();
            orders.insert(seq[(last_red + 1) % 21]);
        }
        assert_eq!(orders.len(), 2, "both R-G-B and R-B-G occur");
    }

    #[test]
    fn cluster_means_lie_near_one_of_the_six_modes() {
        let c = cfg();
        let modes = cluster_modes(&c);
        let set = target_examples(&c, BallTask::Clustering, 300, 13).unwrap();
        let mut seen = [0usize; 6];
        for i in 0..set.count() {
            let scene = encoding::decode(&c, set.row(i));
            let mut means = [[0.0f32; 2]; 3];
            for (p, &k) in scene.positions.iter().zip(&scene.classes) {
                means[usize::from(k)][0] += p[0] / 7.0;
                means[usize::from(k)][1] += p[1] / 7.0;
            }
            let error = |m: &[[f32; 2]; 3]| {
                (0..3)
                    .map(|k| {
                        ((means[k][0] - m[k][0]).powi(2) + (means[k][1] - m[k][1]).powi(2)).sqrt()
                    })
                    .fold(0.0f32, f32::max)
            };
            let (best, err) = modes
                .iter()
                .enumerate()
                .map(|(m, centres)| (m, error(centres)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            // The mean of 7 draws has std 0.05/√7 ≈ 0.019 m per axis; overlap removal and
            // clipping move it a little more.
            assert!(err < 0.08, "example {i}: {err} m from mode {best}");
            seen[best] += 1;
        }
        assert!(
            seen.iter().all(|&k| k > 25),
            "every mode about 1/6: {seen:?}"
        );
        // The modes: every assignment of the classes to 0°, 120°, 240° on the 0.18 m circle.
        for m in &modes {
            for p in m {
                assert!(((p[0].powi(2) + p[1].powi(2)).sqrt() - 0.18).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn zero_counts_are_refused() {
        let c = cfg();
        assert!(matches!(
            target_examples(&c, BallTask::Circling, 0, 1),
            Err(SimError::OutOfRange { .. })
        ));
        assert!(support_examples(&c, 0, SupportProcedure::Uniform, 1).is_err());
        assert!(initial_states(&c, BallTask::Circling, 0, 1).is_err());
    }
}

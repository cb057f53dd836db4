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
use super::world::settle;
use super::{BallConfig, BallScene, BallTask, encoding};
use crate::seeding::{Rng, salt, stream};
use crate::{ExampleSet, SimError, SimResult};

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
    states
        .par_chunks_exact_mut(d)
        .enumerate()
        .try_for_each(|(i, row)| {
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
/// removed. Their layout has 30 ball segments.
pub fn support_examples(config: &BallConfig, count: usize, seed: u64) -> SimResult<ExampleSet> {
    let n = config.num_support_balls();
    collect(config, n, count, |i| {
        draw_initial_scene(config, n, &mut stream(seed, salt::SUPPORT, i as u64))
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

/// The six cluster configurations of Eq. 15: every assignment of the three classes to the
/// centres at 0°, 120° and 240° on the `cluster_radius` circle. Entry `[m][c]` is class
/// `c`'s centre in mode `m`, in metres.
pub fn cluster_modes(config: &BallConfig) -> [[[f32; 2]; 3]; 6] {
    const PERMUTATIONS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    PERMUTATIONS.map(|p| {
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

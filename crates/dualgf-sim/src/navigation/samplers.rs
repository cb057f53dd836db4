//! Seeded samplers of initial states, target examples and support examples (App. A.1).
//!
//! Each sample is drawn from its own indexed stream (see [`crate::seeding`]), so results
//! are identical for any number of threads. Work is spread over cores with rayon.

use rand::SeedableRng;
use rayon::prelude::*;

use super::env::draw_scene;
use super::scene::{sample_free_near, sample_free_point, sample_obstacles};
use super::{BoxObstacle, CollisionChecker, NavigationConfig, NavigationTask, Scene, encoding};
use crate::interrupt::Watch;
use crate::seeding::{Rng, salt, stream};
use crate::{ExampleSet, SimError, SimResult};

fn check_count(what: &str, count: usize) -> SimResult<()> {
    if count == 0 {
        return Err(SimError::out_of_range(what, ">= 1", count));
    }
    Ok(())
}

/// `count` initial scenes of `task`: obstacles, a free agent, a free goal. Scene `i` is the
/// one a [`NavigationEnv`](super::NavigationEnv) reset with seed `seed + i` starts from.
pub fn initial_scenes(
    config: &NavigationConfig,
    task: NavigationTask,
    count: usize,
    seed: u64,
) -> SimResult<Vec<Scene>> {
    config.validate()?;
    check_count("count", count)?;
    let watch = Watch::start();
    (0..count)
        .into_par_iter()
        .map(|i| {
            watch.check()?;
            draw_scene(
                config,
                task,
                &mut Rng::seed_from_u64(seed.wrapping_add(i as u64)),
            )
        })
        .collect()
}

/// The initial scenes of [`initial_scenes`], encoded as states.
pub fn initial_states(
    config: &NavigationConfig,
    task: NavigationTask,
    count: usize,
    seed: u64,
) -> SimResult<ExampleSet> {
    let scenes = initial_scenes(config, task, count, seed)?;
    Ok(encode_all(config, &scenes))
}

/// For each of the [`initial_scenes`], whether the disc swept along the straight segment
/// from the start to the goal touches nothing: the episodes a straight-to-goal agent solves
/// (in Tracking, up to its first goal).
pub fn straight_line_free(
    config: &NavigationConfig,
    task: NavigationTask,
    count: usize,
    seed: u64,
) -> SimResult<Vec<bool>> {
    let scenes = initial_scenes(config, task, count, seed)?;
    Ok(scenes
        .par_iter()
        .map(|scene| {
            CollisionChecker::new(config, &scene.obstacles).is_segment_free(scene.agent, scene.goal)
        })
        .collect())
}

/// A random example layout: obstacles, their checker, and a collision-free goal.
fn random_layout(
    config: &NavigationConfig,
    rng: &mut Rng,
) -> SimResult<(Vec<BoxObstacle>, CollisionChecker, [f32; 2])> {
    let obstacles = sample_obstacles(config, rng)?;
    let checker = CollisionChecker::new(config, &obstacles);
    let goal = sample_free_point(config, &checker, rng)?;
    Ok((obstacles, checker, goal))
}

/// Target examples: random obstacles and goal, then the agent drawn from
/// `N(g, target_std²·I)` (normalised units) until it is collision-free (A.1).
pub fn target_examples(
    config: &NavigationConfig,
    count: usize,
    seed: u64,
) -> SimResult<ExampleSet> {
    config.validate()?;
    check_count("count", count)?;
    let std_m = config.target_std * config.position_scale();
    let watch = Watch::start();
    let scenes = (0..count)
        .into_par_iter()
        .map(|i| {
            watch.check()?;
            let rng = &mut stream(seed, salt::TARGET, i as u64);
            let (obstacles, checker, goal) = random_layout(config, rng)?;
            let agent = sample_free_near(config, &checker, goal, std_m, rng)?;
            Ok(Scene {
                obstacles,
                goal,
                agent,
            })
        })
        .collect::<SimResult<Vec<_>>>()?;
    Ok(encode_all(config, &scenes))
}

/// Support examples: `num_layouts` random layouts (obstacles and goal), each with
/// `per_layout` agents drawn uniformly over its free space (A.1: 200 × 1000).
///
/// Rows come layout by layout.
pub fn support_examples(
    config: &NavigationConfig,
    num_layouts: usize,
    per_layout: usize,
    seed: u64,
) -> SimResult<ExampleSet> {
    config.validate()?;
    check_count("num_layouts", num_layouts)?;
    check_count("per_layout", per_layout)?;
    let layout = encoding::layout(config);
    let d = layout.dim();
    let watch = Watch::start();
    let blocks = (0..num_layouts)
        .into_par_iter()
        .map(|j| {
            let rng = &mut stream(seed, salt::SUPPORT, j as u64);
            let (obstacles, checker, goal) = random_layout(config, rng)?;
            let mut scene = Scene {
                obstacles,
                goal,
                agent: goal,
            };
            let mut block = vec![0.0; per_layout * d];
            for row in block.chunks_exact_mut(d) {
                watch.check()?;
                scene.agent = sample_free_point(config, &checker, rng)?;
                encoding::encode(config, &scene, scene.agent, row);
            }
            Ok(block)
        })
        .collect::<SimResult<Vec<_>>>()?;
    Ok(ExampleSet {
        layout,
        states: blocks.concat(),
    })
}

fn encode_all(config: &NavigationConfig, scenes: &[Scene]) -> ExampleSet {
    let layout = encoding::layout(config);
    let d = layout.dim();
    let mut states = vec![0.0; scenes.len() * d];
    states
        .par_chunks_exact_mut(d)
        .zip(scenes)
        .for_each(|(row, scene)| encoding::encode(config, scene, scene.agent, row));
    ExampleSet { layout, states }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::encoding::decode;

    fn cfg() -> NavigationConfig {
        NavigationConfig::default()
    }

    #[test]
    fn same_seed_gives_identical_arrays() {
        let c = cfg();
        assert_eq!(
            target_examples(&c, 500, 1).unwrap(),
            target_examples(&c, 500, 1).unwrap()
        );
        assert_ne!(
            target_examples(&c, 500, 1).unwrap(),
            target_examples(&c, 500, 2).unwrap()
        );
        assert_eq!(
            support_examples(&c, 5, 100, 9).unwrap(),
            support_examples(&c, 5, 100, 9).unwrap()
        );
        let task = NavigationTask::Tracking;
        assert_eq!(
            initial_states(&c, task, 50, 3).unwrap(),
            initial_states(&c, task, 50, 3).unwrap()
        );
    }

    #[test]
    fn every_example_is_collision_free_and_in_range() {
        let c = cfg();
        for set in [
            target_examples(&c, 2000, 4).unwrap(),
            support_examples(&c, 10, 200, 4).unwrap(),
            initial_states(&c, NavigationTask::NavigationDynamic, 500, 4).unwrap(),
        ] {
            assert_eq!(set.layout.dim(), 24);
            for i in 0..set.count() {
                let row = set.row(i);
                assert!(row.iter().all(|v| (-1.0..=1.0).contains(v)), "{row:?}");
                let scene = decode(&c, row);
                let checker = CollisionChecker::new(&c, &scene.obstacles);
                assert!(checker.is_free(scene.agent), "example {i} collides");
                assert!(checker.is_free(scene.goal), "goal {i} collides");
            }
        }
    }

    #[test]
    fn target_examples_are_spread_around_the_goal() {
        // Rejection trims the Gaussian a little near obstacles and walls; mean and spread of
        // `x - g` stay close to N(0, 0.1²) per axis.
        let c = cfg();
        let set = target_examples(&c, 20_000, 11).unwrap();
        let n = set.count() as f64;
        let (mut sum, mut sq) = ([0.0f64; 2], [0.0f64; 2]);
        for i in 0..set.count() {
            let r = set.row(i);
            for k in 0..2 {
                let d = (r[k] - r[2 + k]) as f64;
                sum[k] += d;
                sq[k] += d * d;
            }
        }
        for k in 0..2 {
            let mean = sum[k] / n;
            let std = (sq[k] / n - mean * mean).sqrt();
            assert!(mean.abs() < 0.004, "axis {k}: mean {mean}");
            assert!((std - 0.1).abs() < 0.012, "axis {k}: std {std}");
        }
    }

    #[test]
    fn support_examples_cover_the_free_space_uniformly() {
        // One layout, many agents: per-cell counts on an 8×8 grid must match each cell's
        // free-area fraction (measured on a fine sub-grid) within a χ² bound.
        let c = cfg();
        let per_layout = 200_000;
        let set = support_examples(&c, 1, per_layout, 21).unwrap();
        let scene = decode(&c, set.row(0));
        let checker = CollisionChecker::new(&c, &scene.obstacles);
        let cells = 8;
        let fine = 40;
        let mut free_area = vec![0.0f64; cells * cells];
        for cy in 0..cells {
            for cx in 0..cells {
                let mut free = 0;
                for fy in 0..fine {
                    for fx in 0..fine {
                        let u = (cx * fine + fx) as f32 + 0.5;
                        let v = (cy * fine + fy) as f32 + 0.5;
                        let x = -1.0 + 2.0 * u / (cells * fine) as f32;
                        let y = -1.0 + 2.0 * v / (cells * fine) as f32;
                        let s = c.position_scale();
                        free += checker.is_free([x * s, y * s]) as usize;
                    }
                }
                free_area[cy * cells + cx] = free as f64 / (fine * fine) as f64;
            }
        }
        let total: f64 = free_area.iter().sum();
        let mut counts = vec![0usize; cells * cells];
        for i in 0..set.count() {
            let r = set.row(i);
            let cx = (((r[0] + 1.0) / 2.0 * cells as f32) as usize).min(cells - 1);
            let cy = (((r[1] + 1.0) / 2.0 * cells as f32) as usize).min(cells - 1);
            counts[cy * cells + cx] += 1;
        }
        let mut chi2 = 0.0;
        let mut dof = 0;
        for (count, area) in counts.iter().zip(&free_area) {
            let expected = per_layout as f64 * area / total;
            if expected > 50.0 {
                chi2 += (*count as f64 - expected).powi(2) / expected;
                dof += 1;
            } else {
                // Cells (almost) fully blocked get (almost) nothing.
                assert!((*count as f64) < 50.0 + 5.0 * expected.max(1.0));
            }
        }
        // The fine grid estimates areas with a small error of its own, so allow 3× dof
        // (a wrong sampler, e.g. one that rejects near walls too often, gives ≫ 10×).
        assert!(dof > 30, "{dof}");
        assert!(chi2 < 3.0 * dof as f64, "chi2 {chi2} for {dof} cells");
    }

    #[test]
    fn zero_counts_are_refused() {
        let c = cfg();
        assert!(matches!(
            target_examples(&c, 0, 1),
            Err(SimError::OutOfRange { .. })
        ));
        assert!(support_examples(&c, 0, 5, 1).is_err());
        assert!(support_examples(&c, 5, 0, 1).is_err());
    }
}

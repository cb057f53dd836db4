//! Simulation throughput: support examples per second and environment steps per second.
//!
//! `cargo bench --bench sim` prints criterion's table; the `thrpt` column is the rate
//! (examples/s or env-steps/s).

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dualgf_sim::VecEnv;
use dualgf_sim::balls::{BallConfig, BallWorld, env::draw_initial_scene};
use dualgf_sim::navigation::{
    NavigationConfig, NavigationEnv, NavigationTask, Picture, Renderer, render, samplers,
};
use dualgf_sim::rooms::env::shuffle;
use dualgf_sim::rooms::{RoomConfig, RoomSet, RoomWorld, Split};
use dualgf_sim::seeding;

fn support_examples(c: &mut Criterion) {
    let cfg = NavigationConfig::default();
    let mut group = c.benchmark_group("support_examples");
    // The paper's 200 layouts × 1000 agents (App. A.1).
    let (layouts, per_layout) = (200, 1000);
    group.throughput(Throughput::Elements((layouts * per_layout) as u64));
    group.sample_size(10);
    group.bench_function("200x1000", |b| {
        b.iter(|| black_box(samplers::support_examples(&cfg, layouts, per_layout, 0).unwrap()))
    });
    group.finish();
}

fn env_steps(c: &mut Criterion) {
    let cfg = Arc::new(NavigationConfig::default());
    let mut group = c.benchmark_group("env_step");
    for b in [1usize, 64, 1024] {
        let envs = (0..b as u64)
            .map(|i| NavigationEnv::new(cfg.clone(), NavigationTask::Tracking, i).unwrap())
            .collect();
        let mut env = VecEnv::new(envs).unwrap();
        let actions: Vec<f32> = (0..2 * b)
            .map(|i| ((i as f32) * 0.61).sin() * 0.3)
            .collect();
        group.throughput(Throughput::Elements(b as u64));
        group.bench_with_input(BenchmarkId::from_parameter(b), &b, |bench, _| {
            bench.iter(|| black_box(env.step(&actions).unwrap()))
        });
    }
    group.finish();
}

/// Navigation (dynamic) steps with and without the free-motion fast path, side by side, for
/// two motions: `goal_seeking` heads for the goal at `v_max` (on these scenes most such
/// agents end up pressed against a box, so most steps are contacts), `circling` turns the
/// command by 2π/20 per step (a 19 mm circle at `v_max`, mostly in free space, as DualGF's
/// episodes are: ACN 0.01–0.07). Episodes restart every 100 steps (not timed).
fn fast_path(c: &mut Criterion) {
    let mut group = c.benchmark_group("navigation_step");
    group.sample_size(20);
    for (motion, b) in [("goal_seeking", 1024), ("circling", 1), ("circling", 1024)] {
        for fast in [true, false] {
            let cfg = Arc::new(NavigationConfig {
                free_motion_fast_path: fast,
                ..NavigationConfig::default()
            });
            let envs = (0..b as u64)
                .map(|i| NavigationEnv::new(cfg.clone(), NavigationTask::NavigationDynamic, i))
                .collect::<Result<Vec<_>, _>>()
                .unwrap();
            let mut env = VecEnv::new(envs).unwrap();
            let d = env.layout().dim();
            let mut states = vec![0.0; b * d];
            let mut actions = vec![0.0; 2 * b];
            let mut elapsed = 0;
            let name = format!(
                "{motion}/{}",
                if fast { "fast_path" } else { "rapier_only" }
            );
            group.throughput(Throughput::Elements(b as u64));
            group.bench_with_input(BenchmarkId::new(name, b), &b, |bench, _| {
                // Only the steps are timed; the resets (which draw scenes) are not.
                bench.iter_custom(|iters| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iters {
                        if elapsed % 100 == 0 {
                            env.reset(None, None).unwrap();
                        }
                        elapsed += 1;
                        env.observe(&mut states);
                        let turn = elapsed as f32 * std::f32::consts::TAU / 20.0;
                        for (s, a) in states.chunks_exact(d).zip(actions.chunks_exact_mut(2)) {
                            let command = match motion {
                                "goal_seeking" => [(s[2] - s[0]) * 100.0, (s[3] - s[1]) * 100.0],
                                _ => [0.3 * turn.cos(), 0.3 * turn.sin()],
                            };
                            a.copy_from_slice(&command);
                        }
                        let start = std::time::Instant::now();
                        black_box(env.step(&actions).unwrap());
                        total += start.elapsed();
                    }
                    total
                })
            });
        }
    }
    group.finish();
}

/// One Ball Rearrangement env step (21 balls, 4 sub-steps, contacts counted after each) of
/// a bare [`BallWorld`], under random velocity commands in ±v_max (the commands of
/// `benches/bench_balls.py`, which times the same step from Python against PyBullet).
/// Times single steps of 100-step episodes, each episode from a fresh world (`make`; its
/// building is not timed); `step(world, k)` runs step `k` of an episode.
fn time_episode_steps<W, R>(
    bench: &mut criterion::Bencher<'_>,
    make: impl Fn() -> W,
    mut step: impl FnMut(&mut W, usize) -> R,
) {
    let mut world = make();
    let mut elapsed = 0;
    bench.iter_custom(|iters| {
        let mut total = std::time::Duration::ZERO;
        for _ in 0..iters {
            if elapsed % 100 == 0 {
                world = make();
            }
            let start = std::time::Instant::now();
            black_box(step(&mut world, elapsed % 100));
            total += start.elapsed();
            elapsed += 1;
        }
        total
    })
}

/// Each 100-step episode restarts from the same settled scene (rebuilding the world is
/// not timed).
fn ball_step(c: &mut Criterion) {
    let cfg = BallConfig::default();
    let mut rng = seeding::stream(0, 0, 0);
    let scene = draw_initial_scene(&cfg, cfg.num_balls(), &mut rng).unwrap();
    let commands: Vec<Vec<f32>> = (0..100)
        .map(|k| {
            (0..2 * scene.positions.len())
                .map(|i| ((k * 97 + i * 31) as f32 * 0.377).sin() * cfg.v_max)
                .collect()
        })
        .collect();
    let mut group = c.benchmark_group("ball_step");
    group.throughput(Throughput::Elements(1));
    group.bench_function("21_balls", |bench| {
        time_episode_steps(
            bench,
            || BallWorld::new(&cfg, &scene.positions, &scene.classes),
            |world, k| world.step(&commands[k]),
        )
    });
    group.finish();
}

/// One environment step (8 sub-steps) of an 8-object room, shuffled from the first 8-object
/// test room; each 100-step episode restarts from it (rebuilding the world is not timed).
fn room_step(c: &mut Criterion) {
    let cfg = RoomConfig::default();
    let set = RoomSet::shared();
    let test = set.indices(Split::Test);
    let eight = test
        .iter()
        .find(|&&i| set.rooms[i].objects.len() == 8)
        .expect("a test room of 8 objects");
    let room = shuffle(&cfg, &set.rooms[*eight], &mut seeding::stream(0, 0, 0)).unwrap();
    let commands: Vec<Vec<f32>> = (0..100)
        .map(|k| {
            (0..24)
                .map(|i| ((k * 97 + i * 31) as f32 * 0.377).sin() * cfg.v_max)
                .collect()
        })
        .collect();
    let mut group = c.benchmark_group("room_step");
    group.throughput(Throughput::Elements(1));
    group.bench_function("8_objects", |bench| {
        time_episode_steps(
            bench,
            || RoomWorld::new(&cfg, &room),
            |world, k| world.step(&commands[k]),
        )
    });
    group.finish();
}

/// Pictures of Navigation scenes per second (App. D.4's 64 × 64 × 3 images, with the goal),
/// on one core: 1000 scenes of 4 boxes drawn from their normalised states.
fn render_images(c: &mut Criterion) {
    let cfg = NavigationConfig::default();
    let examples = samplers::support_examples(&cfg, 1000, 1, 0).unwrap();
    let renderer = Renderer::new(&cfg);
    let dim = render::state_dim(&cfg);
    let count = examples.states.len() / dim;
    let mut images = vec![0u8; count * render::IMAGE_BYTES];
    let mut group = c.benchmark_group("render");
    group.throughput(Throughput::Elements(count as u64));
    group.bench_function("navigation_64x64", |bench| {
        bench.iter(|| {
            renderer
                .render_states(&examples.states, Picture::WithGoal, &mut images)
                .unwrap();
            black_box(&images);
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    render_images,
    support_examples,
    env_steps,
    fast_path,
    ball_step,
    room_step
);
criterion_main!(benches);

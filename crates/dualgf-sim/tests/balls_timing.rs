//! Timings of the ball family (ignored by default; run in release):
//! `cargo test -p dualgf-sim --release --test balls_timing -- --ignored --nocapture`.

use std::sync::Arc;
use std::time::Instant;

use dualgf_sim::balls::samplers::{self, target_positions};
use dualgf_sim::balls::scene::closest_pair;
use dualgf_sim::balls::{BallConfig, BallEnv, BallTask, BallWorld};
use dualgf_sim::seeding::{salt, stream};
use dualgf_sim::{Environment, FamilyEnv};

fn config() -> BallConfig {
    let mut c = BallConfig::default();
    if let Ok(v) = std::env::var("BALLS_LENGTH_UNIT") {
        c.length_unit = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("BALLS_OVERLAP") {
        let v: Vec<f32> = v.split(',').map(|x| x.parse().unwrap()).collect();
        c.overlap_contact_frequency = v[0];
        c.overlap_contact_damping = v[1];
        c.overlap_max_corrective_velocity = v[2];
    }
    if let Ok(v) = std::env::var("BALLS_TOL") {
        c.overlap_tolerance = v.parse().unwrap();
    }
    c
}

#[test]
#[ignore]
fn overlap_removal_statistics() {
    let c = config();
    for task in BallTask::ALL {
        let (mut steps, mut worst, mut max_steps) = (0usize, f32::INFINITY, 0usize);
        let classes = c.classes(21);
        let t = Instant::now();
        let count = 2000;
        for i in 0..count {
            let rng = &mut stream(1, salt::TARGET, i);
            let p = target_positions(&c, task, 21, rng).unwrap();
            let mut w = BallWorld::new(&c, &p, &classes);
            let s = w.remove_overlaps().unwrap();
            steps += s;
            max_steps = max_steps.max(s);
            let (gap, _, _) = closest_pair(w.positions(), c.ball_radius).unwrap();
            worst = worst.min(gap);
        }
        println!(
            "{}: mean {:.1} sub-steps, max {max_steps}, worst gap {worst:e} m, {:.1} µs/example",
            task.name(),
            steps as f64 / count as f64,
            t.elapsed().as_secs_f64() * 1e6 / count as f64
        );
    }
}

#[test]
#[ignore]
fn env_step_time() {
    let c = Arc::new(config());
    let mut env = BallEnv::new(c.clone(), BallTask::Clustering, 0).unwrap();
    let scene = env.scene();
    let mut times = Vec::new();
    let mut collisions = 0;
    for episode in 0..20 {
        env.reset_to_scene(scene.clone(), None).unwrap();
        for k in 0..100 {
            let a: Vec<f32> = (0..42)
                .map(|j| ((j * 7 + k * 3 + episode) as f32 * 0.37).sin() * 0.3)
                .collect();
            let t = Instant::now();
            let tr = env.step(&a);
            times.push(t.elapsed().as_secs_f64() * 1e6);
            collisions += tr.collisions;
        }
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "env step (21 balls, 4 sub-steps): median {:.1} µs, p90 {:.1} µs ({} collisions)",
        times[times.len() / 2],
        times[times.len() * 9 / 10],
        collisions
    );
}

#[test]
#[ignore]
fn sampler_throughput() {
    let c = config();
    let count: usize = std::env::var("BALLS_COUNT")
        .map(|v| v.parse().unwrap())
        .unwrap_or(100_000);
    println!("rayon threads: {}", rayon::current_num_threads());
    for task in BallTask::ALL {
        let t = Instant::now();
        let set = samplers::target_examples(&c, task, count, 0).unwrap();
        assert_eq!(set.count(), count);
        println!(
            "{count} {} target examples: {:.1} s",
            task.name(),
            t.elapsed().as_secs_f64()
        );
    }
    let t = Instant::now();
    let set = samplers::support_examples(&c, count, 0).unwrap();
    assert_eq!(set.count(), count);
    println!(
        "{count} support examples (30 balls): {:.1} s",
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    samplers::initial_states(&c, BallTask::Clustering, count, 0).unwrap();
    println!("{count} initial states: {:.1} s", t.elapsed().as_secs_f64());
}

#[test]
#[ignore]
fn world_cost_breakdown() {
    let c = config();
    let classes = c.classes(21);
    let (mut build, mut first, mut rest, mut nrest) = (0.0, 0.0, 0.0, 0);
    let count = 2000;
    for i in 0..count {
        let rng = &mut stream(1, salt::TARGET, i);
        let p = target_positions(&c, BallTask::Clustering, 21, rng).unwrap();
        let t = Instant::now();
        let mut w = BallWorld::new(&c, &p, &classes);
        build += t.elapsed().as_secs_f64();
        let t = Instant::now();
        w.step(&[0.0; 42]);
        first += t.elapsed().as_secs_f64();
        let t = Instant::now();
        for _ in 0..5 {
            w.step(&[0.0; 42]);
        }
        rest += t.elapsed().as_secs_f64();
        nrest += 5;
    }
    println!(
        "build {:.1} µs, first env step {:.1} µs, later env steps {:.1} µs",
        build * 1e6 / count as f64,
        first * 1e6 / count as f64,
        rest * 1e6 / nrest as f64
    );
}

//! Timings of the ball family (ignored by default; run in release):
//! `cargo test -p dualgf-sim --release --test balls_timing -- --ignored --nocapture`.

use std::sync::Arc;
use std::time::Instant;

use dualgf_sim::balls::samplers::{self, target_positions};
use dualgf_sim::balls::scene::closest_pair;
use dualgf_sim::balls::{BallConfig, BallEnv, BallTask, BallWorld};
use dualgf_sim::seeding::{salt, stream};
use dualgf_sim::{Environment, FamilyEnv, SupportProcedure};

fn config() -> BallConfig {
    let mut c = BallConfig::default();
    if let Ok(v) = std::env::var("BALLS_LENGTH_UNIT") {
        c.length_unit = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("BALLS_CONTACT") {
        let v: Vec<f32> = v.split(',').map(|x| x.parse().unwrap()).collect();
        c.contact_frequency = v[0];
        c.contact_damping = v[1];
        c.max_corrective_velocity = v[2];
        c.solver_iterations = v[3] as usize;
        c.prediction_distance = v[4];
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
    let count: u64 = std::env::var("BALLS_COUNT")
        .map(|v| v.parse().unwrap())
        .unwrap_or(2000);
    let kinds: [(&str, usize); 5] = [
        ("circling", 21),
        ("clustering", 21),
        ("circling-clustering", 21),
        ("initial", 21),
        ("support", 30),
    ];
    for (kind, n) in kinds {
        let classes = c.classes(n);
        let mut steps = Vec::new();
        let mut worst = f32::INFINITY;
        let t = Instant::now();
        for i in 0..count {
            let rng = &mut stream(1, salt::TARGET, i);
            let p = match kind {
                "initial" | "support" => dualgf_sim::balls::env::draw_uniform_positions(&c, n, rng),
                task => target_positions(&c, BallTask::from_name(task).unwrap(), n, rng).unwrap(),
            };
            let mut w = BallWorld::new(&c, &p, &classes);
            steps.push(w.remove_overlaps().unwrap());
            let (gap, _, _) = closest_pair(w.positions(), c.ball_radius).unwrap();
            worst = worst.min(gap);
        }
        let per = t.elapsed().as_secs_f64() * 1e6 / count as f64;
        let mean = steps.iter().sum::<usize>() as f64 / count as f64;
        steps.sort();
        let q = |f: f64| steps[((steps.len() - 1) as f64 * f) as usize];
        println!(
            "{kind}: sub-steps mean {mean:.1}, median {}, p99 {}, p99.9 {}, max {}; worst gap \
             {worst:e} m; {per:.1} µs/example",
            q(0.5),
            q(0.99),
            q(0.999),
            q(1.0)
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
    for procedure in [SupportProcedure::Paper, SupportProcedure::Uniform] {
        let t = Instant::now();
        let set = samplers::support_examples(&c, count, procedure, 0).unwrap();
        assert_eq!(set.count(), count);
        println!(
            "{count} support examples (30 balls, {procedure:?}): {:.1} s",
            t.elapsed().as_secs_f64()
        );
    }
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

#[test]
#[ignore]
fn penetration_during_episodes() {
    use rand::RngExt;
    let c = Arc::new(config());
    for crowd in [true, false] {
        let (mut deepest, mut outside, mut invalid) = (0.0f32, 0.0f32, 0);
        let mut rng = stream(0, 99, 0);
        let t = Instant::now();
        for seed in 0..50 {
            let mut env = BallEnv::new(c.clone(), BallTask::Clustering, seed).unwrap();
            // Half the episodes: every ball driven towards the centre (a crowd); half random.
            for _ in 0..100 {
                let a: Vec<f32> = if crowd {
                    env.positions()
                        .iter()
                        .flat_map(|p| [-p[0], -p[1]])
                        .collect()
                } else {
                    (0..42).map(|_| rng.random_range(-0.3f32..0.3)).collect()
                };
                env.step(&a);
                let (gap, _, _) = closest_pair(env.positions(), c.ball_radius).unwrap();
                deepest = deepest.min(gap);
                let o = env
                    .positions()
                    .iter()
                    .flatten()
                    .fold(0.0f32, |m, x| m.max(x.abs()));
                outside = outside.max(o - c.position_scale());
                if env.scene().validate(&c).is_err() {
                    invalid += 1;
                }
            }
        }
        println!(
            "crowd {crowd}: deepest overlap {:.6} m, furthest past the wall limit {:.6} m, invalid scenes {invalid}, {:.1} µs/step",
            -deepest,
            outside,
            t.elapsed().as_secs_f64() * 1e6 / 5000.0
        );
    }
}

//! Simulation throughput: support examples per second and environment steps per second.
//!
//! `cargo bench --bench sim` prints criterion's table; the `thrpt` column is the rate
//! (examples/s or env-steps/s).

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dualgf_sim::VecEnv;
use dualgf_sim::navigation::{NavigationConfig, NavigationEnv, NavigationTask, samplers};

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

criterion_group!(benches, support_examples, env_steps);
criterion_main!(benches);

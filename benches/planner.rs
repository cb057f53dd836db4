//! Per-step latency of DualGF with the shipped fields, evaluated natively (the core reads the
//! field files itself, as `dualgf.plan` runs them), against PRM (its planning time per
//! episode, re-planning in Tracking included, divided by the steps, as the paper's Table 2
//! counts it). Where the Python package is importable, a row with the same networks called
//! back in PyTorch once per step (the path of any network the core does not implement).
//!
//! Both are timed as whole environment steps (planner + physics) over full episodes.
//!
//! `cargo bench --bench planner`

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use _core::planning::PyFields;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use dualgf_core::baselines::{PrmConfig, PrmPlanner, PrmPlannerConfig};
use dualgf_core::networks::{FieldFile, NativeFields};
use dualgf_core::{DualGfConfig, LambdaRule, StepNorm, run_dualgf, run_policies};
use dualgf_sim::navigation::{NavigationConfig, NavigationEnv, NavigationTask};
use dualgf_sim::{Environment, VecEnv};
use pyo3::prelude::*;

const TASKS: [NavigationTask; 2] = [NavigationTask::NavigationDynamic, NavigationTask::Tracking];

/// DualGF's λ settings per task: `(task, λ_0, c′)` of `DUALGF_PARAMS` in
/// python/dualgf/families/navigation.py, μ_λ and the clip of `DualGFParams`'s defaults
/// (python/dualgf/planners.py); `tests/test_native_fields.py` checks that they agree.
const DUALGF_SETTINGS: [(&str, f32, f32); 2] =
    [("navigation-dynamic", 16.0, 0.0), ("tracking", 16.0, 0.0)];
/// μ_λ (paper §4.1) and the λ gradient's clip (App. D.7), `DualGFParams`'s defaults.
const MU_LAMBDA: f32 = 0.01;
const LAMBDA_GRAD_CLIP: f32 = 10.0;

fn env(task: NavigationTask, seed: u64) -> VecEnv<NavigationEnv> {
    let cfg = Arc::new(NavigationConfig::default());
    VecEnv::new(vec![NavigationEnv::new(cfg, task, seed).unwrap()]).unwrap()
}

/// The shipped Navigation field file of `kind`.
fn shipped(kind: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("python/dualgf/data/fields")
        .join(format!("navigation-{kind}.safetensors"))
}

/// The shipped fields, natively, read by the core from the package's files.
fn native_fields() -> NativeFields {
    let read = |kind| FieldFile::read(shipped(kind)).unwrap_or_else(|e| panic!("{e}"));
    NativeFields::from_files(&read("target"), &read("support")).unwrap_or_else(|e| panic!("{e}"))
}

fn config(task: NavigationTask) -> DualGfConfig {
    let (_, lambda0, c_prime) = DUALGF_SETTINGS
        .iter()
        .copied()
        .find(|(name, ..)| *name == task.name())
        .expect("a setting per benchmarked task");
    DualGfConfig {
        v_max: NavigationConfig::default().v_max,
        lambda0,
        mu_lambda: MU_LAMBDA,
        c_prime,
        lambda_grad_clip: LAMBDA_GRAD_CLIP,
        rule: LambdaRule::Adaptive,
        step_norm: StepNorm::Euclidean,
        settle: None,
    }
}

/// The shipped fields as two PyTorch callbacks (`dualgf.plan(..., field_backend="python")`),
/// or `None` when the Python package is not importable.
fn python_fields() -> Option<PyFields> {
    Python::initialize();
    let loaded = Python::attach(|py| -> PyResult<PyFields> {
        py.import("torch")?.call_method1("set_num_threads", (1,))?;
        let fields = py
            .import("dualgf.planning")?
            .call_method0("load_shipped_fields")?;
        let (target, support): (Bound<PyAny>, Bound<PyAny>) = fields.extract()?;
        for field in [&target, &support] {
            field.call_method1("warm_up", (1,))?;
        }
        Ok(PyFields::new(target.unbind(), support.unbind(), 24, 2))
    });
    loaded
        .map_err(|err| {
            eprintln!(
                "skipping the Python-callback rows: the Python package is not importable \
                 ({err}); `pip install .` adds them"
            )
        })
        .ok()
}

/// Runs `iters` steps in whole episodes (fresh seeded episode each time) and returns the
/// time of the steps alone.
fn per_step(iters: u64, horizon: usize, mut episode: impl FnMut(u64) -> Duration) -> Duration {
    let episodes = iters.div_ceil(horizon as u64);
    let total: Duration = (0..episodes).map(&mut episode).sum();
    total.mul_f64(iters as f64 / (episodes * horizon as u64) as f64)
}

fn dualgf_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step_latency_b1");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    let horizon = NavigationConfig::default().horizon;
    let mut python = python_fields();
    for task in TASKS {
        let config = config(task);
        let mut native = native_fields();
        group.bench_function(BenchmarkId::new("dualgf-native", task.name()), |b| {
            b.iter_custom(|iters| {
                per_step(iters, horizon, |seed| {
                    let mut e = env(task, seed);
                    let start = Instant::now();
                    black_box(run_dualgf(&mut e, &mut native, &config, horizon).unwrap());
                    start.elapsed()
                })
            })
        });
        if let Some(fields) = python.as_mut() {
            group.bench_function(BenchmarkId::new("dualgf-python", task.name()), |b| {
                b.iter_custom(|iters| {
                    per_step(iters, horizon, |seed| {
                        let mut e = env(task, seed);
                        let start = Instant::now();
                        black_box(run_dualgf(&mut e, fields, &config, horizon).unwrap());
                        start.elapsed()
                    })
                })
            });
        }
        for samples in [500, 2000] {
            let nav = NavigationConfig::default();
            let id = BenchmarkId::new(format!("prm{samples}"), task.name());
            group.bench_function(id, |b| {
                b.iter_custom(|iters| {
                    per_step(iters, horizon, |seed| {
                        let mut e = env(task, seed);
                        let config = PrmPlannerConfig {
                            prm: PrmConfig {
                                num_samples: samples,
                                ..PrmConfig::default()
                            },
                            ..PrmPlannerConfig::default()
                        };
                        let mut planner = PrmPlanner::new(config, &nav).unwrap();
                        planner.reset(seed);
                        let mut policies = [planner];
                        let start = Instant::now();
                        black_box(run_policies(&mut e, &mut policies, horizon).unwrap());
                        assert_eq!(e.envs()[0].elapsed(), horizon);
                        start.elapsed()
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, dualgf_step);
criterion_main!(benches);

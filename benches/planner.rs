//! Per-step latency of DualGF, with the shipped fields called through the same paths as
//! `dualgf.plan` (one fused TorchScript callback; the native evaluator), against PRM (its planning time per episode, re-planning
//! in Tracking included, divided by the steps, as the paper's Table 2 counts it).
//!
//! Both are timed as whole environment steps (planner + physics) over full episodes.
//! Needs the Python package and torch importable (`pip install .`); without them it says so
//! and skips the DualGF group.
//!
//! `cargo bench --bench planner`

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use _core::planning::PyFields;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use dualgf_core::baselines::{PrmConfig, PrmPlanner, PrmPlannerConfig};
use dualgf_core::networks::NativeFields;
use dualgf_core::{DualGfConfig, LambdaRule, StepNorm, run_dualgf, run_policies};
use dualgf_sim::navigation::{NavigationConfig, NavigationEnv, NavigationTask};
use dualgf_sim::{Environment, VecEnv};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyModule};

const TASKS: [NavigationTask; 2] = [NavigationTask::NavigationDynamic, NavigationTask::Tracking];

fn env(task: NavigationTask, seed: u64) -> VecEnv<NavigationEnv> {
    let cfg = Arc::new(NavigationConfig::default());
    VecEnv::new(vec![NavigationEnv::new(cfg, task, seed).unwrap()]).unwrap()
}

/// The shipped fields (as a TorchScript callback and natively) and the task's DualGF
/// settings, from the Python package.
fn load_fields(task: NavigationTask) -> PyResult<(PyFields, NativeFields, DualGfConfig)> {
    Python::initialize();
    Python::attach(|py| {
        let planning = py.import("dualgf.planning")?;
        let planners = py.import("dualgf.planners")?;
        let fields = planning.call_method0("load_shipped_fields")?;
        let (target, support): (Bound<PyAny>, Bound<PyAny>) = fields.extract()?;
        // As `plan` runs them: one fused call per step, on one torch thread (B = 1).
        let fused = py
            .import("dualgf.fields.fused")?
            .getattr("FusedFields")?
            .call1((&target, &support))?;
        py.import("torch")?.call_method1("set_num_threads", (1,))?;
        fused.call_method1("warm_up", (1,))?;
        // Built here from the networks' descriptions: this binary links its own copy of the
        // bindings, whose classes are not the imported module's.
        let native_module = py.import("dualgf.fields.native")?;
        let target_net = describe(&native_module, &target)?;
        let support_net = describe(&native_module, &support)?;
        let native = _core::networks::NativeFields::from_descriptions(&target_net, &support_net)
            .map_err(PyErr::from)?
            .core();
        let params = planners.call_method1("default_params", ("dualgf", task.name()))?;
        let nav = NavigationConfig::default();
        let config = DualGfConfig {
            v_max: nav.v_max,
            lambda0: params.getattr("lambda0")?.extract()?,
            mu_lambda: params.getattr("mu_lambda")?.extract()?,
            c_prime: params.getattr("c_prime")?.extract()?,
            lambda_grad_clip: params.getattr("lambda_grad_clip")?.extract()?,
            rule: LambdaRule::Adaptive,
            step_norm: StepNorm::Euclidean,
            settle: None,
        };
        Ok((PyFields::fused(fused.unbind(), 24, 2), native, config))
    })
}

/// `dualgf.fields.native.network_description(field)`.
fn describe<'py>(
    module: &Bound<'py, PyModule>,
    field: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    Ok(module
        .call_method1("network_description", (field,))?
        .cast_into::<PyDict>()?)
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
    for task in TASKS {
        match load_fields(task) {
            Err(err) => {
                eprintln!(
                    "skipping DualGF on {}: the Python package or torch is not importable \
                     ({err}); run `pip install .` first",
                    task.name()
                );
            }
            Ok((mut fields, mut native, config)) => {
                group.bench_function(BenchmarkId::new("dualgf", task.name()), |b| {
                    b.iter_custom(|iters| {
                        per_step(iters, horizon, |seed| {
                            let mut e = env(task, seed);
                            let start = Instant::now();
                            black_box(run_dualgf(&mut e, &mut fields, &config, horizon).unwrap());
                            start.elapsed()
                        })
                    })
                });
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
            }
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

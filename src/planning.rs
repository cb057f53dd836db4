//! Bindings of the planner loop: Python callables as the score fields.

use dualgf_core::baselines::{
    ConfigError, PotentialField, PotentialFieldConfig, PrmConfig, PrmPlanner, PrmPlannerConfig,
};
use dualgf_core::metrics::EpisodeMetrics;
use dualgf_core::{
    DualGfConfig, EnvPolicy, FieldPair, LambdaRule, PlanError, RolloutRecord, run_dualgf,
    run_policies,
};
use dualgf_sim::VecEnv;
use dualgf_sim::navigation::NavigationEnv;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{CoreError, new_error};
use crate::navigation::NavigationVecEnv;

/// Registers this module's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_dualgf_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(run_prm_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(run_potential_field_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(summarize_episodes, m)?)?;
    Ok(())
}

/// Two Python callables `f(states: float32[B, d]) -> float32[B, d_a]`.
///
/// The loop runs with the GIL released; each evaluation re-attaches, copies the states into
/// one fresh numpy array that both callables receive (so a callable may keep it), and reads
/// their outputs in place.
pub struct PyFields {
    target: Py<PyAny>,
    support: Py<PyAny>,
    dim: usize,
    agent_dim: usize,
}

impl PyFields {
    /// Fields from two callables, for states of dimension `dim` with an agent part of
    /// `agent_dim` entries.
    pub fn new(target: Py<PyAny>, support: Py<PyAny>, dim: usize, agent_dim: usize) -> Self {
        PyFields {
            target,
            support,
            dim,
            agent_dim,
        }
    }

    fn read_output(
        &self,
        which: &str,
        out: &Bound<'_, PyAny>,
        batch: usize,
        dest: &mut [f32],
    ) -> PyResult<()> {
        let expected = || {
            format!(
                "a float32 numpy array of shape ({batch}, {})",
                self.agent_dim
            )
        };
        let array = out.cast::<PyArray2<f32>>().map_err(|_| {
            let got = match (out.getattr("dtype"), out.getattr("shape")) {
                (Ok(d), Ok(s)) => format!("dtype {d}, shape {s}"),
                _ => format!("a {}", out.get_type()),
            };
            new_error(
                "FieldOutputError",
                format!("the {which} field must return {}, got {got}", expected()),
            )
        })?;
        if array.shape() != [batch, self.agent_dim] {
            return Err(new_error(
                "FieldOutputError",
                format!(
                    "the {which} field must return {}, got shape {:?}",
                    expected(),
                    array.shape()
                ),
            ));
        }
        let view = array.readonly();
        match view.as_slice() {
            Ok(slice) => dest.copy_from_slice(slice),
            Err(_) => dest
                .iter_mut()
                .zip(view.as_array().iter())
                .for_each(|(d, v)| *d = *v),
        }
        Ok(())
    }
}

impl FieldPair for PyFields {
    type Error = PyErr;

    fn evaluate(
        &mut self,
        states: &[f32],
        batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> PyResult<()> {
        Python::attach(|py| {
            let input = Array2::from_shape_vec((batch, self.dim), states.to_vec())
                .expect("B × d states")
                .into_pyarray(py);
            let out = self.target.bind(py).call1((input.clone(),))?;
            self.read_output("target", &out, batch, target)?;
            if let Some(support) = support {
                let out = self.support.bind(py).call1((input,))?;
                self.read_output("support", &out, batch, support)?;
            }
            Ok(())
        })
    }
}

fn rule(name: &str) -> PyResult<LambdaRule> {
    match name {
        "adaptive" => Ok(LambdaRule::Adaptive),
        "fixed" => Ok(LambdaRule::Fixed),
        "zero" => Ok(LambdaRule::Zero),
        other => Err(new_error(
            "InvalidInputError",
            format!("lambda rule must be 'adaptive', 'fixed' or 'zero', got {other:?}"),
        )),
    }
}

/// The arrays of a rollout record, step-major: `states (T+1, B, d)`, `actions (T, B, a)`,
/// `rewards (T, B)`, `collisions (T, B)`, `lambdas (T, B)` (when recorded), and the
/// per-step wall times `policy_seconds`, `simulation_seconds` (T,).
pub fn record_dict(py: Python<'_>, r: RolloutRecord) -> PyResult<Bound<'_, PyDict>> {
    let (t, b) = (r.steps, r.batch);
    let bad = |_| pyo3::exceptions::PyRuntimeError::new_err("rollout arrays of inconsistent size");
    let dict = PyDict::new(py);
    dict.set_item(
        "states",
        Array3::from_shape_vec((t + 1, b, r.dim), r.states)
            .map_err(bad)?
            .into_pyarray(py),
    )?;
    dict.set_item(
        "actions",
        Array3::from_shape_vec((t, b, r.action_dim), r.actions)
            .map_err(bad)?
            .into_pyarray(py),
    )?;
    dict.set_item(
        "rewards",
        Array2::from_shape_vec((t, b), r.rewards)
            .map_err(bad)?
            .into_pyarray(py),
    )?;
    dict.set_item(
        "collisions",
        Array2::from_shape_vec((t, b), r.collisions)
            .map_err(bad)?
            .into_pyarray(py),
    )?;
    if !r.lambdas.is_empty() {
        dict.set_item(
            "lambdas",
            Array2::from_shape_vec((t, b), r.lambdas)
                .map_err(bad)?
                .into_pyarray(py),
        )?;
    }
    dict.set_item(
        "policy_seconds",
        Array1::from(r.times.policy).into_pyarray(py),
    )?;
    dict.set_item(
        "simulation_seconds",
        Array1::from(r.times.simulation).into_pyarray(py),
    )?;
    Ok(dict)
}

/// Runs DualGF for `steps` steps on `env` from its current states, calling `target` and
/// `support` once per step on the whole batch. A callback's exception propagates
/// unchanged; the loop stops cleanly at that step.
#[pyfunction]
#[pyo3(signature = (env, target, support, *, steps, v_max, lambda0,
                    mu_lambda, c_prime, lambda_grad_clip, rule_name))]
#[allow(clippy::too_many_arguments)]
fn run_dualgf_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, NavigationVecEnv>,
    target: Py<PyAny>,
    support: Py<PyAny>,
    steps: usize,
    v_max: f32,
    lambda0: f32,
    mu_lambda: f32,
    c_prime: f32,
    lambda_grad_clip: f32,
    rule_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let config = DualGfConfig {
        v_max,
        lambda0,
        mu_lambda,
        c_prime,
        lambda_grad_clip,
        rule: rule(rule_name)?,
    };
    let inner = &mut env.inner;
    let mut fields = PyFields {
        target,
        support,
        dim: inner.layout().dim(),
        agent_dim: inner.layout().agent_dim,
    };
    let record = py
        .detach(|| run_dualgf(inner, &mut fields, &config, steps))
        .map_err(|e| match e {
            PlanError::Field { source, .. } => source,
            PlanError::BadFieldOutput { .. } => new_error("FieldOutputError", e.to_string()),
            PlanError::Sim(sim) => CoreError(sim).into(),
            PlanError::Config(msg) => new_error("InvalidInputError", msg),
        })?;
    record_dict(py, record)
}

/// A baseline's bad setting as `InvalidInputError`.
fn config_error(e: ConfigError) -> PyErr {
    new_error("InvalidInputError", e.to_string())
}

/// Runs one policy per environment with the GIL released; the record as a dict.
fn run_baseline<'py, P: EnvPolicy<NavigationEnv>>(
    py: Python<'py>,
    env: &mut VecEnv<NavigationEnv>,
    policies: &mut [P],
    steps: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let record = py
        .detach(|| run_policies(env, policies, steps))
        .map_err(CoreError)?;
    record_dict(py, record)
}

/// Runs the PRM baseline (one re-planning policy per environment) for `steps` steps.
/// Episode `i`'s roadmaps are seeded from `seed + i`.
#[pyfunction]
#[pyo3(signature = (env, *, steps, num_samples, k_neighbours, max_edge_length, seed))]
fn run_prm_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, NavigationVecEnv>,
    steps: usize,
    num_samples: usize,
    k_neighbours: usize,
    max_edge_length: f32,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let inner = &mut env.inner;
    let nav = inner.envs()[0].config().clone();
    let config = PrmPlannerConfig {
        prm: PrmConfig {
            num_samples,
            k_neighbours,
            max_edge_length,
            seed,
            ..PrmConfig::default()
        },
        ..PrmPlannerConfig::default()
    };
    let mut policies = (0..inner.num_envs() as u64)
        .map(|i| {
            let mut p = PrmPlanner::new(config.clone(), &nav)?;
            p.reset(seed.wrapping_add(i));
            Ok(p)
        })
        .collect::<Result<Vec<_>, ConfigError>>()
        .map_err(config_error)?;
    let dict = run_baseline(py, inner, &mut policies, steps)?;
    let stats: Vec<_> = policies.iter().map(|p| p.stats()).collect();
    let planning = PyDict::new(py);
    planning.set_item(
        "plans",
        stats.iter().map(|s| s.plans as u64).collect::<Vec<_>>(),
    )?;
    planning.set_item(
        "failures",
        stats.iter().map(|s| s.failures as u64).collect::<Vec<_>>(),
    )?;
    planning.set_item(
        "planning_seconds",
        stats
            .iter()
            .map(|s| s.planning_time.as_secs_f64())
            .collect::<Vec<_>>(),
    )?;
    let lengths: Vec<f32> = policies
        .iter()
        .map(|p| {
            p.last_outcome()
                .and_then(|o| o.path())
                .map_or(f32::NAN, |path| path.length)
        })
        .collect();
    planning.set_item("path_lengths", lengths)?;
    dict.set_item("planning", planning)?;
    Ok(dict)
}

/// Runs the artificial potential field baseline for `steps` steps.
#[pyfunction]
#[pyo3(signature = (env, *, steps, zeta, eta, q_star))]
fn run_potential_field_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, NavigationVecEnv>,
    steps: usize,
    zeta: f32,
    eta: f32,
    q_star: f32,
) -> PyResult<Bound<'py, PyDict>> {
    let inner = &mut env.inner;
    let nav = inner.envs()[0].config().clone();
    let config = PotentialFieldConfig {
        attractive_gain: zeta,
        repulsive_gain: eta,
        influence_distance: q_star,
        ..PotentialFieldConfig::default()
    };
    let field = PotentialField::new(config, &nav).map_err(config_error)?;
    let mut policies = vec![field; inner.num_envs()];
    run_baseline(py, inner, &mut policies, steps)
}

/// TRS, SR, TR and ACN (§5.2, App. D.10) of episodes given `rewards` and `collisions`
/// `(T, B)`.
#[pyfunction]
fn summarize_episodes<'py>(
    py: Python<'py>,
    rewards: &Bound<'py, PyAny>,
    collisions: numpy::PyReadonlyArray2<'py, u32>,
) -> PyResult<Bound<'py, PyDict>> {
    let shape = collisions.shape().to_vec();
    let rewards = crate::arrays::f32_array("rewards", rewards, &[Some(shape[0]), Some(shape[1])])?;
    let collisions_slice = collisions.as_slice()?;
    let summary =
        EpisodeMetrics::from_steps(rewards.as_slice()?, collisions_slice, shape[1]).summary();
    let dict = PyDict::new(py);
    dict.set_item("trs", summary.trs)?;
    dict.set_item("sr", summary.sr)?;
    dict.set_item("tr", summary.tr)?;
    dict.set_item("acn", summary.acn)?;
    dict.set_item("episodes", summary.episodes)?;
    Ok(dict)
}

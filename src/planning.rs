//! Bindings of the planner loops: Python callables as the score fields.

use dualgf_core::baselines::{
    BatchReport, Infeasible, Orca, OrcaConfig, PotentialField, PotentialFieldConfig, PrmConfig,
    PrmPlanner, PrmPlannerConfig,
};
use dualgf_core::metrics::EpisodeMetrics;
use dualgf_core::networks::NativeFields as CoreNativeFields;
use dualgf_core::{
    Barrier, DualGfConfig, DualGfPlusConfig, EnvPolicy, Escape, FieldPair, LambdaRule,
    RolloutRecord, Settle, StepNorm, run_dualgf, run_dualgf_plus, run_policies, run_targf_orca,
};
use dualgf_sim::navigation::NavigationEnv;
use dualgf_sim::{VecEnv as SimVecEnv, with_family_env};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3_stub_gen::derive::*;

use crate::arrays::{F32Input, FieldCallable, f32_array, to_numpy};
use crate::env::VecEnv;
use crate::errors::{
    CoreError, CoreResult, FieldOutputError, detach_interruptible, invalid_input, unsupported,
};
use crate::networks::NativeFields;

/// Registers this module's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_dualgf_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(run_dualgf_plus_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(run_prm_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(run_potential_field_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(run_targf_orca_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(summarize_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(support_clearance, m)?)?;
    Ok(())
}

/// The fields as Python callables: two `f(states: float32[B, d]) -> float32[B, d_a]`, or
/// one fused callable returning both side by side, `float32[B, 2·d_a]` (target first).
///
/// The loop runs with the GIL released; each evaluation re-attaches, copies the states into
/// one fresh numpy array that the callables receive (so a callable may keep it), and reads
/// their outputs in place.
pub struct PyFields {
    target: Py<PyAny>,
    support: Option<Py<PyAny>>,
    fused: bool,
    dim: usize,
    agent_dim: usize,
}

impl PyFields {
    /// Fields from two callables, for states of dimension `dim` with an agent part of
    /// `agent_dim` entries.
    pub fn new(target: Py<PyAny>, support: Py<PyAny>, dim: usize, agent_dim: usize) -> Self {
        PyFields {
            target,
            support: Some(support),
            fused: false,
            dim,
            agent_dim,
        }
    }

    /// Both fields from one callable that returns `[g_tar | g_sup]` per row.
    pub fn fused(both: Py<PyAny>, dim: usize, agent_dim: usize) -> Self {
        PyFields {
            target: both,
            support: None,
            fused: true,
            dim,
            agent_dim,
        }
    }

    /// A target field alone (for planners that never ask for the support field).
    pub fn target_only(target: Py<PyAny>, dim: usize, agent_dim: usize) -> Self {
        PyFields {
            target,
            support: None,
            fused: false,
            dim,
            agent_dim,
        }
    }

    fn read_output(
        &self,
        which: &str,
        out: &Bound<'_, PyAny>,
        batch: usize,
        width: usize,
        dest: &mut [f32],
    ) -> PyResult<()> {
        let expected = || format!("a float32 numpy array of shape ({batch}, {width})");
        let array = out.cast::<PyArray2<f32>>().map_err(|_| {
            let got = match (out.getattr("dtype"), out.getattr("shape")) {
                (Ok(d), Ok(s)) => format!("dtype {d}, shape {s}"),
                _ => format!("a {}", out.get_type()),
            };
            FieldOutputError::new_err(format!(
                "the {which} field must return {}, got {got}",
                expected()
            ))
        })?;
        if array.shape() != [batch, width] {
            return Err(FieldOutputError::new_err(format!(
                "the {which} field must return {}, got shape {:?}",
                expected(),
                array.shape()
            )));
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
            let da = self.agent_dim;
            if self.fused {
                let out = self.target.bind(py).call1((input,))?;
                let mut both = vec![0.0f32; batch * 2 * da];
                self.read_output("fused", &out, batch, 2 * da, &mut both)?;
                for (row, t) in both.chunks_exact(2 * da).zip(target.chunks_exact_mut(da)) {
                    t.copy_from_slice(&row[..da]);
                }
                if let Some(support) = support {
                    for (row, s) in both.chunks_exact(2 * da).zip(support.chunks_exact_mut(da)) {
                        s.copy_from_slice(&row[da..]);
                    }
                }
                return Ok(());
            }
            let out = self.target.bind(py).call1((input.clone(),))?;
            self.read_output("target", &out, batch, da, target)?;
            if let Some(support) = support {
                let field = self.support.as_ref().ok_or_else(|| {
                    FieldOutputError::new_err("this planner was given no support field")
                })?;
                let out = field.bind(py).call1((input,))?;
                self.read_output("support", &out, batch, da, support)?;
            }
            Ok(())
        })
    }
}

/// The arrays of a rollout record, step-major: `states (T+1, B, d)`, `actions (T, B, a)`,
/// `rewards (T, B)`, `collisions (T, B)`, `contact_events (T, B)`, `lambdas (T, B)`, `modes (T, B)` and
/// `imagined_rows (T,)` (when recorded), and the per-step wall times `policy_seconds`,
/// `simulation_seconds` (T,).
pub fn record_dict(py: Python<'_>, r: RolloutRecord) -> PyResult<Bound<'_, PyDict>> {
    let (t, b) = (r.steps, r.batch);
    let dict = PyDict::new(py);
    dict.set_item("states", to_numpy(py, &[t + 1, b, r.dim], r.states)?)?;
    dict.set_item("actions", to_numpy(py, &[t, b, r.action_dim], r.actions)?)?;
    dict.set_item("rewards", to_numpy(py, &[t, b], r.rewards)?)?;
    dict.set_item("collisions", to_numpy(py, &[t, b], r.collisions)?)?;
    dict.set_item("contact_events", to_numpy(py, &[t, b], r.contact_events)?)?;
    if !r.lambdas.is_empty() {
        dict.set_item("lambdas", to_numpy(py, &[t, b], r.lambdas)?)?;
    }
    if !r.modes.is_empty() {
        dict.set_item("modes", to_numpy(py, &[t, b], r.modes)?)?;
    }
    if !r.imagined_rows.is_empty() {
        dict.set_item("imagined_rows", to_numpy(py, &[t], r.imagined_rows)?)?;
    }
    dict.set_item("policy_seconds", to_numpy(py, &[t], r.times.policy)?)?;
    dict.set_item(
        "simulation_seconds",
        to_numpy(py, &[t], r.times.simulation)?,
    )?;
    Ok(dict)
}

/// The settings DualGF and DualGF+ share, read by attribute from `dualgf.planners`'
/// `DualGFParams` or `DualGFPlusParams` (the one list of them; Eq. 12 and the controller).
#[derive(FromPyObject)]
struct LambdaSettings {
    lambda0: f32,
    c_prime: f32,
    mu_lambda: f32,
    lambda_grad_clip: f32,
    rule: String,
    step_norm: String,
}

impl pyo3_stub_gen::PyStubType for LambdaSettings {
    fn type_output() -> pyo3_stub_gen::TypeInfo {
        crate::arrays::stub_type("planners.DualGFParams".into(), &["dualgf.planners"])
    }
}

/// DualGF+'s own settings, read by attribute from `dualgf.planners.DualGFPlusParams`.
#[derive(FromPyObject)]
struct PlusSettings {
    barrier: bool,
    safe_clearance: f32,
    barrier_rate: f32,
    escape: bool,
    stall_window: usize,
    stall_progress: f32,
    near_boundary: f32,
    follow_clearance: f32,
    follow_gain: f32,
    follow_timeout: usize,
    exit_margin: f32,
    lookahead: usize,
    circling_window: usize,
    circling_ratio: f32,
}

/// Runs DualGF for `steps` steps on `env` (any family) from its current states with the
/// settings `params` (a `DualGFParams`), calling `target` and `support` once per step on the
/// whole batch (with `fused`, `target` alone returns both, `[g_tar | g_sup]` per row).
/// `settle` is `(σ(t)², position_scale / Δt)` when settling is on. A callback's exception
/// propagates unchanged; the loop stops cleanly at that step.
#[gen_stub_pyfunction]
#[pyfunction]
#[pyo3(signature = (env, target, support, params, *, steps, v_max, settle=None, fused=false))]
#[allow(clippy::too_many_arguments)]
fn run_dualgf_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, VecEnv>,
    target: FieldCallable,
    support: FieldCallable,
    params: LambdaSettings,
    steps: usize,
    v_max: f32,
    settle: Option<(f32, f32)>,
    fused: bool,
) -> CoreResult<Bound<'py, PyDict>> {
    let config = dual_config(&params, v_max, settle)?;
    let mut fields = py_fields(py, &env, target.0, support.0, fused)?;
    let inner = &mut env.inner;
    let record = detach_interruptible(
        py,
        || with_family_env!(inner, e, F => run_dualgf(e, &mut fields, &config, steps)),
    )??;
    Ok(record_dict(py, record)?)
}

/// Runs DualGF+ (`dualgf_core::dualgf_plus`) for `steps` steps on `env` (any family) with
/// the settings `params` (a `DualGFPlusParams`) and the fields as in
/// [`run_dualgf_rollout`]. `noise_std` is the support field's σ(t) (the barrier's unit),
/// `step_length` one step at v_max in state units, `object_dim` the width of one object for
/// the per-object barrier (0: the joint one). The record gains `modes` and `imagined_rows`.
#[gen_stub_pyfunction]
#[pyfunction]
#[pyo3(signature = (env, target, support, params, *, steps, v_max, noise_std, step_length,
                    object_dim=0, settle=None, fused=false))]
#[allow(clippy::too_many_arguments)]
fn run_dualgf_plus_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, VecEnv>,
    target: FieldCallable,
    support: FieldCallable,
    #[gen_stub(override_type(type_repr = "planners.DualGFPlusParams", imports = ("dualgf.planners")))]
    params: &Bound<'py, PyAny>,
    steps: usize,
    v_max: f32,
    noise_std: f32,
    step_length: f32,
    object_dim: usize,
    settle: Option<(f32, f32)>,
    fused: bool,
) -> CoreResult<Bound<'py, PyDict>> {
    let dual: LambdaSettings = params.extract()?;
    let plus: PlusSettings = params.extract()?;
    let config = DualGfPlusConfig {
        dual: dual_config(&dual, v_max, settle)?,
        noise_std,
        step_length,
        barrier: plus.barrier.then_some(Barrier {
            safe_clearance: plus.safe_clearance,
            rate: plus.barrier_rate,
            object_dim,
        }),
        escape: plus.escape.then_some(Escape {
            window: plus.stall_window,
            min_progress: plus.stall_progress,
            near_boundary: plus.near_boundary,
            follow_clearance: plus.follow_clearance,
            follow_gain: plus.follow_gain,
            timeout: plus.follow_timeout,
            exit_margin: plus.exit_margin,
            lookahead: plus.lookahead,
            circling_window: plus.circling_window,
            circling_ratio: plus.circling_ratio,
        }),
    };
    let mut fields = py_fields(py, &env, target.0, support.0, fused)?;
    let inner = &mut env.inner;
    let record = detach_interruptible(
        py,
        || with_family_env!(inner, e, F => run_dualgf_plus(e, &mut fields, &config, steps)),
    )??;
    Ok(record_dict(py, record)?)
}

/// The settings of DualGF from the planner's settings, the speed limit and the settling
/// constants.
fn dual_config(
    params: &LambdaSettings,
    v_max: f32,
    settle: Option<(f32, f32)>,
) -> CoreResult<DualGfConfig> {
    Ok(DualGfConfig {
        v_max,
        lambda0: params.lambda0,
        mu_lambda: params.mu_lambda,
        c_prime: params.c_prime,
        lambda_grad_clip: params.lambda_grad_clip,
        rule: LambdaRule::from_name(&params.rule).map_err(invalid_input)?,
        step_norm: StepNorm::from_name(&params.step_norm).map_err(invalid_input)?,
        settle: settle.map(|(noise_var, velocity_per_unit)| Settle {
            noise_var,
            velocity_per_unit,
        }),
    })
}

/// The fields of a rollout: Python callables, or the native networks of a
/// [`NativeFields`] passed as the fused callable (evaluated without the GIL).
pub enum Fields {
    /// Callables, called back once per step.
    Python(PyFields),
    /// Native networks (boxed: their scratch buffers make them far larger than callables).
    Native(Box<CoreNativeFields>),
}

impl FieldPair for Fields {
    type Error = PyErr;

    fn evaluate(
        &mut self,
        states: &[f32],
        batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> PyResult<()> {
        match self {
            Fields::Python(fields) => fields.evaluate(states, batch, target, support),
            Fields::Native(fields) => fields
                .evaluate(states, batch, target, support)
                .map_err(|e| CoreError::from(e).into()),
        }
    }
}

/// The fields of a rollout on `env`: two callables, or one fused (`target` returns both;
/// a [`NativeFields`] is evaluated natively).
fn py_fields(
    py: Python<'_>,
    env: &VecEnv,
    target: Py<PyAny>,
    support: Py<PyAny>,
    fused: bool,
) -> CoreResult<Fields> {
    let layout = env.inner.layout();
    if fused {
        if let Ok(native) = target.bind(py).cast::<NativeFields>() {
            let native = native.get().core();
            if !native.reads(layout.dim()) || native.agent_dim(layout.dim()) != layout.agent_dim() {
                return Err(invalid_input(format!(
                    "the native fields read states of width {:?}, the environment's are {} \
                     (agent part {})",
                    native.dim(),
                    layout.dim(),
                    layout.agent_dim()
                )));
            }
            return Ok(Fields::Native(Box::new(native)));
        }
        return Ok(Fields::Python(PyFields::fused(
            target,
            layout.dim(),
            layout.agent_dim(),
        )));
    }
    Ok(Fields::Python(PyFields::new(
        target,
        support,
        layout.dim(),
        layout.agent_dim(),
    )))
}

/// The Navigation batch of `env`, or an error naming the planner that needs it.
fn navigation<'a>(
    env: &'a mut VecEnv,
    planner: &str,
) -> CoreResult<&'a mut SimVecEnv<NavigationEnv>> {
    let family = env.inner.family();
    env.inner.as_navigation_mut().ok_or_else(|| {
        unsupported(format!(
            "planner {planner:?} plans for the navigation family only, not {family:?}"
        ))
    })
}

/// Runs one policy per environment with the GIL released; the record as a dict.
fn run_baseline<'py, P: EnvPolicy<NavigationEnv>>(
    py: Python<'py>,
    env: &mut SimVecEnv<NavigationEnv>,
    policies: &mut [P],
    steps: usize,
) -> CoreResult<Bound<'py, PyDict>> {
    let record = detach_interruptible(py, || run_policies(env, policies, steps))??;
    Ok(record_dict(py, record)?)
}

/// Runs the PRM baseline (one re-planning policy per environment) for `steps` steps.
/// Episode `i`'s roadmaps are seeded from `seed + i`.
#[gen_stub_pyfunction]
#[pyfunction]
#[pyo3(signature = (env, *, steps, num_samples, k_neighbours, max_edge_length, seed))]
fn run_prm_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, VecEnv>,
    steps: usize,
    num_samples: usize,
    k_neighbours: usize,
    max_edge_length: f32,
    seed: u64,
) -> CoreResult<Bound<'py, PyDict>> {
    let inner = navigation(&mut env, "prm")?;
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
    let nav = inner.envs()[0].config().clone();
    let mut policies = PrmPlanner::batch(&config, &nav, inner.num_envs(), seed)?;
    let dict = run_baseline(py, inner, &mut policies, steps)?;
    let report = BatchReport::of(&policies);
    let planning = PyDict::new(py);
    planning.set_item("plans", report.plans)?;
    planning.set_item("failures", report.failures)?;
    planning.set_item("planning_seconds", report.planning_seconds)?;
    planning.set_item("path_lengths", report.path_lengths)?;
    dict.set_item("planning", planning)?;
    Ok(dict)
}

/// Runs the artificial potential field baseline for `steps` steps.
#[gen_stub_pyfunction]
#[pyfunction]
#[pyo3(signature = (env, *, steps, zeta, eta, q_star))]
fn run_potential_field_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, VecEnv>,
    steps: usize,
    zeta: f32,
    eta: f32,
    q_star: f32,
) -> CoreResult<Bound<'py, PyDict>> {
    let inner = navigation(&mut env, "potential-field")?;
    let config = PotentialFieldConfig {
        attractive_gain: zeta,
        repulsive_gain: eta,
        influence_distance: q_star,
        ..PotentialFieldConfig::default()
    };
    let field = PotentialField::new(config, inner.envs()[0].config())?;
    let mut policies = vec![field; inner.num_envs()];
    run_baseline(py, inner, &mut policies, steps)
}

/// Runs TarGF(ORCA) (App. C.3) on a Ball Rearrangement batch for `steps` steps, calling
/// `target` once per step on the whole batch.
#[gen_stub_pyfunction]
#[pyfunction]
#[pyo3(signature = (env, target, *, steps, neighbours, time_horizon, radius, max_speed,
                    least_violation))]
#[allow(clippy::too_many_arguments)]
fn run_targf_orca_rollout<'py>(
    py: Python<'py>,
    mut env: PyRefMut<'py, VecEnv>,
    target: FieldCallable,
    steps: usize,
    neighbours: usize,
    time_horizon: f32,
    radius: f32,
    max_speed: f32,
    least_violation: bool,
) -> CoreResult<Bound<'py, PyDict>> {
    let family = env.inner.family();
    let inner = env.inner.as_balls_mut().ok_or_else(|| {
        unsupported(format!(
            "planner \"targf-orca\" plans for the balls family only, not {family:?}"
        ))
    })?;
    let dt = inner.envs()[0].config().dt;
    let orca = Orca::new(OrcaConfig {
        neighbours,
        time_horizon,
        dt,
        radius,
        max_speed,
        infeasible: if least_violation {
            Infeasible::LeastViolation
        } else {
            Infeasible::ZeroVelocity
        },
    })?;
    let layout = inner.layout();
    let mut fields = PyFields::target_only(target.0, layout.dim(), layout.agent_dim());
    let record = detach_interruptible(py, || run_targf_orca(inner, &mut fields, &orca, steps))??;
    Ok(record_dict(py, record)?)
}

/// TRS, SR, TR and ACN (§5.2, App. D.10) of episodes given `rewards` and `collisions`
/// `(T, B)`.
#[gen_stub_pyfunction]
#[pyfunction]
#[gen_stub(override_return_type(type_repr = "dict[str, float | int | None]"))]
fn summarize_episodes<'py>(
    py: Python<'py>,
    rewards: F32Input<'py>,
    collisions: numpy::PyReadonlyArray2<'py, u32>,
) -> CoreResult<Bound<'py, PyDict>> {
    let shape = collisions.shape().to_vec();
    let rewards = f32_array("rewards", &rewards, &[Some(shape[0]), Some(shape[1])])?;
    let summary =
        EpisodeMetrics::from_steps(rewards.as_slice()?, collisions.as_slice()?, shape[1]).summary();
    let dict = PyDict::new(py);
    dict.set_item("trs", summary.trs)?;
    dict.set_item("sr", summary.sr)?;
    dict.set_item("tr", summary.tr)?;
    dict.set_item("acn", summary.acn)?;
    dict.set_item("episodes", summary.episodes)?;
    Ok(dict)
}

/// DualGF+'s clearance reading `d̂ = s · r⁻¹(s ‖g‖)` of each support score row of `g_sup`
/// `(B, d_a)` at noise standard deviation `noise_std` (normalised units, the same as the
/// scores'), as the planner reads it (`dualgf_core::dualgf_plus::boundary_estimate`).
#[gen_stub_pyfunction]
#[pyfunction]
fn support_clearance<'py>(
    py: Python<'py>,
    g_sup: F32Input<'py>,
    noise_std: f32,
) -> CoreResult<Bound<'py, numpy::PyArrayDyn<f32>>> {
    if !(noise_std.is_finite() && noise_std > 0.0) {
        return Err(invalid_input(format!(
            "noise_std must be a positive finite number, got {noise_std}"
        )));
    }
    let view = f32_array("g_sup", &g_sup, &[None, None])?;
    let da = view.shape()[1];
    if da == 0 {
        return Err(invalid_input("g_sup must have at least one column"));
    }
    let rows = view.as_slice()?;
    let values: Vec<f32> = py.detach(|| {
        let mut normal = vec![0.0; da];
        rows.chunks_exact(da)
            .map(|g| dualgf_core::dualgf_plus::boundary_estimate(g, noise_std, &mut normal))
            .collect()
    });
    Ok(to_numpy(py, &[values.len()], values)?)
}

//! Batched rollouts: the planner loop that drives a [`VecEnv`] for a number of steps.

use std::time::Instant;

use dualgf_sim::error::check_finite;
use dualgf_sim::interrupt::Watch;
use dualgf_sim::{Environment, StateLayout, VecEnv};

use crate::dualgf::{DualGfConfig, DualGfState};
use crate::dualgf_plus::{DualGfPlusConfig, DualGfPlusState};
use crate::{FieldPair, PlanError};

/// Steps whose records are reserved up front.
const RESERVE_STEPS: usize = 1024;

/// Wall time spent per step, in seconds, split by where it went.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepTimes {
    /// Evaluating the policy: the fields for DualGF (the callbacks included), planning for
    /// the baselines.
    pub policy: Vec<f64>,
    /// Stepping the simulation.
    pub simulation: Vec<f64>,
}

/// Everything a rollout of `steps` steps over `batch` environments recorded.
///
/// Arrays are flat and row-major with the step index first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RolloutRecord {
    /// Number of environments `B`.
    pub batch: usize,
    /// State dimension `d`.
    pub dim: usize,
    /// Action dimension.
    pub action_dim: usize,
    /// Steps taken `T`.
    pub steps: usize,
    /// States, `(T + 1) × B × d`: the start, then after each step.
    pub states: Vec<f32>,
    /// Actions applied, `T × B × action_dim`.
    pub actions: Vec<f32>,
    /// Rewards, `T × B`.
    pub rewards: Vec<f32>,
    /// Collision pairs, `T × B`.
    pub collisions: Vec<u32>,
    /// Contact events (pairs that touch now and did not the step before), `T × B`.
    pub contact_events: Vec<u32>,
    /// Mixing rate λ used at each step, `T × B` (empty for baselines).
    pub lambdas: Vec<f32>,
    /// What each step did, `T × B` ([`crate::dualgf_plus::mode`] flags; DualGF+ only).
    pub modes: Vec<u8>,
    /// Field rows each step evaluated beyond the batch's own, `T` (DualGF+'s lookahead on
    /// imagined states; empty for the other planners).
    pub imagined_rows: Vec<u32>,
    /// Time per step.
    pub times: StepTimes,
}

impl RolloutRecord {
    pub(crate) fn new<E: Environment>(env: &VecEnv<E>, steps: usize) -> Self {
        let (b, d, a) = (env.num_envs(), env.layout().dim(), env.action_dim());
        // Reserve for at most a few horizons up front; longer rollouts grow as they go.
        let steps = steps.min(RESERVE_STEPS);
        let mut states = Vec::with_capacity((steps + 1) * b * d);
        states.extend(env.states());
        RolloutRecord {
            batch: b,
            dim: d,
            action_dim: a,
            steps: 0,
            states,
            actions: Vec::with_capacity(steps * b * a),
            rewards: Vec::with_capacity(steps * b),
            collisions: Vec::with_capacity(steps * b),
            contact_events: Vec::with_capacity(steps * b),
            lambdas: Vec::new(),
            modes: Vec::new(),
            imagined_rows: Vec::new(),
            times: StepTimes::default(),
        }
    }

    pub(crate) fn push_step<E: Environment>(
        &mut self,
        env: &mut VecEnv<E>,
        actions: &[f32],
        policy_seconds: f64,
    ) -> Result<(), dualgf_sim::SimError> {
        let start = Instant::now();
        let out = env.step(actions)?;
        self.times.simulation.push(start.elapsed().as_secs_f64());
        self.times.policy.push(policy_seconds);
        self.actions.extend_from_slice(actions);
        self.states.extend(out.states);
        self.rewards.extend(out.rewards);
        self.collisions.extend(out.collisions);
        self.contact_events.extend(out.contact_events);
        self.steps += 1;
        Ok(())
    }

    /// The states after step `t` (`t = 0` is the start), `B × d`.
    pub fn states_at(&self, t: usize) -> &[f32] {
        let n = self.batch * self.dim;
        &self.states[t * n..(t + 1) * n]
    }
}

/// Checks a field's output: finite everywhere.
pub(crate) fn check_output<E>(
    which: &'static str,
    values: &[f32],
    agent_dim: usize,
) -> Result<(), PlanError<E>> {
    check_finite(which, values).map_err(|_| {
        let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
        PlanError::BadFieldOutput {
            which,
            problem: format!(
                "a non-finite value ({}) for environment {} (entry {})",
                values[i],
                i / agent_dim,
                i % agent_dim
            ),
        }
    })
}

/// A planner driven by the two fields alone: DualGF ([`DualGfState`]) and DualGF+
/// ([`DualGfPlusState`]). The loop ([`run_field_planner`]) evaluates the fields once per
/// step on the whole batch and hands them over; a planner may evaluate them on imagined
/// states too.
pub trait FieldPlanner {
    /// Checks the planner's settings for an agent part of `agent_dim` entries.
    fn validate(&self, agent_dim: usize) -> Result<(), String>;
    /// Whether the support field is needed.
    fn uses_support(&self) -> bool;
    /// Writes the velocity commands (`B × d_a`, SI) for `states` (`B × d`), whose agent
    /// parts are `agent` (at `agent_columns`) and fields `g_tar`, `g_sup`.
    #[allow(clippy::too_many_arguments)]
    fn plan<F: FieldPair>(
        &mut self,
        fields: &mut F,
        states: &[f32],
        agent_columns: &[usize],
        g_tar: &[f32],
        g_sup: Option<&[f32]>,
        agent: &[f32],
        actions: &mut [f32],
    ) -> Result<(), F::Error>;
    /// After the environments moved from `before` to `after` (agent parts).
    fn update(&mut self, g_sup: Option<&[f32]>, before: &[f32], after: &[f32]);
    /// λ of each environment at the last step.
    fn lambdas(&self) -> &[f32];
    /// What each environment's last step did, if the planner records it.
    fn modes(&self) -> Option<&[u8]> {
        None
    }
    /// Field rows the last step evaluated beyond the batch's own, if the planner does so.
    fn imagined_rows(&self) -> Option<usize> {
        None
    }
}

/// DualGF (Eq. 12) as a [`FieldPlanner`].
pub struct DualGf<'a> {
    config: &'a DualGfConfig,
    state: DualGfState,
}

impl<'a> DualGf<'a> {
    /// The start of an episode in `batch` environments.
    pub fn new(config: &'a DualGfConfig, batch: usize) -> Self {
        DualGf {
            config,
            state: DualGfState::new(config, batch),
        }
    }
}

impl FieldPlanner for DualGf<'_> {
    fn validate(&self, _agent_dim: usize) -> Result<(), String> {
        self.config.validate()
    }
    fn uses_support(&self) -> bool {
        self.config.uses_support()
    }
    fn plan<F: FieldPair>(
        &mut self,
        _: &mut F,
        _: &[f32],
        _: &[usize],
        g_tar: &[f32],
        g_sup: Option<&[f32]>,
        _: &[f32],
        actions: &mut [f32],
    ) -> Result<(), F::Error> {
        self.state.plan(self.config, g_tar, g_sup, actions);
        Ok(())
    }
    fn update(&mut self, g_sup: Option<&[f32]>, before: &[f32], after: &[f32]) {
        self.state.update(self.config, g_sup, before, after);
    }
    fn lambdas(&self) -> &[f32] {
        &self.state.lambda
    }
}

/// DualGF+ ([`crate::dualgf_plus`]) as a [`FieldPlanner`].
pub struct DualGfPlus<'a> {
    config: &'a DualGfPlusConfig,
    state: DualGfPlusState,
}

impl<'a> DualGfPlus<'a> {
    /// The start of an episode in `batch` environments.
    pub fn new(config: &'a DualGfPlusConfig, batch: usize) -> Self {
        DualGfPlus {
            config,
            state: DualGfPlusState::new(config, batch),
        }
    }
}

impl FieldPlanner for DualGfPlus<'_> {
    fn validate(&self, agent_dim: usize) -> Result<(), String> {
        self.config.validate()?;
        match self.config.barrier {
            Some(b) if b.object_dim > 0 && !agent_dim.is_multiple_of(b.object_dim) => Err(format!(
                "the barrier's object_dim {} does not divide the agent part's {agent_dim} entries",
                b.object_dim
            )),
            _ => Ok(()),
        }
    }
    fn uses_support(&self) -> bool {
        // The clearance estimate reads the support field whatever λ's rule.
        true
    }
    fn plan<F: FieldPair>(
        &mut self,
        fields: &mut F,
        states: &[f32],
        agent_columns: &[usize],
        g_tar: &[f32],
        g_sup: Option<&[f32]>,
        agent: &[f32],
        actions: &mut [f32],
    ) -> Result<(), F::Error> {
        let g_sup = g_sup.expect("DualGF+ always asks for the support field");
        self.state.plan(self.config, g_tar, g_sup, agent, actions);
        self.state.lookahead(
            self.config,
            fields,
            states,
            agent_columns,
            g_tar,
            g_sup,
            actions,
        )
    }
    fn update(&mut self, g_sup: Option<&[f32]>, before: &[f32], after: &[f32]) {
        let g_sup = g_sup.expect("DualGF+ always asks for the support field");
        self.state.update(self.config, g_sup, before, after);
    }
    fn lambdas(&self) -> &[f32] {
        &self.state.dual.lambda
    }
    fn modes(&self) -> Option<&[u8]> {
        Some(&self.state.modes)
    }
    fn imagined_rows(&self) -> Option<usize> {
        Some(self.state.evaluations)
    }
}

/// Runs the DualGF planner (Eq. 12) for `steps` steps from the environments' current
/// states, calling the fields once per step on the whole batch.
///
/// The agent part `s_a` is given by the layout (its entries need not lead), and the
/// action is its velocity (the holonomic case of §4.3), in `s_a` order.
pub fn run_dualgf<E: Environment, F: FieldPair>(
    env: &mut VecEnv<E>,
    fields: &mut F,
    config: &DualGfConfig,
    steps: usize,
) -> Result<RolloutRecord, PlanError<F::Error>> {
    let b = env.num_envs();
    run_field_planner(env, fields, &mut DualGf::new(config, b), steps)
}

/// Runs DualGF+ ([`crate::dualgf_plus`]) for `steps` steps, as [`run_dualgf`] does; the
/// record's `modes` say what each step did.
pub fn run_dualgf_plus<E: Environment, F: FieldPair>(
    env: &mut VecEnv<E>,
    fields: &mut F,
    config: &DualGfPlusConfig,
    steps: usize,
) -> Result<RolloutRecord, PlanError<F::Error>> {
    let b = env.num_envs();
    run_field_planner(env, fields, &mut DualGfPlus::new(config, b), steps)
}

/// The loop of every [`FieldPlanner`]: per step, one evaluation of the fields on the
/// batch, the planner's commands, one environment step, the planner's update.
pub fn run_field_planner<E: Environment, F: FieldPair, P: FieldPlanner>(
    env: &mut VecEnv<E>,
    fields: &mut F,
    planner: &mut P,
    steps: usize,
) -> Result<RolloutRecord, PlanError<F::Error>> {
    let layout = env.layout().clone();
    let (b, da) = (env.num_envs(), layout.agent_dim());
    planner.validate(da).map_err(PlanError::Config)?;
    if env.action_dim() != da {
        return Err(PlanError::Config(format!(
            "DualGF needs velocity actions of the agent part: action_dim {} != agent_dim {da}",
            env.action_dim()
        )));
    }
    let mut record = RolloutRecord::new(env, steps);
    record.lambdas.reserve(steps.min(RESERVE_STEPS) * b);
    let mut g_tar = vec![0.0; b * da];
    let mut g_sup = vec![0.0; b * da];
    let mut actions = vec![0.0; b * da];
    // Agent parts of the states before and after a step, reused every step.
    let agent_part = |states: &[f32], out: &mut [f32]| layout.gather_agent(states, out);
    let mut before = vec![0.0; b * da];
    let mut after = vec![0.0; b * da];
    agent_part(record.states_at(0), &mut before);
    let support_needed = planner.uses_support();
    let agent_columns = layout.agent_columns();
    // Padding slots (a presence entry of 0) get no score, in the real step and in any
    // imagined one, and no command, so a padded row plans as the same scene without its
    // padding would (StateLayout::mask_agent).
    let gates = layout.agent_gates();
    let padded = layout.has_presence();
    let fields = &mut MaskedFields {
        inner: fields,
        layout: &layout,
        gates: &gates,
        active: padded,
    };
    // Work inside a step (the fields, a lookahead) may stop early on an interrupt; this
    // watch is older than theirs, so such a step is never recorded as a result.
    let watch = Watch::start();
    for t in 0..steps {
        watch.check()?;
        let start = Instant::now();
        let sup = support_needed.then_some(g_sup.as_mut_slice());
        fields
            .evaluate(record.states_at(t), b, &mut g_tar, sup)
            .map_err(|source| PlanError::Field {
                which: "fields",
                source,
            })?;
        check_output("target", &g_tar, da)?;
        let g_sup_used = support_needed.then_some(g_sup.as_slice());
        if let Some(g) = g_sup_used {
            check_output("support", g, da)?;
        }
        planner
            .plan(
                fields,
                record.states_at(t),
                &agent_columns,
                &g_tar,
                g_sup_used,
                &before,
                &mut actions,
            )
            .map_err(|source| PlanError::Field {
                which: "fields",
                source,
            })?;
        if padded {
            layout.mask_agent(&gates, record.states_at(t), &mut actions);
        }
        record.lambdas.extend_from_slice(planner.lambdas());
        if let Some(modes) = planner.modes() {
            record.modes.extend_from_slice(modes);
        }
        if let Some(rows) = planner.imagined_rows() {
            record
                .imagined_rows
                .push(u32::try_from(rows).unwrap_or(u32::MAX));
        }
        let policy_seconds = start.elapsed().as_secs_f64();
        record.push_step(env, &actions, policy_seconds)?;
        agent_part(record.states_at(t + 1), &mut after);
        planner.update(g_sup_used, &before, &after);
        std::mem::swap(&mut before, &mut after);
    }
    watch.check()?;
    Ok(record)
}

/// Fields whose scores of padding slots are zero ([`StateLayout::mask_agent`]), when the
/// layout has presence entries (`active`); otherwise the fields as they are.
struct MaskedFields<'a, F> {
    inner: &'a mut F,
    layout: &'a StateLayout,
    gates: &'a [Option<usize>],
    active: bool,
}

impl<F: FieldPair> FieldPair for MaskedFields<'_, F> {
    type Error = F::Error;

    fn evaluate(
        &mut self,
        states: &[f32],
        batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> Result<(), F::Error> {
        match support {
            Some(support) => {
                self.inner
                    .evaluate(states, batch, target, Some(&mut *support))?;
                if self.active {
                    self.layout.mask_agent(self.gates, states, support);
                }
            }
            None => self.inner.evaluate(states, batch, target, None)?,
        }
        if self.active {
            self.layout.mask_agent(self.gates, states, target);
        }
        Ok(())
    }
}

/// A planner that picks each environment's action from the environment itself (the
/// planning baselines, which see the true geometry).
pub trait EnvPolicy<E>: Send {
    /// The action for `env`'s current state, written into `action`.
    fn act(&mut self, env: &E, action: &mut [f32]);
}

/// Runs one policy per environment for `steps` steps; policies run in parallel.
pub fn run_policies<E: Environment, P: EnvPolicy<E>>(
    env: &mut VecEnv<E>,
    policies: &mut [P],
    steps: usize,
) -> Result<RolloutRecord, dualgf_sim::SimError> {
    use rayon::prelude::*;
    let b = env.num_envs();
    if policies.len() != b {
        return Err(dualgf_sim::SimError::shape("policies", b, policies.len()));
    }
    let a = env.action_dim();
    let mut record = RolloutRecord::new(env, steps);
    let mut actions = vec![0.0; b * a];
    // A policy's planning (a PRM roadmap) may stop early on an interrupt; this watch is
    // older than its, so such a step is never recorded as a result.
    let watch = Watch::start();
    for _ in 0..steps {
        watch.check()?;
        let start = Instant::now();
        actions
            .par_chunks_exact_mut(a)
            .zip(policies.par_iter_mut())
            .zip(env.envs().par_iter())
            .for_each(|((action, policy), e)| policy.act(e, action));
        let policy_seconds = start.elapsed().as_secs_f64();
        record.push_step(env, &actions, policy_seconds)?;
    }
    watch.check()?;
    Ok(record)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use dualgf_sim::navigation::encoding::decode;
    use dualgf_sim::navigation::{
        CollisionChecker, NavigationConfig, NavigationEnv, NavigationTask,
    };

    use super::*;
    use crate::FnFields;
    use crate::dualgf::LambdaRule;

    fn batch(b: usize) -> VecEnv<NavigationEnv> {
        let cfg = Arc::new(NavigationConfig::default());
        let envs = (0..b as u64)
            .map(|i| NavigationEnv::new(cfg.clone(), NavigationTask::NavigationDynamic, i).unwrap())
            .collect();
        VecEnv::new(envs).unwrap()
    }

    fn config(cfg: &NavigationConfig, rule: LambdaRule) -> DualGfConfig {
        DualGfConfig {
            v_max: cfg.v_max,
            lambda0: 1.0,
            mu_lambda: 0.01,
            c_prime: 1.0,
            lambda_grad_clip: 10.0,
            rule,
            step_norm: crate::StepNorm::Euclidean,
            settle: None,
        }
    }

    /// The exact score of the target distribution N(g, 0.1²): (g − x) / 0.1².
    fn goal_score(states: &[f32], _b: usize, out: &mut [f32]) -> Result<(), String> {
        for (row, o) in states.chunks_exact(24).zip(out.chunks_exact_mut(2)) {
            o[0] = (row[2] - row[0]) / 0.01;
            o[1] = (row[3] - row[1]) / 0.01;
        }
        Ok(())
    }

    fn no_support(_: &[f32], _: usize, out: &mut [f32]) -> Result<(), String> {
        out.fill(0.0);
        Ok(())
    }

    #[test]
    fn an_analytic_target_field_drives_agents_to_their_goals() {
        let nav = NavigationConfig::default();
        let mut env = batch(32);
        let mut fields = FnFields {
            target: goal_score,
            support: no_support,
        };
        let record =
            run_dualgf(&mut env, &mut fields, &config(&nav, LambdaRule::Zero), 100).unwrap();
        assert_eq!(record.steps, 100);
        assert_eq!(record.states.len(), 101 * 32 * 24);
        assert!(record.lambdas.iter().all(|l| *l == 0.0));
        // Every agent whose straight path to the goal is free ends at its goal.
        let (first, last) = (record.states_at(0), record.states_at(100));
        let mut straight = 0;
        for (s0, s) in first.chunks_exact(24).zip(last.chunks_exact(24)) {
            let scene = decode(&nav, s0);
            if CollisionChecker::new(&nav, &scene.obstacles)
                .is_segment_free(scene.agent, scene.goal)
            {
                straight += 1;
                let d = ((s[0] - s[2]).powi(2) + (s[1] - s[3]).powi(2)).sqrt();
                assert!(d < 0.06, "ended {d} from the goal on a free straight path");
            }
        }
        assert!(straight >= 1, "no episode with a free straight path");
        // Speed never exceeds v_max.
        for a in record.actions.chunks_exact(2) {
            assert!((a[0] * a[0] + a[1] * a[1]).sqrt() <= nav.v_max * 1.0001);
        }
    }

    #[test]
    fn same_seed_same_trajectory() {
        let nav = NavigationConfig::default();
        let run = || {
            let mut env = batch(4);
            let mut fields = FnFields {
                target: goal_score,
                support: goal_score,
            };
            run_dualgf(
                &mut env,
                &mut fields,
                &config(&nav, LambdaRule::Adaptive),
                30,
            )
            .unwrap()
        };
        let (a, b) = (run(), run());
        assert_eq!(a.states, b.states);
        assert_eq!(a.lambdas, b.lambdas);
    }

    #[test]
    fn field_errors_and_nan_outputs_stop_the_loop() {
        let nav = NavigationConfig::default();
        let mut env = batch(2);
        let mut calls = 0;
        let mut failing = FnFields {
            target: |_: &[f32], _: usize, out: &mut [f32]| -> Result<(), String> {
                calls += 1;
                if calls == 3 {
                    return Err("boom".to_string());
                }
                out.fill(1.0);
                Ok(())
            },
            support: no_support,
        };
        let err = run_dualgf(
            &mut env,
            &mut failing,
            &config(&nav, LambdaRule::Adaptive),
            10,
        )
        .unwrap_err();
        assert!(matches!(err, PlanError::Field { source, .. } if source == "boom"));
        let mut nan = FnFields {
            target: goal_score,
            support: |_: &[f32], _: usize, out: &mut [f32]| -> Result<(), String> {
                out.fill(f32::NAN);
                Ok(())
            },
        };
        let err =
            run_dualgf(&mut env, &mut nan, &config(&nav, LambdaRule::Adaptive), 10).unwrap_err();
        assert!(err.to_string().contains("support"), "{err}");
        // wo Sup never calls the support field, so its NaN does not matter.
        assert!(run_dualgf(&mut env, &mut nan, &config(&nav, LambdaRule::Zero), 5).is_ok());
    }
}

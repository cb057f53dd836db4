//! TarGF(ORCA) (App. C.3): the target field's gradient as ORCA's preferred velocities.
//!
//! Per step and environment, with `s` the target score at `t = 0.01` (normalised-position
//! units, used directly as m/s as in the TarGF reference code):
//!
//! ```text
//! v_pref = s · min(1, v_max / max_k |s_k|)          (TarGF's "inf" normalisation)
//! v      = ORCA(p, v_prev, v_pref)                   (K = 2 neighbours, horizon τ)
//! v      = v · min(1, v_max / max_k |v_k|)           (joint ∞-norm limit)
//! ```
//!
//! `v_prev` is the previous step's command (zero at the start), as the reference code
//! stores `agent.velocity`. The support field is not used: collisions are avoided by ORCA.

use std::time::Instant;

use dualgf_sim::VecEnv;
use dualgf_sim::balls::BallEnv;
use dualgf_sim::interrupt::Watch;

use crate::baselines::{Orca, scale_joint_inf_norm};
use crate::rollout::check_output;
use crate::{FieldPair, PlanError, RolloutRecord};

/// Runs TarGF(ORCA) for `steps` steps, calling the target field once per step on the
/// whole batch.
pub fn run_targf_orca<F: FieldPair>(
    env: &mut VecEnv<BallEnv>,
    fields: &mut F,
    orca: &Orca,
    steps: usize,
) -> Result<RolloutRecord, PlanError<F::Error>> {
    let b = env.num_envs();
    let da = env.layout().agent_dim();
    let v_max = orca.config().max_speed;
    let mut record = RolloutRecord::new(env, steps);
    let mut scores = vec![0.0; b * da];
    let mut previous = vec![0.0; b * da];
    let mut actions = vec![0.0; b * da];
    let mut positions = vec![0.0; da];
    let watch = Watch::start();
    for t in 0..steps {
        watch.check()?;
        let start = Instant::now();
        fields
            .evaluate(record.states_at(t), b, &mut scores, None)
            .map_err(|source| PlanError::Field {
                which: "target field",
                source,
            })?;
        check_output("target", &scores, da)?;
        for (i, e) in env.envs().iter().enumerate() {
            let rows = i * da..(i + 1) * da;
            let preferred = &mut scores[rows.clone()];
            scale_joint_inf_norm(preferred, v_max);
            for (p, q) in positions.chunks_exact_mut(2).zip(e.positions()) {
                p.copy_from_slice(q);
            }
            let out = &mut actions[rows.clone()];
            orca.velocities(&positions, &previous[rows.clone()], preferred, out);
            scale_joint_inf_norm(out, v_max);
        }
        previous.copy_from_slice(&actions);
        let policy_seconds = start.elapsed().as_secs_f64();
        record.push_step(env, &actions, policy_seconds)?;
    }
    watch.check()?;
    Ok(record)
}

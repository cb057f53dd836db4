//! Ball Rearrangement through the planner loops, with analytic fields.

use std::sync::Arc;

use dualgf_core::baselines::{Orca, OrcaConfig};
use dualgf_core::metrics::task_likelihoods;
use dualgf_core::{DualGfConfig, FnFields, LambdaRule, StepNorm, run_dualgf, run_targf_orca};
use dualgf_sim::VecEnv;
use dualgf_sim::balls::{BallConfig, BallEnv, BallTask};

fn batch(b: usize, seed: u64) -> VecEnv<BallEnv> {
    let cfg = Arc::new(BallConfig::default());
    let envs = (0..b as u64)
        .map(|i| BallEnv::new(cfg.clone(), BallTask::Clustering, seed + i).unwrap())
        .collect();
    VecEnv::new(envs).unwrap()
}

/// The exact score of Clustering's first mode: every ball pulled to its class centre.
fn to_centres(states: &[f32], _b: usize, out: &mut [f32]) -> Result<(), String> {
    let (radius, scale, sigma) = (0.18f32, 0.275f32, 0.05f32 / 0.275);
    for (ball, o) in states.chunks_exact(3).zip(out.chunks_exact_mut(2)) {
        let angle = ball[2].round() * std::f32::consts::TAU / 3.0;
        let centre = [radius * angle.cos() / scale, radius * angle.sin() / scale];
        o[0] = (centre[0] - ball[0]) / (sigma * sigma);
        o[1] = (centre[1] - ball[1]) / (sigma * sigma);
    }
    Ok(())
}

fn no_field(_: &[f32], _: usize, out: &mut [f32]) -> Result<(), String> {
    out.fill(0.0);
    Ok(())
}

fn log_likelihoods(states: &[f32]) -> Vec<f64> {
    task_likelihoods(BallTask::Clustering, states, 63)
        .into_iter()
        .map(|p| (p + 1e-300).ln())
        .collect()
}

/// DualGF without the support field, with the reference code's step norm.
fn target_only() -> DualGfConfig {
    DualGfConfig {
        v_max: 0.3,
        lambda0: 0.0,
        mu_lambda: 0.01,
        c_prime: 8.0,
        lambda_grad_clip: 10.0,
        rule: LambdaRule::Zero,
        step_norm: StepNorm::LargestComponent,
        settle: None,
    }
}

#[test]
fn dualgf_moves_all_42_coordinates_towards_the_target() {
    let mut env = batch(4, 0);
    let mut fields = FnFields {
        target: to_centres,
        support: no_field,
    };
    let config = target_only();
    let record = run_dualgf(&mut env, &mut fields, &config, 60).unwrap();
    let (start, end) = (
        log_likelihoods(record.states_at(0)),
        log_likelihoods(record.states_at(60)),
    );
    for (s, e) in start.iter().zip(&end) {
        assert!(e > &(s + 50.0), "log PL {s} -> {e}");
    }
    // The reference norm: the largest of the 42 components is v_max.
    for action in record.actions.chunks_exact(42) {
        let largest = action.iter().fold(0.0f32, |m, a| m.max(a.abs()));
        assert!((largest - 0.3).abs() < 1e-5, "{largest}");
    }
}

#[test]
fn targf_orca_avoids_the_collisions_of_the_bare_target_field() {
    let steps = 80;
    let orca = Orca::new(OrcaConfig::default()).unwrap();
    let mut fields = FnFields {
        target: to_centres,
        support: no_field,
    };
    let with_orca = run_targf_orca(&mut batch(6, 3), &mut fields, &orca, steps).unwrap();
    let config = target_only();
    let bare = run_dualgf(&mut batch(6, 3), &mut fields, &config, steps).unwrap();
    assert_eq!(with_orca.states_at(0), bare.states_at(0));
    let hits = |r: &dualgf_core::RolloutRecord| r.collisions.iter().map(|c| *c as u64).sum::<u64>();
    assert!(
        hits(&with_orca) * 2 < hits(&bare),
        "ORCA {} vs bare {}",
        hits(&with_orca),
        hits(&bare)
    );
    assert!(with_orca.actions.iter().all(|a| a.abs() <= 0.3 + 1e-6));
}

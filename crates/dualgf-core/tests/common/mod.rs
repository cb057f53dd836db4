//! What the integration tests share.

use dualgf_core::{DualGfConfig, LambdaRule, StepNorm};

/// DualGF settings that follow the target field alone (λ held at 0) at speed `v_max`.
pub fn target_only_config(v_max: f32) -> DualGfConfig {
    DualGfConfig {
        v_max,
        lambda0: 0.0,
        mu_lambda: 0.01,
        c_prime: 0.0,
        lambda_grad_clip: 10.0,
        rule: LambdaRule::Zero,
        step_norm: StepNorm::Euclidean,
        settle: None,
    }
}

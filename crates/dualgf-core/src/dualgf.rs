//! The DualGF planning step and the field-balancing λ update (§4.1–4.3, Eq. 7–12).
//!
//! Per environment and step `t`, with `g_tar = ∇ log p_tar^σ(s_t)` and
//! `g_sup = ∇ log p_sup^σ(s_t)` read from the score networks at noise level `t = 0.01`:
//!
//! ```text
//! g_dual  = g_tar + λ_t · g_sup                                        (dual gradient, Eq. 8)
//! s_{t+1} = s_t + ε · g_dual / ‖g_dual‖₂,   ε = v_max · Δt               (Eq. 8, §4.3)
//! a_t     = (s_{t+1} − s_t) / Δt = v_max · g_dual / ‖g_dual‖₂           (controller, Eq. 11)
//! λ_{t+1} = ReLU(λ_t − μ_λ · (Σ_{k≤t} ⟨g_sup(s_k), s_{k+1} − s_k⟩ − c′))  (Eq. 12)
//! ```
//!
//! The sum is the first-order estimate of `log p_sup(s_{t+1}) − log p_sup(s_0)` (Eq. 9); we
//! accumulate it over the states the environment actually reached, which equal the planned
//! ones in free motion. App. D.7's remedy for unstable Lagrangian updates, a small step
//! size and a clipped gradient, is `mu_lambda` and `lambda_grad_clip`.
//!
//! A zero (or vanishing) dual gradient is a defined case: the agent holds still.

use nalgebra::{DVectorView, DVectorViewMut};

/// How λ evolves: the method and its two ablations (§6.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LambdaRule {
    /// Eq. 12: λ is updated every step (DualGF).
    Adaptive,
    /// λ stays at `lambda0` (DualGF (Fixed)).
    Fixed,
    /// λ ≡ 0: the support field is not used (DualGF (wo Sup)).
    Zero,
}

impl LambdaRule {
    /// Every rule with its public name.
    pub const NAMES: [(&'static str, LambdaRule); 3] = [
        ("adaptive", LambdaRule::Adaptive),
        ("fixed", LambdaRule::Fixed),
        ("zero", LambdaRule::Zero),
    ];

    /// Looks a rule up by its public name (`adaptive`, `fixed`, `zero`).
    pub fn from_name(name: &str) -> Result<Self, String> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, r)| *r)
            .ok_or_else(|| {
                format!("lambda rule must be 'adaptive', 'fixed' or 'zero', got {name:?}")
            })
    }
}

/// How the dual gradient becomes a step of fixed size (the controller of Eq. 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StepNorm {
    /// Eq. 8 / 11: `v_max · g / ‖g‖₂` over the joint agent state (the paper's rule; with 21
    /// balls each ball moves at about `v_max / √21`).
    #[default]
    Euclidean,
    /// The TarGF/EbOR reference code's rule: `v_max · g / max_k |g_k|`, so the largest
    /// component of the joint command is exactly `v_max` (reference-environments.md §3).
    LargestComponent,
}

impl StepNorm {
    /// Every norm with its public name.
    pub const NAMES: [(&'static str, StepNorm); 2] = [
        ("l2", StepNorm::Euclidean),
        ("inf", StepNorm::LargestComponent),
    ];

    /// Looks a norm up by its public name (`l2`, `inf`).
    pub fn from_name(name: &str) -> Result<Self, String> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, r)| *r)
            .ok_or_else(|| format!("step norm must be 'l2' or 'inf', got {name:?}"))
    }

    /// The length of `v` in this norm: `‖v‖₂` or `max_k |v_k|`.
    pub fn length(self, v: &[f32]) -> f32 {
        match self {
            StepNorm::Euclidean => v.iter().map(|x| x * x).sum::<f32>().sqrt(),
            StepNorm::LargestComponent => v.iter().fold(0.0f32, |m, x| m.max(x.abs())),
        }
    }
}

/// The settling step (ours, an option; not in the paper): near a mode of the target
/// density, follow Tweedie's estimate of the denoised target instead of the dual gradient.
///
/// Tweedie's formula gives `E[s₀ | s] = s + σ(t)² ∇ log p_t(s)` for the target examples
/// smoothed at the fields' noise level `t`. When that displacement `σ² g_tar` is shorter
/// than one full step, the target examples (which are collision-free states) lie within a
/// step, so the planner moves by `σ² g_tar` itself: it slows down as it arrives and ignores
/// the support field, whose push from an obstacle beside the goal (times λ) would otherwise
/// hold it off the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settle {
    /// `σ(t)²` of the fields' noise level, in squared normalised units.
    pub noise_var: f32,
    /// Velocity (SI units) of a displacement of one normalised unit in one step: the
    /// position scale divided by the step's duration.
    pub velocity_per_unit: f32,
}

/// Settings of the DualGF planner.
#[derive(Debug, Clone, PartialEq)]
pub struct DualGfConfig {
    /// Speed of the velocity command `v_max`, in SI units.
    pub v_max: f32,
    /// Initial mixing rate `λ_0`.
    pub lambda0: f32,
    /// Step size `μ_λ` of the λ update. Paper: 0.01 (§4.1).
    pub mu_lambda: f32,
    /// Threshold `c′` (Eq. 10).
    pub c_prime: f32,
    /// The λ update's gradient `Σ⟨g_sup, Δs⟩ − c′` is clipped to `±lambda_grad_clip`
    /// (App. D.7).
    pub lambda_grad_clip: f32,
    /// How λ evolves.
    pub rule: LambdaRule,
    /// How the dual gradient is scaled to a step.
    pub step_norm: StepNorm,
    /// The settling step near a target mode, if on ([`Settle`]).
    pub settle: Option<Settle>,
}

impl DualGfConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            ("v_max", self.v_max, self.v_max > 0.0),
            ("lambda0", self.lambda0, self.lambda0 >= 0.0),
            ("mu_lambda", self.mu_lambda, self.mu_lambda >= 0.0),
            ("c_prime", self.c_prime, true),
            (
                "lambda_grad_clip",
                self.lambda_grad_clip,
                self.lambda_grad_clip > 0.0,
            ),
        ];
        let settle = self
            .settle
            .map_or([1.0, 1.0], |s| [s.noise_var, s.velocity_per_unit]);
        let checks = checks.into_iter().chain([
            ("settle noise_var", settle[0], settle[0] > 0.0),
            ("settle velocity_per_unit", settle[1], settle[1] > 0.0),
        ]);
        for (name, value, ok) in checks {
            if !value.is_finite() || !ok {
                return Err(format!("{name} = {value} is out of range"));
            }
        }
        Ok(())
    }

    /// λ at the start of an episode.
    pub fn initial_lambda(&self) -> f32 {
        match self.rule {
            LambdaRule::Zero => 0.0,
            _ => self.lambda0,
        }
    }

    /// Whether the support field is needed at all.
    pub fn uses_support(&self) -> bool {
        self.rule != LambdaRule::Zero
    }
}

/// Below this norm the dual gradient counts as zero and the agent holds still.
pub const ZERO_GRADIENT: f32 = 1e-12;

/// The dual step of one environment: writes `length · g_dual / ‖g_dual‖` into `delta` and
/// returns `‖g_dual‖` (0 when the agent holds still). With `length = ε` this is the state
/// change of Eq. 8; with `length = v_max` the velocity command of Eq. 11.
pub fn dual_step(
    g_tar: &[f32],
    g_sup: Option<&[f32]>,
    lambda: f32,
    length: f32,
    delta: &mut [f32],
) -> f32 {
    dual_step_with(g_tar, g_sup, lambda, length, StepNorm::Euclidean, delta)
}

/// [`dual_step`] with the norm `step_norm` in place of `‖·‖₂`.
pub fn dual_step_with(
    g_tar: &[f32],
    g_sup: Option<&[f32]>,
    lambda: f32,
    length: f32,
    step_norm: StepNorm,
    delta: &mut [f32],
) -> f32 {
    let mut g = DVectorViewMut::from_slice(delta, g_tar.len());
    g.copy_from(&DVectorView::from_slice(g_tar, g_tar.len()));
    if let Some(g_sup) = g_sup {
        g.axpy(lambda, &DVectorView::from_slice(g_sup, g_sup.len()), 1.0);
    }
    let norm = match step_norm {
        StepNorm::Euclidean => g.norm(),
        StepNorm::LargestComponent => g.amax(),
    };
    if norm > ZERO_GRADIENT && norm.is_finite() {
        g.scale_mut(length / norm);
        norm
    } else {
        g.fill(0.0);
        0.0
    }
}

/// The [`Settle`] step: writes the velocity of Tweedie's displacement `σ² g_tar` into
/// `action` and returns `true` when that velocity is within `v_max` (in the step norm);
/// otherwise leaves `action` alone and returns `false`.
pub(crate) fn settle_step(
    g_tar: &[f32],
    settle: Settle,
    config: &DualGfConfig,
    action: &mut [f32],
) -> bool {
    let gain = settle.noise_var * settle.velocity_per_unit;
    let speed = gain * config.step_norm.length(g_tar);
    if !(speed.is_finite() && speed <= config.v_max) {
        return false;
    }
    for (a, g) in action.iter_mut().zip(g_tar) {
        *a = gain * g;
    }
    true
}

/// One λ update (Eq. 12): `ReLU(λ − μ_λ · clip(Σ − c′))`, where `support_sum` is
/// `Σ_{k≤t} ⟨g_sup(s_k), s_{k+1} − s_k⟩`.
pub fn lambda_update(lambda: f32, support_sum: f32, config: &DualGfConfig) -> f32 {
    match config.rule {
        LambdaRule::Adaptive => {
            let clip = config.lambda_grad_clip;
            let grad = (support_sum - config.c_prime).clamp(-clip, clip);
            (lambda - config.mu_lambda * grad).max(0.0)
        }
        LambdaRule::Fixed => lambda,
        LambdaRule::Zero => 0.0,
    }
}

/// The per-environment state of the planner across an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct DualGfState {
    /// Current mixing rate `λ_t` per environment.
    pub lambda: Vec<f32>,
    /// `Σ_{k<t} ⟨g_sup(s_k), s_{k+1} − s_k⟩` per environment.
    pub support_sum: Vec<f32>,
}

impl DualGfState {
    /// The start of an episode in `batch` environments.
    pub fn new(config: &DualGfConfig, batch: usize) -> Self {
        DualGfState {
            lambda: vec![config.initial_lambda(); batch],
            support_sum: vec![0.0; batch],
        }
    }

    /// Plans one step for every environment: writes the velocity commands into `actions`
    /// (`B × d_a`, SI units) from the fields' gradients at the current states.
    pub fn plan(
        &self,
        config: &DualGfConfig,
        g_tar: &[f32],
        g_sup: Option<&[f32]>,
        actions: &mut [f32],
    ) {
        let da = g_tar.len() / self.lambda.len();
        for (i, action) in actions.chunks_exact_mut(da).enumerate() {
            let rows = i * da..(i + 1) * da;
            let sup = g_sup.map(|g| &g[rows.clone()]);
            if let Some(settle) = config.settle
                && settle_step(&g_tar[rows.clone()], settle, config, action)
            {
                continue;
            }
            // Controller (Eq. 11): a = (s_{t+1} − s_t)/Δt with ε = v_max·Δt, that is the
            // dual step of length v_max instead of ε: a = v_max · g_dual / ‖g_dual‖.
            dual_step_with(
                &g_tar[rows],
                sup,
                self.lambda[i],
                config.v_max,
                config.step_norm,
                action,
            );
        }
    }

    /// After the environments moved from `before` to `after` (agent parts, `B × d_a`),
    /// accumulates `⟨g_sup(s_t), s_{t+1} − s_t⟩` and updates λ (Eq. 12).
    pub fn update(
        &mut self,
        config: &DualGfConfig,
        g_sup: Option<&[f32]>,
        before: &[f32],
        after: &[f32],
    ) {
        let b = self.lambda.len();
        let da = before.len() / b;
        for i in 0..b {
            if let Some(g) = g_sup {
                let rows = i * da..(i + 1) * da;
                let inner: f32 = g[rows.clone()]
                    .iter()
                    .zip(&after[rows.clone()])
                    .zip(&before[rows])
                    .map(|((g, a), b)| g * (a - b))
                    .sum();
                self.support_sum[i] += inner;
            }
            self.lambda[i] = lambda_update(self.lambda[i], self.support_sum[i], config);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(rule: LambdaRule) -> DualGfConfig {
        DualGfConfig {
            v_max: 0.3,
            lambda0: 1.0,
            mu_lambda: 0.01,
            c_prime: 8.0,
            lambda_grad_clip: 100.0,
            settle: None,
            rule,
            step_norm: StepNorm::Euclidean,
        }
    }

    #[test]
    fn dual_step_matches_a_hand_computation() {
        // g_dual = [3, 0] + 2·[0, 2] = [3, 4]; ‖g‖ = 5; Δs = 0.05·[0.6, 0.8].
        let mut delta = [0.0; 2];
        let norm = dual_step(&[3.0, 0.0], Some(&[0.0, 2.0]), 2.0, 0.05, &mut delta);
        assert_eq!(norm, 5.0);
        assert!((delta[0] - 0.03).abs() < 1e-7 && (delta[1] - 0.04).abs() < 1e-7);
        // Without the support field.
        dual_step(&[3.0, 0.0], None, 2.0, 0.05, &mut delta);
        assert!((delta[0] - 0.05).abs() < 1e-7 && delta[1] == 0.0);
    }

    #[test]
    fn zero_dual_gradient_holds_still_and_never_gives_nan() {
        let mut delta = [1.0; 2];
        // g_tar and λ·g_sup cancel exactly.
        assert_eq!(
            dual_step(&[1.0, -2.0], Some(&[-0.5, 1.0]), 2.0, 0.05, &mut delta),
            0.0
        );
        assert_eq!(delta, [0.0, 0.0]);
        assert_eq!(dual_step(&[0.0, 0.0], None, 0.0, 0.05, &mut delta), 0.0);
        assert_eq!(delta, [0.0, 0.0]);
        let state = DualGfState::new(&config(LambdaRule::Adaptive), 1);
        let mut action = [f32::NAN; 2];
        state.plan(
            &config(LambdaRule::Adaptive),
            &[0.0, 0.0],
            Some(&[0.0, 0.0]),
            &mut action,
        );
        assert_eq!(action, [0.0, 0.0]);
    }

    #[test]
    fn controller_commands_v_max_along_the_dual_gradient() {
        let cfg = config(LambdaRule::Fixed);
        let state = DualGfState::new(&cfg, 2);
        let mut actions = [0.0; 4];
        state.plan(
            &cfg,
            &[3.0, 0.0, 0.0, -7.0],
            Some(&[0.0, 4.0, 0.0, 0.0]),
            &mut actions,
        );
        // Env 0: g = [3, 4] → 0.3·[0.6, 0.8]; env 1: g = [0, -7] → [0, -0.3].
        let expected = [0.18, 0.24, 0.0, -0.3];
        for (a, e) in actions.iter().zip(expected) {
            assert!((a - e).abs() < 1e-6, "{actions:?}");
        }
    }

    #[test]
    fn lambda_update_matches_a_hand_computation() {
        let cfg = config(LambdaRule::Adaptive);
        let mut state = DualGfState::new(&cfg, 1);
        // ⟨[2, -1], [0.1, 0.3] − [0, 0]⟩ = 0.2 − 0.3 = −0.1; λ = 1 − 0.01·(−0.1 − 8) = 1.081.
        state.update(&cfg, Some(&[2.0, -1.0]), &[0.0, 0.0], &[0.1, 0.3]);
        assert!((state.support_sum[0] + 0.1).abs() < 1e-6);
        assert!(
            (state.lambda[0] - 1.081).abs() < 1e-6,
            "{}",
            state.lambda[0]
        );
        // The sum accumulates: + ⟨[10, 0], [0.2, 0]⟩ = 2 → Σ = 1.9;
        // λ = 1.081 − 0.01·(1.9 − 8) = 1.142.
        state.update(&cfg, Some(&[10.0, 0.0]), &[0.1, 0.3], &[0.3, 0.3]);
        assert!(
            (state.lambda[0] - 1.142).abs() < 1e-5,
            "{}",
            state.lambda[0]
        );
    }

    #[test]
    fn the_settle_step_follows_tweedie_within_a_step_and_the_dual_step_beyond() {
        let mut cfg = config(LambdaRule::Fixed);
        cfg.settle = Some(Settle {
            noise_var: 0.01,
            velocity_per_unit: 5.0,
        });
        let state = DualGfState::new(&cfg, 2);
        // Env 0: σ²·‖g_tar‖·5 = 0.01·4·5 = 0.2 m/s ≤ v_max = 0.3: Tweedie's step, support
        // ignored. Env 1: 0.01·10·5 = 0.5 m/s > v_max: the dual step of Eq. 11.
        let g_tar = [4.0, 0.0, 0.0, 10.0];
        let g_sup = [0.0, 100.0, 100.0, 0.0];
        let mut actions = [0.0; 4];
        state.plan(&cfg, &g_tar, Some(&g_sup), &mut actions);
        assert!(
            (actions[0] - 0.2).abs() < 1e-6 && actions[1] == 0.0,
            "{actions:?}"
        );
        let dual = [100.0f32, 10.0];
        let norm = (dual[0] * dual[0] + dual[1] * dual[1]).sqrt();
        assert!(
            (actions[2] - 0.3 * dual[0] / norm).abs() < 1e-6,
            "{actions:?}"
        );
        assert!(
            (actions[3] - 0.3 * dual[1] / norm).abs() < 1e-6,
            "{actions:?}"
        );
        cfg.settle = Some(Settle {
            noise_var: -1.0,
            velocity_per_unit: 5.0,
        });
        assert!(cfg.validate().is_err());
    }

    #[test]
    fn lambda_is_clipped_and_never_negative() {
        let mut cfg = config(LambdaRule::Adaptive);
        cfg.lambda_grad_clip = 5.0;
        // Σ − c′ = 1000 − 8, clipped to 5: λ = ReLU(1 − 0.05) = 0.95.
        assert!((lambda_update(1.0, 1000.0, &cfg) - 0.95).abs() < 1e-6);
        cfg.mu_lambda = 1.0;
        assert_eq!(lambda_update(1.0, 1000.0, &cfg), 0.0);
        // Fixed and zero rules.
        assert_eq!(lambda_update(1.7, -50.0, &config(LambdaRule::Fixed)), 1.7);
        assert_eq!(lambda_update(1.7, -50.0, &config(LambdaRule::Zero)), 0.0);
        assert_eq!(
            DualGfState::new(&config(LambdaRule::Zero), 3).lambda,
            vec![0.0; 3]
        );
    }
}

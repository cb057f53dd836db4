//! A batch of environments stepped together.

use rayon::prelude::*;

use crate::error::check_finite;
use crate::{Environment, SimError, SimResult, StateLayout, Transition};

/// Below this many environments per thread, rayon's overhead outweighs the gain.
const MIN_ENVS_PER_TASK: usize = 16;

/// The outputs of one batched step, as flat arrays of the batch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BatchTransition {
    /// States after the step, `num_envs × dim`, row-major.
    pub states: Vec<f32>,
    /// Reward per environment.
    pub rewards: Vec<f32>,
    /// Collision pairs per environment.
    pub collisions: Vec<u32>,
    /// Contact events per environment ([`Transition::contact_events`]).
    pub contact_events: Vec<u32>,
    /// Episode ended by the task's rule.
    pub terminated: Vec<bool>,
    /// Episode ended at the horizon.
    pub truncated: Vec<bool>,
}

/// `B` environments of one layout, stepped in parallel with one `(B, action_dim)` array.
pub struct VecEnv<E> {
    envs: Vec<E>,
    layout: StateLayout,
    action_dim: usize,
}

impl<E: Environment> VecEnv<E> {
    /// Wraps a non-empty batch of environments of one layout.
    pub fn new(envs: Vec<E>) -> SimResult<Self> {
        let first = envs
            .first()
            .ok_or_else(|| SimError::out_of_range("num_envs", ">= 1", 0))?;
        let layout = first.layout().clone();
        let action_dim = first.action_dim();
        if envs.iter().any(|e| e.layout() != &layout) {
            return Err(SimError::InvalidScene(
                "all environments of a batch must share one state layout".to_string(),
            ));
        }
        Ok(VecEnv {
            envs,
            layout,
            action_dim,
        })
    }

    /// Number of environments `B`.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The state layout shared by the batch.
    pub fn layout(&self) -> &StateLayout {
        &self.layout
    }

    /// Dimension of one environment's action.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// The environments.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    /// The environments, mutably (for task-specific resets).
    pub fn envs_mut(&mut self) -> &mut [E] {
        &mut self.envs
    }

    /// Resets the environments where `mask` is true (all when `None`), with one optional
    /// seed per environment.
    pub fn reset(&mut self, mask: Option<&[bool]>, seeds: Option<&[u64]>) -> SimResult<()> {
        let b = self.num_envs();
        if let Some(mask) = mask
            && mask.len() != b
        {
            return Err(SimError::shape(
                "mask",
                format!("({b},)"),
                format!("({},)", mask.len()),
            ));
        }
        if let Some(seeds) = seeds
            && seeds.len() != b
        {
            return Err(SimError::shape(
                "seeds",
                format!("({b},)"),
                format!("({},)", seeds.len()),
            ));
        }
        self.envs
            .par_iter_mut()
            .with_min_len(MIN_ENVS_PER_TASK)
            .enumerate()
            .filter(|(i, _)| mask.is_none_or(|m| m[*i]))
            .try_for_each(|(i, env)| env.reset(seeds.map(|s| s[i])))
    }

    /// Writes all states into `out` (`B × dim`).
    pub fn observe(&self, out: &mut [f32]) {
        let d = self.layout.dim();
        out.par_chunks_exact_mut(d)
            .with_min_len(MIN_ENVS_PER_TASK)
            .zip(&self.envs)
            .for_each(|(row, env)| env.observe(row));
    }

    /// All states as a new `B × dim` vector.
    pub fn states(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.num_envs() * self.layout.dim()];
        self.observe(&mut out);
        out
    }

    /// Steps every environment with its row of `actions` (`B × action_dim`, finite).
    pub fn step(&mut self, actions: &[f32]) -> SimResult<BatchTransition> {
        self.step_where(actions, None)
    }

    /// Steps the environments where `active` is true (all when `None`); the others keep
    /// their state and report a zero transition (Gymnasium's next-step autoreset needs this).
    pub fn step_where(
        &mut self,
        actions: &[f32],
        active: Option<&[bool]>,
    ) -> SimResult<BatchTransition> {
        let (b, a) = (self.num_envs(), self.action_dim);
        if actions.len() != b * a {
            return Err(SimError::shape(
                "actions",
                format!("({b}, {a})"),
                format!("{} values", actions.len()),
            ));
        }
        if let Some(active) = active
            && active.len() != b
        {
            return Err(SimError::shape(
                "active",
                format!("({b},)"),
                format!("({},)", active.len()),
            ));
        }
        check_finite("actions", actions)?;
        let transitions: Vec<_> = self
            .envs
            .par_iter_mut()
            .with_min_len(MIN_ENVS_PER_TASK)
            .zip(actions.par_chunks_exact(a))
            .enumerate()
            .map(|(i, (env, action))| {
                if active.is_none_or(|m| m[i]) {
                    env.step(action)
                } else {
                    Transition::default()
                }
            })
            .collect();
        Ok(BatchTransition {
            states: self.states(),
            rewards: transitions.iter().map(|t| t.reward).collect(),
            collisions: transitions.iter().map(|t| t.collisions).collect(),
            contact_events: transitions.iter().map(|t| t.contact_events).collect(),
            terminated: transitions.iter().map(|t| t.terminated).collect(),
            truncated: transitions.iter().map(|t| t.truncated).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::navigation::{NavigationConfig, NavigationEnv, NavigationTask};

    fn batch(b: usize, seed: u64) -> VecEnv<NavigationEnv> {
        let cfg = Arc::new(NavigationConfig::default());
        let envs = (0..b as u64)
            .map(|i| NavigationEnv::new(cfg.clone(), NavigationTask::Tracking, seed + i).unwrap())
            .collect();
        VecEnv::new(envs).unwrap()
    }

    #[test]
    fn batched_and_single_environments_agree() {
        let mut many = batch(40, 100);
        let mut single = batch(1, 100 + 17);
        for k in 0..50 {
            let actions: Vec<f32> = (0..80)
                .map(|j| ((j + k) as f32 * 0.37).sin() * 0.3)
                .collect();
            let out = many.step(&actions).unwrap();
            let one = single.step(&actions[34..36]).unwrap();
            assert_eq!(&out.states[17 * 24..18 * 24], &one.states[..]);
            assert_eq!(out.rewards[17], one.rewards[0]);
            assert_eq!(out.collisions[17], one.collisions[0]);
        }
    }

    #[test]
    fn bad_actions_are_refused() {
        let mut env = batch(3, 0);
        assert!(matches!(env.step(&[0.0; 5]), Err(SimError::Shape { .. })));
        let mut bad = [0.0; 6];
        bad[4] = f32::NAN;
        assert!(matches!(
            env.step(&bad),
            Err(SimError::NonFinite { index: 4, .. })
        ));
        assert!(env.reset(Some(&[true]), None).is_err());
        assert!(VecEnv::<NavigationEnv>::new(vec![]).is_err());
        assert!(env.step_where(&[0.0; 6], Some(&[true])).is_err());
    }

    #[test]
    fn inactive_environments_do_not_move() {
        let mut env = batch(2, 0);
        let before = env.states();
        let out = env
            .step_where(&[0.3, 0.0, 0.3, 0.0], Some(&[false, true]))
            .unwrap();
        assert_eq!(&out.states[..24], &before[..24]);
        assert_ne!(&out.states[24..], &before[24..]);
        assert_eq!(env.envs()[0].elapsed(), 0);
        assert_eq!(env.envs()[1].elapsed(), 1);
    }
}

//! The environment contract shared by every task.

use crate::{SimResult, StateLayout};

/// What one environment step produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Transition {
    /// Task reward of the state reached.
    pub reward: f32,
    /// Number of collision pairs during the step (each pair counted once, §5.2 ACN).
    pub collisions: u32,
    /// Contact events during the step: pairs that touch now and did not during the
    /// previous step (a lasting contact counts once; [`crate::contacts`]).
    pub contact_events: u32,
    /// The episode ended by the task's own rule.
    pub terminated: bool,
    /// The episode ended because the horizon was reached.
    pub truncated: bool,
}

/// One simulated environment: a state vector, a velocity action, seeded resets.
///
/// Implementations keep their own random stream, so a batch of them can be stepped on any
/// number of threads with identical results.
pub trait Environment: Send + Sync {
    /// The layout of [`observe`](Self::observe)'s output.
    fn layout(&self) -> &StateLayout;
    /// Dimension of an action (velocities of the agent part, in SI units).
    fn action_dim(&self) -> usize;
    /// Starts a new episode. `Some(seed)` re-seeds the environment's stream first; `None`
    /// continues it.
    fn reset(&mut self, seed: Option<u64>) -> SimResult<()>;
    /// Writes the current normalised state into `out` (length `layout().dim()`).
    fn observe(&self, out: &mut [f32]);
    /// Applies one action and advances the simulation by one environment step.
    ///
    /// The action must be finite and of length [`action_dim`](Self::action_dim); callers
    /// check this once for a whole batch.
    fn step(&mut self, action: &[f32]) -> Transition;
    /// Steps taken in the current episode.
    fn elapsed(&self) -> usize;
}

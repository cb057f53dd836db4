//! The contract between the planner loop and the score networks.

/// The target and support gradient fields, evaluated together on a batch.
///
/// The planner calls [`evaluate`](Self::evaluate) once per step on the states of the whole
/// batch (`B × d`, row-major, normalised), and receives `∇ log p_tar` and, when asked,
/// `∇ log p_sup` for the agent part (`B × d_a` each). Implementations may be anything: an
/// analytic field in tests, or Python callables (TorchScript networks) in the bindings.
/// Their error type is kept as it is, so a Python exception reaches the caller unchanged.
pub trait FieldPair {
    /// The error an evaluation can raise.
    type Error;

    /// Writes the target gradient into `target` and, if `support` is `Some`, the support
    /// gradient into it.
    fn evaluate(
        &mut self,
        states: &[f32],
        batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> Result<(), Self::Error>;
}

/// A [`FieldPair`] from two closures `f(states, batch, out)`; handy for analytic fields.
pub struct FnFields<T, S> {
    /// The target field.
    pub target: T,
    /// The support field.
    pub support: S,
}

impl<T, S, E> FieldPair for FnFields<T, S>
where
    T: FnMut(&[f32], usize, &mut [f32]) -> Result<(), E>,
    S: FnMut(&[f32], usize, &mut [f32]) -> Result<(), E>,
{
    type Error = E;

    fn evaluate(
        &mut self,
        states: &[f32],
        batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> Result<(), E> {
        (self.target)(states, batch, target)?;
        if let Some(support) = support {
            (self.support)(states, batch, support)?;
        }
        Ok(())
    }
}

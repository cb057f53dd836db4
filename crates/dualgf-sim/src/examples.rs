//! Sets of example states (target or support examples).

use crate::StateLayout;

/// A set of example states, stored row-major as `count × dim` `f32` values.
#[derive(Debug, Clone, PartialEq)]
pub struct ExampleSet {
    /// Layout of every row.
    pub layout: StateLayout,
    /// Row-major values, `count() * layout.dim()` of them.
    pub states: Vec<f32>,
}

impl ExampleSet {
    /// Number of examples.
    pub fn count(&self) -> usize {
        self.states.len() / self.layout.dim().max(1)
    }

    /// Example `i` as a slice.
    pub fn row(&self, i: usize) -> &[f32] {
        let d = self.layout.dim();
        &self.states[i * d..(i + 1) * d]
    }
}

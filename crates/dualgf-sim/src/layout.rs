//! The state layout: which entries of a state vector the planner moves.

/// How a flat state vector `s = [s_a, s_c]` is laid out (§4.4 of the paper).
///
/// The agent part `s_a` (the first [`agent_dim`](Self::agent_dim) entries) is what the
/// planner moves and what the score fields return a gradient for; the condition part `s_c`
/// (the rest) is observed but fixed (goal, obstacles, class labels).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateLayout {
    /// Dimension of the agent part `s_a`.
    pub agent_dim: usize,
    /// Dimension of the condition part `s_c`.
    pub condition_dim: usize,
    /// Named blocks, in order, as `(name, width)`; their widths add up to [`dim`](Self::dim).
    pub blocks: Vec<(String, usize)>,
}

impl StateLayout {
    /// Full state dimension `d = d_a + d_c`.
    pub fn dim(&self) -> usize {
        self.agent_dim + self.condition_dim
    }

    /// A compact, stable description such as `agent:2,goal:2,obstacle0:5,...`, stored with
    /// examples and exported fields so that files made for another layout are refused.
    pub fn signature(&self) -> String {
        self.blocks
            .iter()
            .map(|(name, width)| format!("{name}:{width}"))
            .collect::<Vec<_>>()
            .join(",")
    }
}

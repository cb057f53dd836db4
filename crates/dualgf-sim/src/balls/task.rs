//! The three ball rearrangement tasks (App. A.2).

use crate::SimResult;
use crate::family::task_by_name;

/// Which pattern the 21 balls are to form (App. A.2, Fig. 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BallTask {
    /// All balls on one circle, anywhere in the arena, colours in any order.
    Circling,
    /// Three clusters, one per colour.
    Clustering,
    /// One circle on which each colour fills a contiguous arc.
    CirclingClustering,
}

impl BallTask {
    /// Every task, in the paper's order.
    pub const ALL: [BallTask; 3] = [
        BallTask::Circling,
        BallTask::Clustering,
        BallTask::CirclingClustering,
    ];

    /// The task's public name.
    pub fn name(self) -> &'static str {
        match self {
            BallTask::Circling => "circling",
            BallTask::Clustering => "clustering",
            BallTask::CirclingClustering => "circling-clustering",
        }
    }

    /// Looks a task up by its public name.
    pub fn from_name(name: &str) -> SimResult<Self> {
        task_by_name(&Self::ALL, Self::name, name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_refused() {
        for task in BallTask::ALL {
            assert_eq!(BallTask::from_name(task.name()).unwrap(), task);
        }
        let err = BallTask::from_name("circle").unwrap_err();
        assert!(err.to_string().contains("circling-clustering"), "{err}");
    }
}

//! The three task variants that share the navigation world.

use crate::SimResult;
use crate::family::task_by_name;

/// Which variant of the navigation world (App. A.1, Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NavigationTask {
    /// One fixed obstacle layout for every episode; random start and goal.
    NavigationStatic,
    /// Obstacles re-drawn every episode; random start and goal.
    NavigationDynamic,
    /// Obstacles re-drawn every episode; the goal is re-drawn whenever the agent reaches it.
    Tracking,
}

impl NavigationTask {
    /// Every variant, in the paper's order.
    pub const ALL: [NavigationTask; 3] = [
        NavigationTask::NavigationStatic,
        NavigationTask::NavigationDynamic,
        NavigationTask::Tracking,
    ];

    /// The task's public name.
    pub fn name(self) -> &'static str {
        match self {
            NavigationTask::NavigationStatic => "navigation-static",
            NavigationTask::NavigationDynamic => "navigation-dynamic",
            NavigationTask::Tracking => "tracking",
        }
    }

    /// Looks a task up by its public name.
    pub fn from_name(name: &str) -> SimResult<Self> {
        task_by_name(&Self::ALL, Self::name, name)
    }

    /// Whether the obstacles are re-drawn at every reset.
    pub fn redraws_obstacles(self) -> bool {
        !matches!(self, NavigationTask::NavigationStatic)
    }

    /// Whether the goal moves once it is reached.
    pub fn moves_goal(self) -> bool {
        matches!(self, NavigationTask::Tracking)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_refused() {
        for task in NavigationTask::ALL {
            assert_eq!(NavigationTask::from_name(task.name()).unwrap(), task);
        }
        let err = NavigationTask::from_name("navigation").unwrap_err();
        assert!(err.to_string().contains("tracking"), "{err}");
    }
}

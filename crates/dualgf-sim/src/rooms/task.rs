//! The one task of Room Rearrangement.

use crate::SimResult;
use crate::family::task_by_name;

/// Rearranging a bedroom's furniture towards the layouts of real bedrooms (A.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RoomTask {
    /// The task (the paper's "Room Rearrangement").
    Room,
}

impl RoomTask {
    /// Every task.
    pub const ALL: [RoomTask; 1] = [RoomTask::Room];

    /// The task's public name.
    pub fn name(self) -> &'static str {
        "room"
    }

    /// Looks a task up by its public name.
    pub fn from_name(name: &str) -> SimResult<Self> {
        task_by_name(&Self::ALL, Self::name, name)
    }
}

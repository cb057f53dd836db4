//! The physical and task constants of Room Rearrangement, each with its source.
//!
//! *A.3* marks the DualGF paper (App. A.3); *TarGF* the reference code's proxy simulator
//! (`shared/notes/reference-environments.md` §6, `shared/notes/rooms.md` §1); *ours* our
//! choice where both are silent, with the reason beside it.

/// Physical and task constants of Room Rearrangement.
#[derive(Debug, Clone, PartialEq)]
pub struct RoomConfig {
    /// Mass of every object, kg. TarGF: 10.
    pub mass: f32,
    /// Friction of objects and walls. TarGF: 0 everywhere (lateral, spinning, rolling; the
    /// floor too, so it exerts no force in the plane).
    pub friction: f32,
    /// Restitution of every object. TarGF `main`: 0.01 (d62e96c had 0.98).
    pub restitution: f32,
    /// Duration of one environment step, s. TarGF: 8 sub-steps of 1/240 s.
    pub dt: f32,
    /// Physics sub-steps per environment step; contacts are counted after each. TarGF: 8.
    pub substeps: usize,
    /// rapier's solver iterations per sub-step (ours, as for the balls: 8).
    pub solver_iterations: usize,
    /// Largest speed of an object, m/s: the positional part of the joint action is scaled
    /// so its largest component is at most this. TarGF `configs/targf_room.py`: 4.
    pub v_max: f32,
    /// Largest turning rate, rad/s: the angular part is scaled alike. TarGF: the same
    /// `max_vel`, 4.
    pub omega_max: f32,
    /// Episode length. A.3: 100 (TarGF: 250).
    pub horizon: usize,
    /// Half-thickness of the wall boxes, m (ours: far above what an object moves in a
    /// sub-step, 4 m/s / 240 Hz ≈ 17 mm, and than a Brownian kick, so nothing tunnels).
    pub wall_half_thickness: f32,
    /// Two objects *touch* (a collision of §5.2) when their gap after a sub-step is at most
    /// this, m (ours: 1 mm, as Bullet's contact threshold at the rooms' scale).
    pub contact_tolerance: f32,
    /// Sub-steps overlap removal may take before it gives up. TarGF: 10 000.
    pub max_overlap_substeps: usize,
    /// Sub-steps of the Brownian shuffle that makes an initial state from a test room.
    /// A.3 and TarGF d62e96c: 1000 (`main`: 10 000).
    pub shuffle_substeps: usize,
    /// Standard deviation of the shuffle's velocities per axis, m/s. TarGF: 5.
    pub shuffle_linear_std: f32,
    /// Standard deviation of the shuffle's turning rates, rad/s. TarGF: 2.
    pub shuffle_angular_std: f32,
}

impl Default for RoomConfig {
    fn default() -> Self {
        RoomConfig {
            mass: 10.0,
            friction: 0.0,
            restitution: 0.01,
            dt: 8.0 / 240.0,
            substeps: 8,
            solver_iterations: 8,
            v_max: 4.0,
            omega_max: 4.0,
            horizon: 100,
            wall_half_thickness: 0.5,
            contact_tolerance: 1e-3,
            max_overlap_substeps: 10_000,
            shuffle_substeps: 1000,
            shuffle_linear_std: 5.0,
            shuffle_angular_std: 2.0,
        }
    }
}

//! The velocity controller of Eq. 11 and a waypoint follower built on it.
//!
//! Eq. 11 turns a direction `d` (a gradient, a force, or the way to a waypoint) into the
//! velocity `a = v_max · d / ‖d‖`. A planner that knows where it is heading also knows how
//! far it may go, so the controller takes that distance too and never overshoots it: the
//! speed is `min(v_max, distance / Δt)`.

use dualgf_sim::navigation::NavigationConfig;

use super::{ConfigError, check_positive, distance};

/// Eq. 11 with a no-overshoot cap: `v = min(v_max, max_distance/Δt) · d/‖d‖`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityController {
    /// Speed limit `v_max`, in m/s.
    pub v_max: f32,
    /// Environment step `Δt`, in seconds.
    pub dt: f32,
}

impl VelocityController {
    /// The controller of the navigation tasks (`v_max` and `Δt` of the config).
    pub fn for_navigation(config: &NavigationConfig) -> Self {
        VelocityController {
            v_max: config.v_max,
            dt: config.dt,
        }
    }

    /// Checks that `v_max` and `dt` are finite and positive.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("v_max", self.v_max)?;
        check_positive("dt", self.dt)
    }

    /// The velocity along `direction` (any scale, any units) that covers at most
    /// `max_distance` metres in one step.
    ///
    /// Zero, never NaN, when the direction is zero or not finite, or `max_distance ≤ 0`.
    pub fn command(&self, direction: [f32; 2], max_distance: f32) -> [f32; 2] {
        let norm = direction[0].hypot(direction[1]);
        let speed = self.v_max.min(max_distance / self.dt);
        if !(norm.is_finite() && norm > 0.0 && speed > 0.0) {
            return [0.0, 0.0];
        }
        [direction[0] * speed / norm, direction[1] * speed / norm]
    }

    /// The velocity that heads straight for `target` from `position` without overshooting.
    pub fn towards(&self, position: [f32; 2], target: [f32; 2]) -> [f32; 2] {
        let d = [target[0] - position[0], target[1] - position[1]];
        self.command(d, distance(position, target))
    }
}

/// Settings of the [`WaypointFollower`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerConfig {
    /// A waypoint counts as reached when the agent centre is this close, in metres.
    ///
    /// Default 1e-5 m (ours). The controller lands on a waypoint exactly up to the
    /// simulator's rounding, so the tolerance only absorbs that; the agent then leaves from
    /// at most this far off the path. PRM edges may pass an obstacle with as little as the
    /// contact tolerance (0.5 mm) to spare, so the tolerance must stay well below it.
    pub waypoint_tolerance: f32,
}

impl Default for FollowerConfig {
    fn default() -> Self {
        FollowerConfig {
            waypoint_tolerance: 1e-5,
        }
    }
}

impl FollowerConfig {
    /// Checks that the tolerance is finite and positive.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("waypoint_tolerance", self.waypoint_tolerance)
    }
}

/// Drives the agent along a polyline, one waypoint after the other.
///
/// Each step it skips the waypoints already reached, then heads for the next one at
/// `min(v_max, ‖w − x‖/Δt)`; with no path, or once the last waypoint is reached, it
/// commands zero velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct WaypointFollower {
    controller: VelocityController,
    config: FollowerConfig,
    waypoints: Vec<[f32; 2]>,
    next: usize,
}

impl WaypointFollower {
    /// A follower with no path (it holds still).
    pub fn new(controller: VelocityController, config: FollowerConfig) -> Self {
        WaypointFollower {
            controller,
            config,
            waypoints: Vec::new(),
            next: 0,
        }
    }

    /// Follows `waypoints` from the first one.
    pub fn set_path(&mut self, waypoints: Vec<[f32; 2]>) {
        self.waypoints = waypoints;
        self.next = 0;
    }

    /// Drops the path (the follower holds still).
    pub fn clear(&mut self) {
        self.set_path(Vec::new());
    }

    /// The waypoint the agent heads for, or `None` at the end of the path.
    pub fn next_waypoint(&self) -> Option<[f32; 2]> {
        self.waypoints.get(self.next).copied()
    }

    /// Whether there is no path or every waypoint has been reached.
    pub fn is_done(&self) -> bool {
        self.next >= self.waypoints.len()
    }

    /// The velocity command (m/s) at `position`.
    pub fn command(&mut self, position: [f32; 2]) -> [f32; 2] {
        while let Some(w) = self.next_waypoint() {
            if distance(position, w) > self.config.waypoint_tolerance {
                return self.controller.towards(position, w);
            }
            self.next += 1;
        }
        [0.0, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controller() -> VelocityController {
        VelocityController::for_navigation(&NavigationConfig::default())
    }

    #[test]
    fn command_saturates_at_v_max_and_does_not_overshoot() {
        let c = controller();
        let v = c.command([3.0, 4.0], 1.0);
        assert!((v[0] - 0.6 * c.v_max).abs() < 1e-6 && (v[1] - 0.8 * c.v_max).abs() < 1e-6);
        // 1 mm away: one step of 1 mm, not v_max·Δt = 6 mm.
        let v = c.towards([0.0, 0.0], [0.001, 0.0]);
        assert!((v[0] * c.dt - 0.001).abs() < 1e-7, "{v:?}");
    }

    #[test]
    fn degenerate_directions_give_zero_not_nan() {
        let c = controller();
        assert_eq!(c.command([0.0, 0.0], 1.0), [0.0, 0.0]);
        assert_eq!(c.command([f32::NAN, 1.0], 1.0), [0.0, 0.0]);
        assert_eq!(c.command([f32::INFINITY, 1.0], 1.0), [0.0, 0.0]);
        assert_eq!(c.command([1.0, 0.0], 0.0), [0.0, 0.0]);
        assert_eq!(c.towards([0.1, 0.1], [0.1, 0.1]), [0.0, 0.0]);
    }

    #[test]
    fn follower_visits_waypoints_in_order_then_stops() {
        let c = controller();
        let mut f = WaypointFollower::new(c, FollowerConfig::default());
        assert_eq!(f.command([0.0, 0.0]), [0.0, 0.0], "no path: hold still");
        let path = vec![[0.0, 0.0], [0.01, 0.0], [0.01, 0.01]];
        f.set_path(path.clone());
        let mut x = [0.0f32, 0.0];
        let mut visited = Vec::new();
        for _ in 0..20 {
            let v = f.command(x);
            x = [x[0] + v[0] * c.dt, x[1] + v[1] * c.dt];
            if let Some(w) = f.next_waypoint()
                && visited.last() != Some(&w)
            {
                visited.push(w);
            }
        }
        assert_eq!(visited, path[1..].to_vec());
        assert!(f.is_done());
        assert!(distance(x, [0.01, 0.01]) < 1e-6, "{x:?}");
        // The corner is reached exactly, so the agent never leaves the polyline.
        assert_eq!(f.command(x), [0.0, 0.0]);
    }
}

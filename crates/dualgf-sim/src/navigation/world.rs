//! The rapier2d world of one navigation scene: a velocity-driven disc among fixed boxes.

use rapier2d::prelude::*;

use super::{BoxObstacle, CollisionChecker, NavigationConfig};
use crate::ContactCounter;
use crate::arena::wall_boxes;

/// The physics of one scene.
///
/// The agent is a dynamic disc (rotation locked: it is a particle) whose velocity is set once
/// per environment step, as PyBullet's `resetBaseVelocity` is in the authors' environments;
/// obstacles and walls are fixed cuboids. Gravity is zero: the scene is a top-down view of
/// smooth planes (A.1).
pub struct NavigationWorld {
    world: PhysicsWorld,
    agent: RigidBodyHandle,
    checker: CollisionChecker,
    contacts: ContactCounter,
    v_max: f32,
    substeps: usize,
    solver_substeps: usize,
    fast_path: bool,
}

impl NavigationWorld {
    /// Builds the world with the agent at `agent` (metres).
    ///
    /// A fresh world per episode keeps rapier's internal state (handles, warm-start
    /// impulses) identical for identical scenes, so episodes are reproducible.
    pub fn new(config: &NavigationConfig, obstacles: &[BoxObstacle], agent: [f32; 2]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.length_unit = config.length_unit;
        world.integration_parameters.num_solver_iterations = config.solver_iterations;
        world.integration_parameters.dt = config.dt / config.substeps as f32;

        let (agent_handle, _) = world.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(agent[0], agent[1]))
                .lock_rotations()
                .can_sleep(false)
                .ccd_enabled(true),
            ColliderBuilder::ball(config.agent_radius)
                .friction(config.friction)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(0.0),
        );
        let mut bodies = Vec::with_capacity(obstacles.len() + 4);
        for o in obstacles {
            bodies.push(
                world.insert_collider(
                    ColliderBuilder::cuboid(o.side / 2.0, o.side / 2.0)
                        .translation(Vector::new(o.center[0], o.center[1]))
                        .rotation(o.yaw)
                        .friction(config.friction)
                        .friction_combine_rule(CoefficientCombineRule::Multiply),
                    None,
                ),
            );
        }
        for (center, half) in wall_boxes(config.arena_half_extent, config.wall_half_thickness) {
            bodies.push(
                world.insert_collider(
                    ColliderBuilder::cuboid(half[0], half[1])
                        .translation(Vector::new(center[0], center[1]))
                        .friction(config.wall_friction)
                        .friction_combine_rule(CoefficientCombineRule::Multiply),
                    None,
                ),
            );
        }
        // The agent against every obstacle, then every wall (the bit order of `step`'s mask).
        let agent_collider = world.bodies[agent_handle].colliders()[0];
        let pairs = bodies.into_iter().map(|b| (agent_collider, b)).collect();
        let contacts = ContactCounter::new(&world, pairs, config.contact_tolerance);
        NavigationWorld {
            contacts,
            world,
            agent: agent_handle,
            checker: CollisionChecker::new(config, obstacles),
            v_max: config.v_max,
            substeps: config.substeps,
            solver_substeps: config.solver_iterations,
            fast_path: config.free_motion_fast_path,
        }
    }

    /// Where free flight at `v` from `p` ends after one environment step, with the float
    /// operations of rapier's integrator (one position update per solver sub-step), so
    /// that the fast path and rapier agree to rounding.
    fn free_flight(&self, p: [f32; 2], v: [f32; 2]) -> [f32; 2] {
        let h = self.world.integration_parameters.dt / self.solver_substeps as f32;
        let mut q = Vector::new(p[0], p[1]);
        let step = Vector::new(v[0], v[1]) * h;
        for _ in 0..self.substeps * self.solver_substeps {
            q += step;
        }
        [q.x, q.y]
    }

    /// The agent's centre, in metres.
    pub fn agent_position(&self) -> [f32; 2] {
        let t = self.world.bodies[self.agent].translation();
        [t.x, t.y]
    }

    /// The collision checker of this scene.
    pub fn checker(&self) -> &CollisionChecker {
        &self.checker
    }

    /// Sets the agent velocity (m/s, scaled down to `‖v‖ ≤ v_max`), runs the sub-steps of one
    /// environment step, and returns the mask of bodies the agent touched in any sub-step.
    ///
    /// With the free-motion fast path on, a step whose swept disc clears every body by more
    /// than the contact tolerance moves the agent by `v·Δt` without a rapier step: rapier
    /// would apply no contact impulse there, so the motion is the same free flight (to
    /// float rounding), at the cost of one capsule query instead of a solver step.
    pub fn step(&mut self, velocity: [f32; 2]) -> u64 {
        let v = clip_norm(velocity, self.v_max);
        if self.fast_path {
            let p = self.agent_position();
            let end = self.free_flight(p, v);
            if self.checker.is_segment_free(p, end) {
                let body = &mut self.world.bodies[self.agent];
                body.set_translation(Vector::new(end[0], end[1]), true);
                body.set_linvel(Vector::new(v[0], v[1]), true);
                return 0;
            }
        }
        self.world.bodies[self.agent].set_linvel(Vector::new(v[0], v[1]), true);
        self.contacts.begin_step();
        for _ in 0..self.substeps {
            self.world.step();
            self.contacts.record(&self.world);
        }
        self.contacts
            .touched()
            .iter()
            .take(64)
            .enumerate()
            .fold(0, |mask, (i, t)| mask | (u64::from(*t) << i))
    }
}

/// Scales `v` down so that `‖v‖ ≤ limit` (direction kept).
pub fn clip_norm(v: [f32; 2], limit: f32) -> [f32; 2] {
    let norm = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if norm > limit {
        [v[0] * limit / norm, v[1] * limit / norm]
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_path_leaves_trajectories_with_contacts_unchanged() {
        use crate::navigation::{NavigationTask, samplers};
        // Episodes that head for their goal at full speed, through boxes and along walls.
        let fast = NavigationConfig::default();
        let slow = NavigationConfig {
            free_motion_fast_path: false,
            ..fast.clone()
        };
        let scenes =
            samplers::initial_scenes(&fast, NavigationTask::NavigationDynamic, 40, 3).unwrap();
        let (mut contacts, mut free) = (0, 0);
        for scene in scenes {
            let mut a = NavigationWorld::new(&fast, &scene.obstacles, scene.agent);
            let mut b = NavigationWorld::new(&slow, &scene.obstacles, scene.agent);
            for step in 0..100 {
                let p = b.agent_position();
                // Towards the goal, then wiggling, so that contacts start and end.
                let angle = (step as f32 * 0.7).sin();
                let d = [scene.goal[0] - p[0], scene.goal[1] - p[1]];
                let v = [
                    (d[0] * angle.cos() - d[1] * angle.sin()) * 100.0,
                    (d[0] * angle.sin() + d[1] * angle.cos()) * 100.0,
                ];
                let (ta, tb) = (a.step(v), b.step(v));
                assert_eq!(ta, tb, "contacts differ at step {step}");
                contacts += usize::from(tb != 0);
                free += usize::from(tb == 0);
                let (pa, pb) = (a.agent_position(), b.agent_position());
                let gap = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2)).sqrt();
                assert!(gap <= 1e-6, "trajectories differ by {gap} m at step {step}");
            }
        }
        assert!(
            contacts > 100 && free > 500,
            "{contacts} contact steps, {free} free"
        );
    }

    #[test]
    fn free_motion_follows_the_command_and_walls_stop_the_agent() {
        let cfg = NavigationConfig::default();
        let mut world = NavigationWorld::new(&cfg, &[], [0.0, 0.0]);
        let touched = world.step([0.1, 0.0]);
        assert_eq!(touched, 0);
        let p = world.agent_position();
        assert!((p[0] - 0.1 * cfg.dt).abs() < 1e-5, "{p:?}");
        assert!(p[1].abs() < 1e-6);
        // Speed above v_max is clipped.
        let mut world = NavigationWorld::new(&cfg, &[], [0.0, 0.0]);
        world.step([0.0, 10.0]);
        assert!((world.agent_position()[1] - cfg.v_max * cfg.dt).abs() < 1e-5);
        // Drive into the +x wall: the agent stops at it and the contact is counted.
        let mut touched = 0;
        for _ in 0..40 {
            touched |= world.step([cfg.v_max, 0.0]);
        }
        let x = world.agent_position()[0];
        let limit = cfg.arena_half_extent - cfg.agent_radius;
        assert!(x <= limit + 1e-4 && x > limit - 1e-3, "{x} vs {limit}");
        assert_eq!(touched, 0b0001, "only the +x wall");
    }

    #[test]
    fn an_obstacle_blocks_the_agent() {
        let cfg = NavigationConfig::default();
        let obstacle = BoxObstacle {
            center: [0.05, 0.0],
            yaw: 0.0,
            side: 0.04,
        };
        let mut world = NavigationWorld::new(&cfg, &[obstacle], [-0.05, 0.0]);
        let mut touched = 0;
        for _ in 0..40 {
            touched |= world.step([cfg.v_max, 0.0]);
        }
        let x = world.agent_position()[0];
        let face = 0.05 - 0.02 - cfg.agent_radius;
        assert!(
            (x - face).abs() < 1e-3,
            "stopped at the face: {x} vs {face}"
        );
        assert_eq!(touched, 0b1, "the obstacle is body 0");
    }
}

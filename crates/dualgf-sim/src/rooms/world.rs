//! The rapier2d world of one room: boxes that translate and rotate between four walls.

use rand_distr::{Distribution, Normal};
use rapier2d::prelude::*;

use super::{Room, RoomConfig, RoomObject};
use crate::arena::{insert_walls, rectangle_walls};
use crate::contacts::body_pairs;
use crate::parry::query;
use crate::seeding::Rng;
use crate::{ContactCounter, SimError, SimResult};

/// The physics of one room.
///
/// - Each object is a dynamic box of its footprint with the mass of [`RoomConfig::mass`]
///   and a uniform box's moment of inertia (`m (w² + d²) / 12`); it translates and turns.
/// - The four walls are fixed boxes outside the room's bounds. Friction is zero everywhere
///   and gravity is zero: a top view of TarGF's zero-friction floor.
/// - No CCD, no sleeping, no contact recycling, and no broad-phase optimisation, for the
///   reasons [`crate::balls::BallWorld`] gives; a fresh world per episode keeps episodes
///   reproducible.
///
/// Every object pair is watched for contacts (walls are not, as TarGF's contact matrix is
/// object against object).
pub struct RoomWorld {
    world: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    contacts: ContactCounter,
    room: Room,
    config: RoomConfig,
}

impl RoomWorld {
    /// The world of `room` (checked by the caller: [`Room::check`]), every object at rest.
    pub fn new(config: &RoomConfig, room: &Room) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.broad_phase =
            BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None);
        let params = &mut world.integration_parameters;
        params.num_solver_iterations = config.solver_iterations;
        params.dt = config.dt / config.substeps as f32;
        params.contact_recycling = false;
        params.max_ccd_substeps = 0;
        let bodies: Vec<RigidBodyHandle> = room
            .objects
            .iter()
            .map(|o| {
                let m = config.mass;
                let inertia = m * (o.width * o.width + o.depth * o.depth) / 12.0;
                let (handle, _) = world.insert(
                    RigidBodyBuilder::dynamic()
                        .pose(Pose::new(Vector::new(o.x, o.y), o.yaw))
                        .additional_mass_properties(MassProperties::new(Vector::ZERO, m, inertia))
                        .can_sleep(false),
                    ColliderBuilder::cuboid(o.width / 2.0, o.depth / 2.0)
                        .density(0.0)
                        .friction(config.friction)
                        .friction_combine_rule(CoefficientCombineRule::Multiply)
                        .restitution(config.restitution)
                        .restitution_combine_rule(CoefficientCombineRule::Multiply),
                );
                handle
            })
            .collect();
        insert_walls(
            &mut world,
            rectangle_walls(room.half_width, room.half_depth, config.wall_half_thickness),
            config.friction,
            1.0,
        );
        let pairs = body_pairs(&world, &bodies);
        let contacts = ContactCounter::new(&world, pairs, config.contact_tolerance);
        RoomWorld {
            world,
            bodies,
            contacts,
            room: room.clone(),
            config: config.clone(),
        }
    }

    /// The room with every object where it is now.
    pub fn room(&self) -> &Room {
        &self.room
    }

    /// Sets every object's velocity from the joint command `actions` (`(vx, vy, ω)` per
    /// object, m/s and rad/s; the positional and the angular parts each scaled so that
    /// their largest component is at most [`RoomConfig::v_max`] / [`RoomConfig::omega_max`],
    /// TarGF's joint ∞-norm scale), runs one environment step's sub-steps, and returns the
    /// number of object pairs that touched in any of them. Panics unless `actions` holds 3
    /// values per object (callers check actions once per batch).
    pub fn step(&mut self, actions: &[f32]) -> u32 {
        assert_eq!(actions.len(), 3 * self.bodies.len(), "3 values per object");
        let largest = |k: usize| {
            actions
                .chunks_exact(3)
                .fold(0.0f32, |m, a| m.max(a[k].abs()))
        };
        let v_scale = (self.config.v_max / (largest(0).max(largest(1)) + 1e-7)).min(1.0);
        let w_scale = (self.config.omega_max / (largest(2) + 1e-7)).min(1.0);
        for (&b, a) in self.bodies.iter().zip(actions.chunks_exact(3)) {
            let body = &mut self.world.bodies[b];
            body.set_linvel(Vector::new(a[0] * v_scale, a[1] * v_scale), true);
            body.set_angvel(a[2] * w_scale, true);
        }
        self.contacts.begin_step();
        for _ in 0..self.config.substeps {
            self.substep();
            self.contacts.record(&self.world);
        }
        self.contacts.count()
    }

    /// Contact events of the last [`step`](Self::step): object pairs that touched during it
    /// and not during the step before.
    pub fn contact_events(&self) -> u32 {
        self.contacts.events()
    }

    /// Whether each object pair `(i, j)`, `i < j` in lexicographic order, touched during
    /// the last [`step`](Self::step).
    pub fn touched_pairs(&self) -> &[bool] {
        self.contacts.touched()
    }

    /// Shuffles the room by Brownian motion (A.3 and TarGF's initial states): for `substeps`
    /// sub-steps every object gets a fresh velocity, `N(0, linear_std²)` per axis (m/s) and
    /// `N(0, angular_std²)` (rad/s), drawn from `rng`; then every object stops.
    pub fn brownian(&mut self, rng: &mut Rng, substeps: usize, linear_std: f32, angular_std: f32) {
        let linear = Normal::new(0.0, linear_std).expect("a finite std");
        let angular = Normal::new(0.0, angular_std).expect("a finite std");
        for _ in 0..substeps {
            for &b in &self.bodies {
                let v = Vector::new(linear.sample(rng), linear.sample(rng));
                let body = &mut self.world.bodies[b];
                body.set_linvel(v, true);
                body.set_angvel(angular.sample(rng), true);
            }
            self.substep();
        }
        self.zero_velocities();
    }

    /// Stops every object.
    pub fn zero_velocities(&mut self) {
        for &b in &self.bodies {
            let body = &mut self.world.bodies[b];
            body.set_linvel(Vector::ZERO, true);
            body.set_angvel(0.0, true);
        }
    }

    /// Separates overlapping objects by simulation, as the balls' overlap removal does:
    /// every object is stopped after each sub-step, so the push-out creates no momentum,
    /// until the room passes [`Room::check`]'s own tests (no object past the walls, no pair
    /// overlapping, each with [`super::scene::TOLERANCE`]), so a room it returns is one that
    /// every reset accepts. Returns the sub-steps run; after
    /// [`RoomConfig::max_overlap_substeps`] it gives up with [`SimError::SamplingFailed`].
    pub fn remove_overlaps(&mut self) -> SimResult<usize> {
        self.zero_velocities();
        let mut substeps = 0;
        while let Some(what) = self.deepest_overlap() {
            if substeps >= self.config.max_overlap_substeps {
                return Err(SimError::SamplingFailed(format!(
                    "overlap removal left {what} after {substeps} sub-steps"
                )));
            }
            self.substep();
            self.zero_velocities();
            substeps += 1;
        }
        Ok(substeps)
    }

    /// The first object past the walls or pair overlapping, by [`Room::check`]'s rules.
    fn deepest_overlap(&self) -> Option<String> {
        let room = &self.room;
        for (i, a) in room.objects.iter().enumerate() {
            if !room.contains(a) {
                return Some(format!("object {i} in a wall"));
            }
            for (j, b) in room.objects.iter().enumerate().skip(i + 1) {
                if a.overlaps(b) {
                    return Some(format!("objects {i} and {j} overlapping"));
                }
            }
        }
        None
    }

    fn substep(&mut self) {
        self.world.step();
        for (&b, o) in self.bodies.iter().zip(&mut self.room.objects) {
            let pose = self.world.bodies[b].position();
            o.x = pose.translation.x;
            o.y = pose.translation.y;
            o.yaw = pose.rotation.angle();
        }
    }
}

/// How deep two boxes overlap, metres (0 when apart).
pub fn penetration(a: &RoomObject, b: &RoomObject) -> f32 {
    query::contact(&a.pose(), &a.shape(0.0), &b.pose(), &b.shape(0.0), 0.0)
        .ok()
        .flatten()
        .map_or(0.0, |c| (-c.dist).max(0.0))
}

//! The rapier2d world of one ball scene: velocity-driven balls between four walls.

use rapier2d::prelude::*;

use super::BallConfig;
use super::scene::{closest_pair, has_overlap};
use crate::arena::{insert_walls, wall_boxes};
use crate::contacts::body_pairs;
use crate::{ContactCounter, SimError, SimResult};

/// The physics of one ball scene.
///
/// - Balls are dynamic discs with the mass and restitution of their class and the moment
///   of inertia of a solid sphere (`2/5·m·r²`). Rotation is free: PyBullet's balls spin
///   about the vertical axis when friction acts between two of them, which is a 2D
///   rotation here; a disc's pose does not enter the state, so it only affects how the
///   friction impulse is shared between spin and motion.
/// - The four walls are fixed cuboids outside `±wall_bound`, friction 0, restitution 1.
/// - Gravity is zero: the scene is a top view of a frictionless floor, which exerts no
///   force in the plane (EbOR's floor friction multiplies to 0).
/// - Friction and restitution combine by product, as in Bullet (see [`BallConfig`]).
/// - No CCD (`max_ccd_substeps = 0`, which also turns off rapier's automatic CCD against
///   fixed bodies): a ball moves at most ≈ 2 mm per 5 ms sub-step (0.3 m/s per component;
///   a bounce of a light ball off a heavy one stays below 1 m/s), far less than its 25 mm
///   radius or the 50 mm wall half-thickness. rapier's CCD clamp also held balls that
///   slid along a wall 0.12 mm inside it (its slop), which overlap removal then never
///   cleared.
/// - Sleeping is off, so a resting ball always answers a new velocity, and rapier's contact
///   recycling is off, so contacts are recomputed from the current poses at every
///   sub-step (the recycling tolerance, `0.05·length_unit` = 1.25 mm, exceeds the contact
///   tolerance).
///
/// - The broad phase's incremental BVH optimizer is off: with 25 colliders the tree's
///   quality does not matter, and the optimizer took 9 % of a step. It only reshapes the
///   tree, but that changes the order in which new contact pairs are found, hence the
///   solver's order of contacts in crowded scenes and the last bits of their impulses:
///   4000 steps of 40 scenes under random commands were bit-identical, and of the ball
///   evaluation's rows only those with many contacts per step moved (DualGF wo Sup,
///   TarGF(ORCA), TarGF(SAC), the `--step-norm inf` rows; by less than the spread over
///   seeds).
///
/// A fresh world per episode keeps rapier's internal state (handles, warm-start impulses)
/// identical for identical scenes, so episodes are reproducible.
pub struct BallWorld {
    world: PhysicsWorld,
    balls: Vec<RigidBodyHandle>,
    contacts: ContactCounter,
    radius: f32,
    v_max: f32,
    substeps: usize,
    overlap_tolerance: f32,
    limit: f32,
    max_overlap_substeps: usize,
    positions: Vec<[f32; 2]>,
}

impl BallWorld {
    /// Builds the world with ball `i` at `positions[i]` (metres), of class `classes[i]`
    /// (`< 3`); every ball starts at rest.
    ///
    /// # Panics
    ///
    /// When the lengths differ or a class is 3 or more ([`BallScene::validate`] checks
    /// both for scenes from users).
    ///
    /// [`BallScene::validate`]: super::BallScene::validate
    pub fn new(config: &BallConfig, positions: &[[f32; 2]], classes: &[u8]) -> Self {
        assert_eq!(positions.len(), classes.len(), "one class per ball");
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.broad_phase =
            BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None);
        let params = &mut world.integration_parameters;
        params.length_unit = config.length_unit;
        params.num_solver_iterations = config.solver_iterations;
        params.dt = config.dt / config.substeps as f32;
        params.contact_recycling = false;
        params.max_ccd_substeps = 0;
        let softness = SpringCoefficients::new(config.contact_frequency, config.contact_damping);
        params.contact_softness = softness;
        params.static_contact_softness = softness;
        params.normalized_max_corrective_velocity =
            config.max_corrective_velocity / config.length_unit;
        params.normalized_prediction_distance = config.prediction_distance / config.length_unit;

        let r = config.ball_radius;
        let friction = config.collider_friction();
        let balls: Vec<RigidBodyHandle> = positions
            .iter()
            .zip(classes)
            .map(|(p, &class)| {
                let class = usize::from(class);
                let mass = config.masses[class];
                let (handle, _) = world.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(Vector::new(p[0], p[1]))
                        .additional_mass_properties(MassProperties::new(
                            Vector::ZERO,
                            mass,
                            0.4 * mass * r * r,
                        ))
                        .can_sleep(false),
                    ColliderBuilder::ball(r)
                        .density(0.0)
                        .friction(friction)
                        .friction_combine_rule(CoefficientCombineRule::Multiply)
                        .restitution(config.restitutions[class])
                        .restitution_combine_rule(CoefficientCombineRule::Multiply),
                );
                handle
            })
            .collect();
        insert_walls(
            &mut world,
            wall_boxes(config.wall_bound, config.wall_half_thickness),
            config.wall_friction,
            config.wall_restitution,
        );
        // Every ball pair (i, j), i < j, in lexicographic order; walls are not watched
        // (EbOR counts ball–ball contacts only, reference §5).
        let pairs = body_pairs(&world, &balls);
        let contacts = ContactCounter::new(&world, pairs, config.contact_tolerance);
        BallWorld {
            world,
            balls,
            contacts,
            radius: r,
            v_max: config.v_max,
            substeps: config.substeps,
            overlap_tolerance: config.overlap_tolerance,
            limit: config.position_scale(),
            max_overlap_substeps: config.max_overlap_substeps,
            positions: positions.to_vec(),
        }
    }

    /// Number of balls.
    pub fn num_balls(&self) -> usize {
        self.balls.len()
    }

    /// Ball centres, in metres.
    pub fn positions(&self) -> &[[f32; 2]] {
        &self.positions
    }

    /// The rapier world, for inspection.
    pub fn physics(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The rapier body of each ball, in ball order.
    pub fn ball_handles(&self) -> &[RigidBodyHandle] {
        &self.balls
    }

    /// Ball linear velocities, in m/s.
    pub fn velocities(&self) -> Vec<[f32; 2]> {
        self.balls
            .iter()
            .map(|&b| {
                let v = self.world.bodies[b].linvel();
                [v.x, v.y]
            })
            .collect()
    }

    /// Sets every ball's velocity from the joint command `velocities` (`2N` values, m/s,
    /// scaled by [`joint_scale`]), runs the sub-steps of one environment step, and returns
    /// the number of ball pairs that touched in any sub-step (walls not counted).
    ///
    /// The velocity is set once per step, as PyBullet's `resetBaseVelocity` in EbOR;
    /// collisions change it during the sub-steps, and spins are kept. Panics unless
    /// `velocities` holds 2 values per ball (callers check actions once per batch).
    pub fn step(&mut self, velocities: &[f32]) -> u32 {
        assert_eq!(velocities.len(), 2 * self.balls.len(), "2 values per ball");
        let scale = joint_scale(velocities, self.v_max);
        for (&b, v) in self.balls.iter().zip(velocities.chunks_exact(2)) {
            self.world.bodies[b].set_linvel(Vector::new(v[0] * scale, v[1] * scale), true);
        }
        self.contacts.begin_step();
        for _ in 0..self.substeps {
            self.substep();
            self.contacts.record(&self.world);
        }
        self.contacts.count()
    }

    /// Contact events of the last [`step`](Self::step): ball pairs that touched during it
    /// and not during the step before.
    pub fn contact_events(&self) -> u32 {
        self.contacts.events()
    }

    /// Whether each ball pair `(i, j)`, `i < j` in lexicographic order, touched during the
    /// last [`step`](Self::step).
    pub fn touched_pairs(&self) -> &[bool] {
        self.contacts.touched()
    }

    /// Stops every ball (linear and angular velocity zero).
    pub fn zero_velocities(&mut self) {
        for &b in &self.balls {
            let body = &mut self.world.bodies[b];
            body.set_linvel(Vector::ZERO, true);
            body.set_angvel(0.0, true);
        }
    }

    /// Separates overlapping balls by simulation (EbOR's procedure): stop every ball, run
    /// sub-steps of this world until no pair overlaps deeper than `overlap_tolerance`
    /// (rapier's contact solver pushes them apart, the walls hold them in), then stop every
    /// ball again. Returns the number of sub-steps run (0 when nothing overlapped).
    /// Deterministic: the same scene settles to the same positions.
    ///
    /// Where we depart from EbOR, and why:
    /// - every ball is stopped after each sub-step, so the push-out creates no momentum
    ///   (what Bullet's split-impulse penetration recovery is for). Without it, push-out
    ///   speeds became real velocities that restitution 0.99 turned into bounces, and light
    ///   balls kept flying along the walls for up to 1500 sub-steps; restitution and
    ///   friction therefore play no part in overlap removal;
    /// - besides EbOR's ball–ball criterion, no ball may be pressed more than the tolerance
    ///   into a wall (crowded balls push each other into walls), so that every settled
    ///   position is within `±position_scale` and encodes without clamping;
    /// - EbOR checks for contacts every 20 steps; we check after every sub-step, which stops
    ///   as soon as the balls are apart.
    ///
    /// After `max_overlap_substeps` sub-steps (EbOR's 10 000, which it only warns about) it
    /// gives up with [`SimError::SamplingFailed`], naming the closest pair.
    pub fn remove_overlaps(&mut self) -> SimResult<usize> {
        self.zero_velocities();
        let result = self.separate();
        self.zero_velocities();
        result
    }

    fn separate(&mut self) -> SimResult<usize> {
        let mut substeps = 0;
        let (r, limit, tol) = (self.radius, self.limit, self.overlap_tolerance);
        while has_overlap(&self.positions, r, limit, tol) {
            if substeps >= self.max_overlap_substeps {
                let what = match closest_pair(&self.positions, r) {
                    Some((gap, i, j)) if gap < -tol => {
                        format!("balls {i} and {j} overlapping by {:.6} m", -gap)
                    }
                    _ => "a ball pressed into a wall".to_string(),
                };
                return Err(SimError::SamplingFailed(format!(
                    "overlap removal left {what} after {} sub-steps",
                    self.max_overlap_substeps
                )));
            }
            self.substep();
            self.zero_velocities();
            substeps += 1;
        }
        Ok(substeps)
    }

    fn substep(&mut self) {
        self.world.step();
        for (&b, p) in self.balls.iter().zip(&mut self.positions) {
            let t = self.world.bodies[b].translation();
            *p = [t.x, t.y];
        }
    }
}

/// The joint scale `min(1, v_max / (max_k |a_k| + 1e-7))` applied to the whole command
/// (EbOR): the largest velocity component becomes at most `v_max`, directions and the
/// ratios between balls are kept.
pub fn joint_scale(velocities: &[f32], v_max: f32) -> f32 {
    let largest = velocities.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    (v_max / (largest + 1e-7)).min(1.0)
}

/// `positions` with overlaps removed by simulation ([`BallWorld::remove_overlaps`]); when
/// no pair overlaps they are returned unchanged without building a world (the simulation
/// would run no sub-step).
pub fn settle(
    config: &BallConfig,
    positions: Vec<[f32; 2]>,
    classes: &[u8],
) -> SimResult<Vec<[f32; 2]>> {
    let limit = config.position_scale();
    if !has_overlap(
        &positions,
        config.ball_radius,
        limit,
        config.overlap_tolerance,
    ) {
        return Ok(positions);
    }
    let mut world = BallWorld::new(config, &positions, classes);
    world.remove_overlaps()?;
    Ok(world.positions)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> BallConfig {
        BallConfig::default()
    }

    #[test]
    fn a_free_ball_moves_exactly_v_dt_per_step() {
        let c = cfg();
        let mut world = BallWorld::new(&c, &[[0.0, 0.0], [0.2, 0.2]], &[0, 1]);
        for k in 1..=5 {
            assert_eq!(world.step(&[0.1, -0.05, 0.0, 0.0]), 0);
            let p = world.positions()[0];
            assert!((p[0] - 0.1 * c.dt * k as f32).abs() < 1e-6, "{p:?}");
            assert!((p[1] + 0.05 * c.dt * k as f32).abs() < 1e-6, "{p:?}");
            assert_eq!(world.positions()[1], [0.2, 0.2], "a ball at rest stays");
        }
    }

    #[test]
    fn the_joint_command_is_scaled_by_its_largest_component() {
        assert!((joint_scale(&[0.6, 0.1, -0.2, 0.0], 0.3) - 0.5).abs() < 1e-6);
        assert!((joint_scale(&[0.1, -0.9], 0.3) - 1.0 / 3.0).abs() < 1e-6);
        // EbOR's `+ 1e-7` keeps the scale a hair below 1 at exactly v_max.
        assert!((joint_scale(&[0.1, -0.3, 0.0, 0.0], 0.3) - 1.0).abs() < 1e-6);
        assert_eq!(joint_scale(&[0.1, -0.2], 0.3), 1.0);
        assert_eq!(joint_scale(&[0.0; 4], 0.3), 1.0);
        let c = cfg();
        let mut world = BallWorld::new(&c, &[[0.0, 0.0], [0.2, 0.2]], &[0, 0]);
        world.step(&[0.6, 0.3, -1.2, 0.0]);
        let (a, b) = (world.positions()[0], world.positions()[1]);
        // Scale 0.3 / 1.2 = 1/4 for every ball: directions and ratios kept.
        assert!((a[0] - 0.15 * c.dt).abs() < 1e-6 && (a[1] - 0.075 * c.dt).abs() < 1e-6);
        assert!((b[0] - (0.2 - 0.3 * c.dt)).abs() < 1e-6, "{b:?}");
    }

    #[test]
    fn a_wall_stops_a_ball_and_is_not_counted() {
        let c = cfg();
        let limit = c.position_scale();
        // A red ball (restitution 0.1) stops at the wall; a green one (0.99) bounces back
        // within each step, until the next command drives it in again.
        for (class, slack) in [(0, 1e-3), (1, c.v_max * c.dt)] {
            let mut world = BallWorld::new(&c, &[[0.2, 0.0], [-0.2, 0.0]], &[class, class]);
            let mut xs = Vec::new();
            for _ in 0..40 {
                assert_eq!(
                    world.step(&[c.v_max, 0.0, 0.0, 0.0]),
                    0,
                    "walls not counted"
                );
                xs.push(world.positions()[0][0]);
            }
            let reached = xs.iter().position(|&x| x > limit - slack).unwrap();
            for &x in &xs[reached..] {
                assert!(
                    x <= limit + 1e-4 && x > limit - slack,
                    "class {class}: {xs:?}"
                );
            }
        }
    }

    #[test]
    fn two_balls_pushed_together_count_one_pair_per_step() {
        let c = cfg();
        let mut world = BallWorld::new(&c, &[[-0.1, 0.0], [0.1, 0.0], [0.0, 0.2]], &[0, 0, 1]);
        let push = [c.v_max, 0.0, -c.v_max, 0.0, 0.0, 0.0];
        let mut counts = Vec::new();
        let mut deepest = 0.0f32;
        for _ in 0..40 {
            counts.push(world.step(&push));
            let (gap, _, _) = closest_pair(world.positions(), c.ball_radius).unwrap();
            deepest = deepest.min(gap);
        }
        // They meet after (0.2 − 0.05) / 0.6 = 0.25 s = 12.5 steps, then stay pressed.
        let first = counts.iter().position(|&n| n > 0).unwrap();
        assert!((11..=13).contains(&first), "{counts:?}");
        assert!(counts[first..].iter().all(|&n| n == 1), "{counts:?}");
        assert_eq!(world.touched_pairs(), &[true, false, false]);
        let (a, b) = (world.positions()[0][0], world.positions()[1][0]);
        assert!((b - a - 2.0 * c.ball_radius).abs() < c.scene_overlap_tolerance);
        assert!(deepest > -c.scene_overlap_tolerance, "{deepest}");
    }

    #[test]
    fn a_heavy_ball_pushes_a_light_one_but_not_the_reverse() {
        let c = cfg();
        // Red (10 kg) driven into a resting green (0.1 kg), and the reverse.
        let drive = |classes: [u8; 2]| {
            let mut world = BallWorld::new(&c, &[[-0.1, 0.0], [0.0, 0.0]], &classes);
            for _ in 0..30 {
                world.step(&[c.v_max, 0.0, 0.0, 0.0]);
            }
            (world.positions()[0][0] + 0.1, world.positions()[1][0])
        };
        let (red_moved, green_moved) = drive([0, 1]);
        let (green_driver_moved, red_moved_by_green) = drive([1, 0]);
        assert!(
            green_moved > 0.05,
            "the light ball is pushed: {green_moved}"
        );
        assert!(red_moved > 0.1, "the heavy ball hardly slows: {red_moved}");
        assert!(red_moved_by_green < 0.01, "{red_moved_by_green}");
        assert!(green_driver_moved < 0.06, "{green_driver_moved}");
    }

    #[test]
    fn overlap_removal_separates_and_stops_the_balls() {
        let c = cfg();
        let positions = vec![
            [0.0, 0.0],
            [0.01, 0.0],
            [0.0, 0.03],
            [0.275, 0.275],
            [0.275, 0.275],
        ];
        let classes = vec![0, 1, 2, 1, 2];
        let run = || {
            let mut world = BallWorld::new(&c, &positions, &classes);
            let substeps = world.remove_overlaps().unwrap();
            (substeps, world.positions().to_vec(), world.velocities())
        };
        let (substeps, settled, velocities) = run();
        assert!(substeps > 0);
        let (gap, _, _) = closest_pair(&settled, c.ball_radius).unwrap();
        assert!(gap >= -c.overlap_tolerance, "{gap}");
        assert!(velocities.iter().all(|v| *v == [0.0, 0.0]));
        assert!(
            settled
                .iter()
                .flatten()
                .all(|x| x.abs() <= c.position_scale() + 1e-4)
        );
        assert_eq!(run().1, settled, "deterministic");
        assert_eq!(settle(&c, positions.clone(), &classes).unwrap(), settled);
        // Nothing overlaps: nothing moves, no world is needed.
        let apart = vec![[0.0, 0.0], [0.05, 0.0]];
        assert_eq!(settle(&c, apart.clone(), &[0, 0]).unwrap(), apart);
    }

    #[test]
    fn overlap_removal_gives_up_with_an_error() {
        let c = BallConfig {
            max_overlap_substeps: 1,
            ..cfg()
        };
        let mut world = BallWorld::new(&c, &[[0.0, 0.0], [0.0, 0.0], [0.001, 0.0]], &[0, 0, 0]);
        let err = world.remove_overlaps().unwrap_err().to_string();
        assert!(err.contains("after 1 sub-steps"), "{err}");
    }
}

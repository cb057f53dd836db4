//! The constants of Ball Rearrangement, each with its source.
//!
//! *A.2* marks the DualGF paper (App. A.2); *EbOR* the authors' public environment
//! (`shared/notes/reference-environments.md` §1, which also lists where the two disagree,
//! §9); *ours* our choice where both are silent, with the reason beside it.

use super::BallTask;
use crate::error::{check_at_least_one, check_non_negative, check_positive};
use crate::{SimError, SimResult};

/// Number of ball classes (red, green, blue). A.2: three. [`BallConfig::num_classes`]
/// defaults to it and must equal it: the per-class arrays ([`BallConfig::masses`],
/// [`CLUSTER_ASSIGNMENTS`], the metrics' tables) have this many entries.
pub const NUM_CLASSES: usize = 3;

/// Radius, in metres, of the circle that carries the three cluster centres of Eq. 15.
/// EbOR: 0.18. [`BallConfig::cluster_radius`] defaults to it (rounded to `f32`); it is
/// kept in `f64` for the metrics, which evaluate Eq. 15 in `f64` as the reference code
/// (numpy) does: widening the `f32` field would move it by 6·10⁻⁹ m.
pub const CLUSTER_RADIUS: f64 = 0.18;

/// Standard deviation, in metres per coordinate, of a ball about its cluster centre. EbOR:
/// 0.05 (the paper's "N(C, 0.05 I)" read as a std, §9). [`BallConfig::cluster_std`]
/// defaults to it (rounded to `f32`); `f64` for the metrics, as [`CLUSTER_RADIUS`].
pub const CLUSTER_STD: f64 = 0.05;

/// The six modes of Eq. 15: every assignment of the three classes to the cluster centres
/// at angles 0°, 120° and 240°. `CLUSTER_ASSIGNMENTS[k][class]` is the index of the centre
/// (at angle `index · 120°`) that the class occupies in mode `k`; the order is EbOR's.
/// Used by the Clustering target sampler and by the Clustering pseudo-likelihood.
pub const CLUSTER_ASSIGNMENTS: [[usize; NUM_CLASSES]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// Physical and task constants of the ball rearrangement tasks.
#[derive(Debug, Clone, PartialEq)]
pub struct BallConfig {
    /// The walls stand at `x, y = ±wall_bound`, in metres. EbOR `WALL_BOUND = 0.3`: the
    /// paper's "0.3 m × 0.3 m" area is this half-extent (the arena is 0.6 m wide).
    pub wall_bound: f32,
    /// Half-thickness of the four fixed wall boxes outside the arena, in metres (ours; far
    /// above the ≈ 2 mm a ball moves in a sub-step, so nothing tunnels through a wall).
    pub wall_half_thickness: f32,
    /// Ball radius, in metres. A.2 and EbOR: 0.025 m.
    pub ball_radius: f32,
    /// Number of ball classes (red, green, blue): [`NUM_CLASSES`].
    pub num_classes: usize,
    /// Balls per class in the tasks' states. A.2: 7, so 21 balls.
    pub balls_per_class: usize,
    /// Balls per class in support examples. A.2: "from 3 × 7 to 3 × 10".
    pub support_balls_per_class: usize,
    /// Sweeps of hard-disc Monte Carlo after overlap removal that make support examples
    /// uniform over the collision-free scenes (ours; [`super::mixing`]: the pair density at
    /// contact reaches the hard-disc value within about 50).
    pub support_mixing_sweeps: usize,
    /// Largest number of balls a scene may hold (ours: a bound on the O(n²) pair checks
    /// and watched pairs, well above the 30 of support examples).
    pub max_balls: usize,
    /// Mass per class, in kg. A.2 and EbOR URDFs: red 10, green and blue 0.1.
    pub masses: [f32; NUM_CLASSES],
    /// Restitution per class. A.2 and EbOR URDFs: red 0.1, green and blue 0.99. Bullet
    /// multiplies the two bodies' restitutions; so do we (`CoefficientCombineRule::Multiply`).
    pub restitutions: [f32; NUM_CLASSES],
    /// Friction coefficient of every ball. A.2 and EbOR URDFs: 100.
    pub ball_friction: f32,
    /// Bullet multiplies the friction coefficients of two bodies and clamps the product to
    /// this value (`MAX_FRICTION = 10` in `btManifoldResult::calculateCombinedFriction`),
    /// so two EbOR balls rub with a coefficient of 10, not 10 000. We reproduce that: each
    /// ball collider gets `√min(ball_friction², cap)` with the `Multiply` rule.
    pub combined_friction_cap: f32,
    /// Friction of the walls. EbOR `plane_transparent.urdf`: 0 (A.2: "absolutely smooth").
    /// There is no floor in the 2D world: EbOR's floor has friction 0, which Bullet
    /// multiplies with the balls' to 0, so it exerts no force in the plane.
    pub wall_friction: f32,
    /// Restitution of the walls. EbOR `plane_transparent.urdf`: 1 (so a ball keeps its own
    /// restitution against a wall, the product rule).
    pub wall_restitution: f32,
    /// Duration of one environment step, in seconds. EbOR: 4 PyBullet steps of 1/200 s.
    pub dt: f32,
    /// Physics sub-steps per environment step; contacts are counted after each. EbOR: 4.
    pub substeps: usize,
    /// rapier's `num_solver_iterations` per sub-step (ours: 8; rapier's default 4 left chains
    /// of a heavy ball, a light one and a wall overlapping by up to 2.3 mm, see
    /// `contact_frequency`).
    pub solver_iterations: usize,
    /// Speed limit `v_max`, m/s. EbOR `max_action = 0.3`. It bounds the largest velocity
    /// component of the joint action: the whole `2N`-vector is scaled by
    /// `min(1, v_max / (max|a| + 1e-7))` (EbOR's joint ∞-norm scale), so directions and
    /// the balls' relative speeds are kept.
    pub v_max: f32,
    /// Episode length of Circling and Clustering. A.2 and EbOR: 100.
    pub horizon: usize,
    /// Episode length of Circling + Clustering. A.2 and EbOR: 300.
    pub horizon_circling_clustering: usize,
    /// Circling target examples keep this fraction of the wall bound free around the
    /// circle: the usable bound is `wall_bound·(1 − margin)`. EbOR (2023) `center_margin`:
    /// 0.1, so 0.27 m.
    pub circle_margin: f32,
    /// Radius of the circle the three cluster centres lie on, in metres: [`CLUSTER_RADIUS`].
    pub cluster_radius: f32,
    /// Standard deviation of each ball around its cluster centre, per coordinate, in
    /// metres: [`CLUSTER_STD`].
    pub cluster_std: f32,
    /// Two balls *touch* (a collision of §5.2) when their gap after a sub-step is at most
    /// this, in metres (ours: 0.5 mm). It is Bullet's contact-breaking threshold for these
    /// balls (`gContactBreakingThreshold` 0.02 × the 0.025 m radius), within which
    /// PyBullet's `getContactPoints` reports a pair; balls resting or pressed against each
    /// other sit at a gap of about 0 (stiff contacts), so that contact counts.
    pub contact_tolerance: f32,
    /// Overlap removal stops once every ball pair has a gap of at least `−overlap_tolerance`
    /// metres and no ball is further than that into a wall (ours: 10 µm, 0.04 % of a
    /// radius; the solver's push-out converges to 0 geometrically, so a positive tolerance
    /// is needed to stop).
    pub overlap_tolerance: f32,
    /// Scenes given by a user are refused when two balls overlap deeper than this, in
    /// metres, or a ball reaches this far past a wall (ours: 1 mm, 4 % of a radius). Looser
    /// than `overlap_tolerance` because balls pushed into each other sink in slightly (at
    /// most 0.5 mm in our test episodes), and scenes read back from a running environment
    /// must be accepted.
    pub scene_overlap_tolerance: f32,
    /// rapier's `length_unit` (ours: the ball radius, 0.025 m), which scales its remaining
    /// internal tolerances (slop `0.005·length_unit`, contact-recycling and sleep
    /// thresholds) to centimetre balls; the prediction distance and corrective velocity are
    /// set in metres above.
    pub length_unit: f32,
    /// Natural frequency (Hz) of rapier's soft contacts (ours: 1000). With rapier's
    /// default (30 Hz, damping ratio 10), heavy red balls driven into a crowd sank up to
    /// 4.6 cm into light ones and balls were pressed 6 mm into walls; at 1000 Hz and damping
    /// ratio 1 the error reduction is ≈ 0.8 per solver iteration, a nearly rigid contact
    /// as in Bullet. With `solver_iterations` 8 and `prediction_distance` 5 mm the deepest
    /// overlap over 100 test episodes (random commands, or every ball driven to the centre)
    /// was 0.5 mm and the deepest wall penetration 0.16 mm (it was 4.9 cm and 6 mm).
    pub contact_frequency: f32,
    /// Damping ratio of rapier's soft contacts (ours: 1; see `contact_frequency`).
    pub contact_damping: f32,
    /// Largest speed (m/s) at which rapier pushes penetrating bodies apart (ours: 2, at most
    /// 1 cm per sub-step, 0.4 radius, so overlap removal pushes no ball past another;
    /// rapier's default `3·length_unit` = 0.075 m/s made overlap removal take hundreds of
    /// sub-steps).
    pub max_corrective_velocity: f32,
    /// Distance (m) within which rapier creates predictive contacts (ours: 5 mm). Two balls
    /// approach by up to ≈ 4–6 mm per 5 ms sub-step (0.3 m/s per component each, more after a
    /// bounce off a heavy ball); rapier's default `0.02·length_unit` = 0.5 mm let them
    /// meet unseen and overlap by several mm before the solver saw the contact.
    pub prediction_distance: f32,
    /// Overlap removal gives up with an error after this many sub-steps. EbOR: 10 000 (it
    /// only warns).
    pub max_overlap_substeps: usize,
}

impl Default for BallConfig {
    fn default() -> Self {
        BallConfig {
            wall_bound: 0.3,
            wall_half_thickness: 0.05,
            ball_radius: 0.025,
            num_classes: NUM_CLASSES,
            balls_per_class: 7,
            support_balls_per_class: 10,
            support_mixing_sweeps: 50,
            max_balls: 64,
            masses: [10.0, 0.1, 0.1],
            restitutions: [0.1, 0.99, 0.99],
            ball_friction: 100.0,
            combined_friction_cap: 10.0,
            wall_friction: 0.0,
            wall_restitution: 1.0,
            dt: 0.02,
            substeps: 4,
            solver_iterations: 8,
            v_max: 0.3,
            horizon: 100,
            horizon_circling_clustering: 300,
            circle_margin: 0.1,
            cluster_radius: CLUSTER_RADIUS as f32,
            cluster_std: CLUSTER_STD as f32,
            contact_tolerance: 5e-4,
            overlap_tolerance: 1e-5,
            scene_overlap_tolerance: 1e-3,
            length_unit: 0.025,
            contact_frequency: 1000.0,
            contact_damping: 1.0,
            max_corrective_velocity: 2.0,
            prediction_distance: 5e-3,
            max_overlap_substeps: 10_000,
        }
    }
}

impl BallConfig {
    /// Metres per normalised unit of position: `wall_bound − ball_radius` (0.275 m), the
    /// largest coordinate of a ball centre, so that positions fill `[-1, 1]` (EbOR).
    pub fn position_scale(&self) -> f32 {
        self.wall_bound - self.ball_radius
    }

    /// Number of balls in the tasks' states (21).
    pub fn num_balls(&self) -> usize {
        self.num_classes * self.balls_per_class
    }

    /// Number of balls in support examples (30).
    pub fn num_support_balls(&self) -> usize {
        self.num_classes * self.support_balls_per_class
    }

    /// Episode length of `task`.
    pub fn horizon(&self, task: BallTask) -> usize {
        match task {
            BallTask::CirclingClustering => self.horizon_circling_clustering,
            BallTask::Circling | BallTask::Clustering => self.horizon,
        }
    }

    /// Friction coefficient given to each ball collider, so that the product of two
    /// (rapier's `Multiply` rule) is Bullet's clamped product
    /// `min(ball_friction², combined_friction_cap)`.
    pub fn collider_friction(&self) -> f32 {
        (self.ball_friction * self.ball_friction)
            .min(self.combined_friction_cap)
            .sqrt()
    }

    /// The planner's step `ε = v_max·Δt`, in normalised units (Eq. 12).
    pub fn step_epsilon(&self) -> f32 {
        self.v_max * self.dt / self.position_scale()
    }

    /// The class of ball `i` of `n` (class-major order, as EbOR: `i / (n / classes)`).
    pub fn class_of(&self, i: usize, n: usize) -> u8 {
        let per_class = (n / self.num_classes).max(1);
        (i / per_class).min(self.num_classes - 1) as u8
    }

    /// The classes of `n` balls in class-major order.
    pub fn classes(&self, n: usize) -> Vec<u8> {
        (0..n).map(|i| self.class_of(i, n)).collect()
    }

    /// Every constant as `(name, value)`, for metadata stored with examples and fields.
    pub fn entries(&self, task: BallTask) -> Vec<(&'static str, f64)> {
        vec![
            ("wall_bound", self.wall_bound.into()),
            ("wall_half_thickness", self.wall_half_thickness.into()),
            ("ball_radius", self.ball_radius.into()),
            ("num_classes", self.num_classes as f64),
            ("balls_per_class", self.balls_per_class as f64),
            (
                "support_balls_per_class",
                self.support_balls_per_class as f64,
            ),
            ("max_balls", self.max_balls as f64),
            ("mass_red", self.masses[0].into()),
            ("mass_green", self.masses[1].into()),
            ("mass_blue", self.masses[2].into()),
            ("restitution_red", self.restitutions[0].into()),
            ("restitution_green", self.restitutions[1].into()),
            ("restitution_blue", self.restitutions[2].into()),
            ("ball_friction", self.ball_friction.into()),
            ("combined_friction_cap", self.combined_friction_cap.into()),
            ("wall_friction", self.wall_friction.into()),
            ("wall_restitution", self.wall_restitution.into()),
            ("dt", self.dt.into()),
            ("substeps", self.substeps as f64),
            ("solver_iterations", self.solver_iterations as f64),
            ("v_max", self.v_max.into()),
            ("horizon", self.horizon(task) as f64),
            ("circle_margin", self.circle_margin.into()),
            ("cluster_radius", self.cluster_radius.into()),
            ("cluster_std", self.cluster_std.into()),
            ("contact_tolerance", self.contact_tolerance.into()),
            ("overlap_tolerance", self.overlap_tolerance.into()),
            (
                "scene_overlap_tolerance",
                self.scene_overlap_tolerance.into(),
            ),
            ("length_unit", self.length_unit.into()),
            ("contact_frequency", self.contact_frequency.into()),
            ("contact_damping", self.contact_damping.into()),
            (
                "max_corrective_velocity",
                self.max_corrective_velocity.into(),
            ),
            ("prediction_distance", self.prediction_distance.into()),
            ("max_overlap_substeps", self.max_overlap_substeps as f64),
            ("num_balls", self.num_balls() as f64),
            ("num_support_balls", self.num_support_balls() as f64),
            ("position_scale", self.position_scale().into()),
            ("step_epsilon", self.step_epsilon().into()),
        ]
    }

    /// Checks that the constants describe a world that can be built.
    pub fn validate(&self) -> SimResult<()> {
        check_positive(&[
            ("wall_bound", self.wall_bound),
            ("wall_half_thickness", self.wall_half_thickness),
            ("ball_radius", self.ball_radius),
            ("mass_red", self.masses[0]),
            ("mass_green", self.masses[1]),
            ("mass_blue", self.masses[2]),
            ("dt", self.dt),
            ("v_max", self.v_max),
            ("cluster_std", self.cluster_std),
            ("length_unit", self.length_unit),
            ("contact_frequency", self.contact_frequency),
            ("max_corrective_velocity", self.max_corrective_velocity),
            ("prediction_distance", self.prediction_distance),
        ])?;
        check_non_negative(&[
            ("restitution_red", self.restitutions[0]),
            ("restitution_green", self.restitutions[1]),
            ("restitution_blue", self.restitutions[2]),
            ("ball_friction", self.ball_friction),
            ("combined_friction_cap", self.combined_friction_cap),
            ("wall_friction", self.wall_friction),
            ("wall_restitution", self.wall_restitution),
            ("cluster_radius", self.cluster_radius),
            ("contact_tolerance", self.contact_tolerance),
            ("overlap_tolerance", self.overlap_tolerance),
            ("scene_overlap_tolerance", self.scene_overlap_tolerance),
            ("contact_damping", self.contact_damping),
        ])?;
        if !(0.0..1.0).contains(&self.circle_margin) {
            return Err(SimError::out_of_range(
                "circle_margin",
                "in [0, 1)",
                self.circle_margin,
            ));
        }
        if self.ball_radius >= self.wall_bound {
            return Err(SimError::out_of_range(
                "ball_radius",
                "smaller than wall_bound",
                self.ball_radius,
            ));
        }
        if self.num_classes != NUM_CLASSES {
            return Err(SimError::out_of_range(
                "num_classes",
                "3 (red, green, blue)",
                self.num_classes,
            ));
        }
        check_at_least_one(&[
            ("balls_per_class", self.balls_per_class),
            ("support_balls_per_class", self.support_balls_per_class),
            ("substeps", self.substeps),
            ("solver_iterations", self.solver_iterations),
            ("horizon", self.horizon),
            (
                "horizon_circling_clustering",
                self.horizon_circling_clustering,
            ),
            ("max_overlap_substeps", self.max_overlap_substeps),
        ])?;
        let most = self.num_balls().max(self.num_support_balls());
        if self.max_balls < most {
            return Err(SimError::out_of_range(
                "max_balls",
                &format!("at least the {most} balls of the tasks and support examples"),
                self.max_balls,
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_derived_values_match_the_reference() {
        let c = BallConfig::default();
        c.validate().unwrap();
        assert!((c.position_scale() - 0.275).abs() < 1e-7);
        // The f64 constants round to the f32 literals EbOR's values give.
        assert_eq!((c.cluster_radius, c.cluster_std), (0.18, 0.05));
        assert_eq!((c.num_balls(), c.num_support_balls()), (21, 30));
        assert!((c.collider_friction().powi(2) - 10.0).abs() < 1e-4);
        assert_eq!(c.horizon(BallTask::Clustering), 100);
        assert_eq!(c.horizon(BallTask::CirclingClustering), 300);
        assert_eq!(c.class_of(6, 21), 0);
        assert_eq!(c.class_of(7, 21), 1);
        assert_eq!(c.class_of(29, 30), 2);
        let bad = BallConfig {
            ball_radius: 0.4,
            ..BallConfig::default()
        };
        assert!(bad.validate().is_err());
        let bad = BallConfig {
            max_balls: 10,
            ..BallConfig::default()
        };
        assert!(bad.validate().is_err());
    }
}

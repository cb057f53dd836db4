//! Exact collision checks of the disc agent against box obstacles and walls (parry).

use crate::parry::math::{Pose, Vector};
use crate::parry::query::{self, PointQuery};
use crate::parry::shape::{Capsule, Cuboid};

use super::{BoxObstacle, NavigationConfig};
use crate::arena::wall_boxes;
use crate::{SimError, SimResult};
use rayon::prelude::*;

/// Slack of the point-distance bound in [`CollisionChecker::is_segment_free`], in metres
/// (ours): 1 µm, far above float32 rounding of distances in a 0.2 m arena (~1e-8 m) and far
/// below anything the physics resolves.
const BOUND_MARGIN: f32 = 1e-6;

/// The static geometry of one scene, for point and swept-disc queries.
///
/// Obstacles come first (indices `0..n`), then the four walls, so that a contact mask names
/// which body the agent touched.
#[derive(Debug, Clone)]
pub struct CollisionChecker {
    shapes: Vec<(Pose, Cuboid)>,
    num_obstacles: usize,
    agent_radius: f32,
    tolerance: f32,
}

impl CollisionChecker {
    /// The checker for these obstacles inside the configured arena.
    pub fn new(config: &NavigationConfig, obstacles: &[BoxObstacle]) -> Self {
        let mut shapes: Vec<(Pose, Cuboid)> = obstacles
            .iter()
            .map(|o| {
                let pose = Pose::new(Vector::new(o.center[0], o.center[1]), o.yaw);
                (pose, Cuboid::new(Vector::splat(o.side / 2.0)))
            })
            .collect();
        let walls = wall_boxes(config.arena_half_extent, config.wall_half_thickness);
        shapes.extend(walls.into_iter().map(|(center, half)| {
            (
                Pose::from_translation(Vector::new(center[0], center[1])),
                Cuboid::new(Vector::new(half[0], half[1])),
            )
        }));
        CollisionChecker {
            shapes,
            num_obstacles: obstacles.len(),
            agent_radius: config.agent_radius,
            tolerance: config.contact_tolerance,
        }
    }

    /// Number of bodies checked (obstacles, then four walls).
    pub fn num_bodies(&self) -> usize {
        self.shapes.len()
    }

    /// Number of obstacles (the first bodies).
    pub fn num_obstacles(&self) -> usize {
        self.num_obstacles
    }

    /// Gap between the agent disc at `p` and the nearest body, in metres; negative when the
    /// disc overlaps a body (by at least the returned depth).
    pub fn clearance(&self, p: [f32; 2]) -> f32 {
        let point = Vector::new(p[0], p[1]);
        self.shapes
            .iter()
            .map(|(pose, cuboid)| cuboid.distance_to_point(pose, point, true))
            .fold(f32::INFINITY, f32::min)
            - self.agent_radius
    }

    /// Bit `i` is set when the agent disc at `p` touches body `i` (gap ≤ tolerance); only
    /// the first 64 bodies are reported.
    pub fn contact_mask(&self, p: [f32; 2]) -> u64 {
        let point = Vector::new(p[0], p[1]);
        let limit = self.agent_radius + self.tolerance;
        self.shapes
            .iter()
            .take(64)
            .enumerate()
            .filter(|(_, (pose, cuboid))| cuboid.distance_to_point(pose, point, true) <= limit)
            .fold(0, |mask, (i, _)| mask | (1 << i))
    }

    /// Whether the agent disc at `p` touches no body.
    pub fn is_free(&self, p: [f32; 2]) -> bool {
        self.clearance(p) > self.tolerance
    }

    /// Whether the disc swept along the segment `a → b` (a capsule) touches no body.
    ///
    /// Every point of the segment lies within `|b − a|` of `a`, so a disc at `a` that clears
    /// every body by more than that (plus the tolerance) sweeps free: a few point distances
    /// settle most steps in free space before the capsule queries (GJK, about ten times the
    /// cost). The bound keeps a margin of [`BOUND_MARGIN`] so that it never answers where
    /// the capsule query, with its own rounding, would answer otherwise.
    pub fn is_segment_free(&self, a: [f32; 2], b: [f32; 2]) -> bool {
        let reach = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        self.clearance(a) > reach + self.tolerance + BOUND_MARGIN || self.capsule_is_free(a, b)
    }

    /// The exact swept-disc test: the capsule `a → b` against every body (GJK).
    fn capsule_is_free(&self, a: [f32; 2], b: [f32; 2]) -> bool {
        let capsule = Capsule::new(
            Vector::new(a[0], a[1]),
            Vector::new(b[0], b[1]),
            self.agent_radius,
        );
        self.shapes.iter().all(|(pose, cuboid)| {
            query::distance(&Pose::IDENTITY, &capsule, pose, cuboid)
                .map(|d| d.distance > self.tolerance)
                .unwrap_or(false)
        })
    }

    /// Distance from the disc at `p` to each body (gap, metres), with the closest point on
    /// that body, for potential-field style planners.
    pub fn nearest_points(&self, p: [f32; 2]) -> impl Iterator<Item = (f32, [f32; 2])> + '_ {
        let point = Vector::new(p[0], p[1]);
        self.shapes.iter().map(move |(pose, cuboid)| {
            let proj = cuboid.project_point(pose, point, true);
            let gap = (proj.point - point).length() - self.agent_radius;
            (gap, [proj.point.x, proj.point.y])
        })
    }
}

/// Whether the agent disc at each point of `points` (`[x, y]` pairs, metres) touches none
/// of the boxes `boxes` (rows `[x, y, yaw, side]`) nor a wall.
pub fn collision_free(config: &NavigationConfig, boxes: &[f32], points: &[f32]) -> Vec<bool> {
    let boxes: Vec<BoxObstacle> = boxes
        .chunks_exact(4)
        .map(|o| BoxObstacle {
            center: [o[0], o[1]],
            yaw: o[2],
            side: o[3],
        })
        .collect();
    let checker = CollisionChecker::new(config, &boxes);
    points
        .chunks_exact(2)
        .map(|p| checker.is_free([p[0], p[1]]))
        .collect()
}

/// The clearance ([`CollisionChecker::clearance`], metres) of the agent in each state (rows
/// of the Navigation layout).
pub fn state_clearances(config: &NavigationConfig, states: &[f32]) -> SimResult<Vec<f32>> {
    let d = super::encoding::layout(config).dim();
    if !states.len().is_multiple_of(d) {
        return Err(SimError::InvalidScene(format!(
            "states hold {} values, not rows of {d}",
            states.len()
        )));
    }
    crate::error::check_finite("states", states)?;
    Ok(states
        .par_chunks_exact(d)
        .map(|row| {
            let scene = super::encoding::decode(config, row);
            CollisionChecker::new(config, &scene.obstacles).clearance(scene.agent)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> NavigationConfig {
        NavigationConfig::default()
    }

    /// A box rotated by 45°: its corner points along +x at `center + side/√2`.
    fn diamond() -> BoxObstacle {
        BoxObstacle {
            center: [0.0, 0.0],
            yaw: std::f32::consts::FRAC_PI_4,
            side: 0.04,
        }
    }

    #[test]
    fn the_point_distance_bound_never_changes_a_swept_disc_answer() {
        let cfg = config();
        let boxes = [
            diamond(),
            BoxObstacle {
                center: [0.05, -0.04],
                yaw: 0.3,
                side: 0.03,
            },
            BoxObstacle {
                center: [-0.06, 0.05],
                yaw: 1.1,
                side: 0.025,
            },
        ];
        let checker = CollisionChecker::new(&cfg, &boxes);
        let mut state = 11u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1 << 24) as f32 * 2.0 - 1.0
        };
        let (mut free, mut settled_by_bound) = (0, 0);
        for _ in 0..20_000 {
            let a = [next() * 0.095, next() * 0.095];
            let step = 0.012 * (next() + 1.0);
            let b = [a[0] + step * next(), a[1] + step * next()];
            let exact = checker.capsule_is_free(a, b);
            assert_eq!(checker.is_segment_free(a, b), exact, "{a:?} -> {b:?}");
            free += usize::from(exact);
            let reach = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            settled_by_bound +=
                usize::from(checker.clearance(a) > reach + cfg.contact_tolerance + BOUND_MARGIN);
        }
        // Both answers occur, and the bound settles most free segments.
        assert!(free > 2000 && free < 19_000, "{free}");
        assert!(settled_by_bound * 2 > free, "{settled_by_bound} of {free}");
    }

    #[test]
    fn disc_just_touching_and_just_clear_of_a_rotated_box() {
        let cfg = config();
        let checker = CollisionChecker::new(&cfg, &[diamond()]);
        let corner = 0.04 / std::f32::consts::SQRT_2;
        let touching = corner + cfg.agent_radius + 0.5 * cfg.contact_tolerance;
        let clear = corner + cfg.agent_radius + 2.0 * cfg.contact_tolerance;
        assert!(!checker.is_free([touching, 0.0]));
        assert_eq!(checker.contact_mask([touching, 0.0]), 0b1);
        assert!(checker.is_free([clear, 0.0]));
        assert_eq!(checker.contact_mask([clear, 0.0]), 0);
        let gap = checker.clearance([clear, 0.0]);
        assert!((gap - 2.0 * cfg.contact_tolerance).abs() < 1e-6, "{gap}");
        // Along the diagonal the rotated box reaches only side/2 (a face, not a corner).
        let face = 0.02 + cfg.agent_radius + 2.0 * cfg.contact_tolerance;
        let d = face / std::f32::consts::SQRT_2;
        assert!(checker.is_free([d + 1e-4, d + 1e-4]));
        assert!(!checker.is_free([d - 1e-3, d - 1e-3]));
    }

    #[test]
    fn disc_just_touching_and_just_clear_of_a_wall() {
        let cfg = config();
        let checker = CollisionChecker::new(&cfg, &[]);
        let limit = cfg.arena_half_extent - cfg.agent_radius;
        let touching = limit - 0.5 * cfg.contact_tolerance;
        let clear = limit - 2.0 * cfg.contact_tolerance;
        assert!(!checker.is_free([touching, 0.0]));
        // Body order: obstacles, then walls +x, -x, +y, -y.
        assert_eq!(checker.contact_mask([touching, 0.0]), 0b0001);
        assert_eq!(checker.contact_mask([0.0, -touching]), 0b1000);
        assert_eq!(checker.contact_mask([touching, touching]), 0b0101);
        assert!(checker.is_free([clear, 0.0]));
        assert!(checker.is_free([0.0, 0.0]));
        assert!(!checker.is_free([0.2, 0.0]), "outside the arena");
    }

    #[test]
    fn swept_disc_is_a_capsule() {
        let cfg = config();
        let checker = CollisionChecker::new(&cfg, &[diamond()]);
        let corner = 0.04 / std::f32::consts::SQRT_2;
        let y_clear = corner + cfg.agent_radius + 2.0 * cfg.contact_tolerance;
        // Passing above the corner, clear by 2 tolerances; both end points are free.
        assert!(checker.is_segment_free([-0.08, y_clear], [0.08, y_clear]));
        // Passing through the box: the end points are free, the segment is not.
        let y_hit = 0.01;
        assert!(checker.is_free([-0.08, y_hit]) && checker.is_free([0.08, y_hit]));
        assert!(!checker.is_segment_free([-0.08, y_hit], [0.08, y_hit]));
    }
}

//! The scene of one ball episode: where each ball is and which class it has.

use super::BallConfig;
use crate::error::check_finite;
use crate::{SimError, SimResult};

/// Ball positions (metres) and classes (0 red, 1 green, 2 blue), ball `i` in row `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct BallScene {
    /// Ball centres `[x, y]`, in metres.
    pub positions: Vec<[f32; 2]>,
    /// Ball classes, one per position, each `< 3`.
    pub classes: Vec<u8>,
}

impl BallScene {
    /// Checks a scene given by a user: `1..=max_balls` balls, one class each and every class
    /// below `num_classes`, every coordinate finite and the balls inside the walls
    /// (`|x|, |y| ≤ position_scale`), and no two balls overlapping, each up to
    /// `scene_overlap_tolerance`.
    ///
    /// Overlaps are refused, not resolved: overlap removal by simulation is applied only to
    /// sampled states (initial states and examples), so that a user's scene starts exactly
    /// as given.
    pub fn validate(&self, config: &BallConfig) -> SimResult<()> {
        let n = self.positions.len();
        if n == 0 || n > config.max_balls {
            return Err(SimError::InvalidScene(format!(
                "the scene has {n} balls; it must have 1 to {} balls",
                config.max_balls
            )));
        }
        if self.classes.len() != n {
            return Err(SimError::InvalidScene(format!(
                "the scene has {n} ball positions but {} classes",
                self.classes.len()
            )));
        }
        if let Some(i) = self
            .classes
            .iter()
            .position(|&c| usize::from(c) >= config.num_classes)
        {
            return Err(SimError::InvalidScene(format!(
                "ball {i} has class {}; classes must be 0 to {} (red, green, blue)",
                self.classes[i],
                config.num_classes - 1
            )));
        }
        let slack = config.scene_overlap_tolerance;
        let limit = config.position_scale();
        for (i, p) in self.positions.iter().enumerate() {
            check_finite(&format!("ball {i} position"), p)?;
            if p.iter().any(|c| c.abs() > limit + slack) {
                return Err(SimError::InvalidScene(format!(
                    "ball {i} at {p:?} m is outside the walls (|x|, |y| <= {limit} m for a \
                     ball of radius {} m inside walls at ±{} m)",
                    config.ball_radius, config.wall_bound
                )));
            }
        }
        if let Some((gap, i, j)) = closest_pair(&self.positions, config.ball_radius)
            && gap < -slack
        {
            return Err(SimError::InvalidScene(format!(
                "balls {i} at {:?} m and {j} at {:?} m overlap by {:.5} m (more than the \
                 tolerance {slack} m); overlaps are removed only from sampled states, so \
                 move the balls apart",
                self.positions[i], self.positions[j], -gap
            )));
        }
        Ok(())
    }

    /// Number of balls.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the scene holds no ball.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// The smallest gap between two balls of radius `radius` centred at `positions`, with the
/// pair `(gap, i, j)`, `i < j` (negative gap: they overlap); `None` for fewer than two.
pub fn closest_pair(positions: &[[f32; 2]], radius: f32) -> Option<(f32, usize, usize)> {
    let mut best: Option<(f32, usize, usize)> = None;
    let mut best_d2 = f32::INFINITY;
    for (i, a) in positions.iter().enumerate() {
        for (j, b) in positions.iter().enumerate().skip(i + 1) {
            let d2 = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
            if d2 < best_d2 {
                best_d2 = d2;
                best = Some((0.0, i, j));
            }
        }
    }
    best.map(|(_, i, j)| (best_d2.sqrt() - 2.0 * radius, i, j))
}

/// Whether some pair of balls of radius `radius` overlaps deeper than `tolerance`
/// (metres), or some ball reaches more than `tolerance` past a wall (a centre coordinate
/// beyond `±(limit + tolerance)`, `limit` the largest centre coordinate).
pub fn has_overlap(positions: &[[f32; 2]], radius: f32, limit: f32, tolerance: f32) -> bool {
    let outside = positions
        .iter()
        .flatten()
        .any(|c| c.abs() > limit + tolerance);
    let reach = 2.0 * radius - tolerance;
    if outside || reach <= 0.0 {
        return outside;
    }
    let reach2 = reach * reach;
    positions.iter().enumerate().any(|(i, a)| {
        positions[i + 1..]
            .iter()
            .any(|b| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) < reach2)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(positions: Vec<[f32; 2]>) -> BallScene {
        let classes = vec![0; positions.len()];
        BallScene { positions, classes }
    }

    #[test]
    fn closest_pair_and_overlap() {
        let p = vec![[0.0, 0.0], [0.2, 0.0], [0.0, 0.049]];
        let (gap, i, j) = closest_pair(&p, 0.025).unwrap();
        assert_eq!((i, j), (0, 2));
        assert!((gap + 0.001).abs() < 1e-6, "{gap}");
        assert!(has_overlap(&p, 0.025, 0.275, 1e-5));
        assert!(!has_overlap(&p, 0.025, 0.275, 2e-3));
        assert!(has_overlap(&[[0.2751, 0.0]], 0.025, 0.275, 1e-5));
        assert!(!has_overlap(&[[0.27501, 0.0]], 0.025, 0.275, 1e-5));
        assert!(closest_pair(&p[..1], 0.025).is_none());
    }

    #[test]
    fn user_scenes_with_problems_are_refused_by_name() {
        let c = BallConfig::default();
        scene(vec![[0.0, 0.0], [0.05, 0.0], [0.275, -0.275]])
            .validate(&c)
            .unwrap();
        let err = scene(vec![[0.0, 0.0], [0.1, 0.0], [0.13, 0.0]])
            .validate(&c)
            .unwrap_err()
            .to_string();
        assert!(err.contains("balls 1 at") && err.contains("2 at"), "{err}");
        assert!(err.contains("overlap by 0.02000"), "{err}");
        let err = scene(vec![[0.0, 0.29]])
            .validate(&c)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ball 0") && err.contains("outside the walls"),
            "{err}"
        );
        let err = scene(vec![[0.0, f32::NAN]]).validate(&c).unwrap_err();
        assert!(matches!(err, SimError::NonFinite { .. }), "{err}");
        let mut s = scene(vec![[0.0, 0.0], [0.1, 0.1]]);
        s.classes[1] = 3;
        let err = s.validate(&c).unwrap_err().to_string();
        assert!(err.contains("ball 1 has class 3"), "{err}");
        s.classes.pop();
        assert!(s.validate(&c).unwrap_err().to_string().contains("classes"));
        let err = scene(vec![]).validate(&c).unwrap_err().to_string();
        assert!(err.contains("0 balls"), "{err}");
        let many = (0..65).map(|i| [i as f32 * 1e-3, 0.0]).collect();
        assert!(
            scene(many)
                .validate(&c)
                .unwrap_err()
                .to_string()
                .contains("1 to 64")
        );
    }
}

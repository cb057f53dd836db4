//! The exact Gaussian-smoothed scores of Navigation's target and support densities
//! (App. D.8, Eq. 17–20), from a scene's geometry: what perfectly trained score networks
//! return at noise level `σ(t)`, so that a planner's failure can be told from a field's.
//!
//! Positions are normalised by `position_scale`, as in the state. With `F` the free space of
//! the agent centre (the points the agent disc may take without touching anything) and `s`
//! the noise standard deviation:
//! - support (A.1: agents uniform over `F`): `p(y) ∝ 1_F(y)`, so the smoothed density is
//!   `p_s(x) ∝ P(x, s)` with `P(m, w) = ∫_F N(y; m, w² I) dy`, and the score is `∇P / P`;
//! - target (A.1: `N(g, σ_T² I)` truncated to `F`): the product of the two Gaussians gives
//!   `p_s(x) ∝ N(x; g, (σ_T² + s²) I) · P(m(x), √v)` with `m = (s² g + σ_T² x) / (σ_T² + s²)`
//!   and `v = σ_T² s² / (σ_T² + s²)`, so the score is
//!   `(g − x) / (σ_T² + s²) + σ_T² / (σ_T² + s²) · ∇_m log P(m, √v)`.
//!
//! `P` is a quadrature over `F` ([`FreeSpaceQuadrature`]): square cells that carry the free
//! fraction of their area (cells the boundary crosses are super-sampled), each integrated
//! exactly with `erfc`, so `P` and `∇P` are sums of separable products.

use std::collections::HashMap;
use std::sync::Arc;

use rayon::prelude::*;

use super::{BoxObstacle, CollisionChecker, NavigationConfig, Scene, encoding};
use crate::error::check_finite;
use crate::{SimError, SimResult};

/// Cells farther than this many standard deviations from the Gaussian's mean are left out
/// (their weight is below `e^{-24}` of the nearest cell's).
const WINDOW_STDS: f64 = 7.0;

/// Side of the sub-grid that measures the free fraction of a boundary cell.
const SUPERSAMPLE: usize = 4;

/// At most this many scenes' quadratures are kept between calls (about 0.2 MB each).
const MAX_CACHED_SCENES: usize = 512;

/// Which density's score.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExactKind {
    /// The target density: `N(g, σ_T² I)` truncated to the free space.
    Target,
    /// The support density: uniform over the free space.
    Support,
}

impl ExactKind {
    /// `"target"` or `"support"`.
    pub fn from_name(name: &str) -> SimResult<Self> {
        match name {
            "target" => Ok(ExactKind::Target),
            "support" => Ok(ExactKind::Support),
            other => Err(SimError::out_of_range(
                "kind",
                "'target' or 'support'",
                other,
            )),
        }
    }
}

/// The free space of one scene's agent centre on a grid of cells, in normalised units.
#[derive(Debug, Clone)]
pub struct FreeSpaceQuadrature {
    cells_per_side: usize,
    cell: f64,
    origin: f64,
    /// Free fraction of each cell, row-major (`y` rows).
    coverage: Vec<f32>,
}

impl FreeSpaceQuadrature {
    /// The quadrature of the free space among `obstacles`, with cells of `cell_m` metres.
    pub fn new(config: &NavigationConfig, obstacles: &[BoxObstacle], cell_m: f32) -> Self {
        let checker = CollisionChecker::new(config, obstacles);
        let scale = config.position_scale();
        let n = ((2.0 * scale / cell_m).ceil() as usize).max(1);
        let h = 2.0 * scale / n as f32;
        let half_diagonal = h * std::f32::consts::FRAC_1_SQRT_2;
        let coordinate = |i: usize, offset: f32| -scale + (i as f32 + offset) * h;
        let coverage = (0..n * n)
            .map(|k| {
                let (i, j) = (k % n, k / n);
                let gap = checker.clearance([coordinate(i, 0.5), coordinate(j, 0.5)])
                    - config.contact_tolerance;
                if gap > half_diagonal {
                    1.0
                } else if gap < -half_diagonal {
                    0.0
                } else {
                    let sub = |a: usize| (a as f32 + 0.5) / SUPERSAMPLE as f32;
                    let free = (0..SUPERSAMPLE * SUPERSAMPLE)
                        .filter(|&q| {
                            let p = [
                                coordinate(i, sub(q % SUPERSAMPLE)),
                                coordinate(j, sub(q / SUPERSAMPLE)),
                            ];
                            checker.is_free(p)
                        })
                        .count();
                    free as f32 / (SUPERSAMPLE * SUPERSAMPLE) as f32
                }
            })
            .collect();
        FreeSpaceQuadrature {
            cells_per_side: n,
            cell: f64::from(h / scale),
            origin: -1.0,
            coverage,
        }
    }

    /// The free fraction of the whole square (a check on the tabulation).
    pub fn free_fraction(&self) -> f64 {
        self.coverage.iter().map(|&c| f64::from(c)).sum::<f64>() / self.coverage.len() as f64
    }

    /// The cell index range whose cells lie within `reach` of `c` along one axis.
    fn window(&self, c: f64, reach: f64) -> (usize, usize) {
        let last = self.cells_per_side as f64 - 1.0;
        let lo = ((c - reach - self.origin) / self.cell)
            .floor()
            .clamp(0.0, last);
        let hi = ((c + reach - self.origin) / self.cell)
            .floor()
            .clamp(0.0, last);
        (lo as usize, hi as usize)
    }

    /// Per cell `i` of one axis in `lo..=hi`: `(∫ N(y; m, w²) dy over the cell, d/dm of it)`.
    fn axis_weights(&self, m: f64, w: f64, lo: usize, hi: usize) -> Vec<(f64, f64)> {
        (lo..=hi)
            .map(|i| {
                let a = (self.origin + i as f64 * self.cell - m) / w;
                let b = a + self.cell / w;
                (normal_mass(a, b), (normal_pdf(a) - normal_pdf(b)) / w)
            })
            .collect()
    }

    /// `∇_m log P(m, w)`, `P(m, w) = ∫_F N(y; m, w² I) dy`. Where no free cell lies within
    /// the window, the Gaussian's tail is dominated by the nearest free cell `c`, and the
    /// limit `(c − m) / w²` is returned.
    pub fn log_gradient(&self, m: [f64; 2], w: f64) -> [f64; 2] {
        let reach = WINDOW_STDS * w;
        let (i0, i1) = self.window(m[0], reach);
        let (j0, j1) = self.window(m[1], reach);
        let xs = self.axis_weights(m[0], w, i0, i1);
        let ys = self.axis_weights(m[1], w, j0, j1);
        let n = self.cells_per_side;
        let (mut p, mut dx, mut dy) = (0.0, 0.0, 0.0);
        for (j, &(b, db)) in (j0..=j1).zip(&ys) {
            let row = &self.coverage[j * n + i0..=j * n + i1];
            let (mut sum, mut dsum) = (0.0, 0.0);
            for (&c, &(a, da)) in row.iter().zip(&xs) {
                let c = f64::from(c);
                sum += c * a;
                dsum += c * da;
            }
            p += b * sum;
            dx += b * dsum;
            dy += db * sum;
        }
        if p > 1e-250 {
            return [dx / p, dy / p];
        }
        match self.nearest_free_cell(m) {
            Some(c) => [(c[0] - m[0]) / (w * w), (c[1] - m[1]) / (w * w)],
            None => [0.0, 0.0],
        }
    }

    fn nearest_free_cell(&self, m: [f64; 2]) -> Option<[f64; 2]> {
        let n = self.cells_per_side;
        let centre = |i: usize| self.origin + (i as f64 + 0.5) * self.cell;
        (0..n * n)
            .filter(|&k| self.coverage[k] > 0.0)
            .map(|k| [centre(k % n), centre(k / n)])
            .min_by(|a, b| {
                let d = |c: &[f64; 2]| (c[0] - m[0]).powi(2) + (c[1] - m[1]).powi(2);
                d(a).total_cmp(&d(b))
            })
    }
}

/// `Φ(b) − Φ(a)` for `a ≤ b`, accurate in both tails.
fn normal_mass(a: f64, b: f64) -> f64 {
    let upper = |z: f64| 0.5 * libm::erfc(z / std::f64::consts::SQRT_2); // 1 − Φ(z)
    if a >= 0.0 {
        upper(a) - upper(b)
    } else if b <= 0.0 {
        upper(-b) - upper(-a)
    } else {
        1.0 - upper(b) - upper(-a)
    }
}

/// The standard normal density `φ(z)`.
fn normal_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Exact target and support scores of Navigation states, with the quadratures of the scenes
/// seen so far kept for the next call (an episode keeps its layout).
#[derive(Debug)]
pub struct ExactScores {
    config: NavigationConfig,
    cell_m: f32,
    cache: HashMap<Vec<u32>, Arc<FreeSpaceQuadrature>>,
}

impl ExactScores {
    /// Scores for the scenes of `config`, with quadrature cells of `cell_m` metres.
    pub fn new(config: NavigationConfig, cell_m: f32) -> SimResult<Self> {
        config.validate()?;
        if !(cell_m.is_finite() && cell_m > 0.0 && cell_m <= config.position_scale()) {
            return Err(SimError::out_of_range(
                "cell",
                "in (0, position_scale] metres",
                cell_m,
            ));
        }
        Ok(ExactScores {
            config,
            cell_m,
            cache: HashMap::new(),
        })
    }

    /// The quadrature of a layout, built once.
    fn quadratures(&mut self, scenes: &[Scene]) -> Vec<Arc<FreeSpaceQuadrature>> {
        let keys: Vec<Vec<u32>> = scenes.iter().map(|s| layout_key(&s.obstacles)).collect();
        let mut missing: Vec<usize> = Vec::new();
        for (i, key) in keys.iter().enumerate() {
            if !self.cache.contains_key(key) && !missing.iter().any(|&m| keys[m] == *key) {
                missing.push(i);
            }
        }
        if self.cache.len() + missing.len() > MAX_CACHED_SCENES {
            self.cache.clear();
            missing = (0..keys.len())
                .filter(|&i| !keys[..i].contains(&keys[i]))
                .collect();
        }
        let built: Vec<(usize, FreeSpaceQuadrature)> = missing
            .par_iter()
            .map(|&i| {
                let q = FreeSpaceQuadrature::new(&self.config, &scenes[i].obstacles, self.cell_m);
                (i, q)
            })
            .collect();
        for (i, q) in built {
            self.cache.insert(keys[i].clone(), Arc::new(q));
        }
        keys.iter().map(|k| self.cache[k].clone()).collect()
    }

    /// Checks a noise standard deviation (finite and positive).
    pub fn check_noise_std(&self, noise_std: f32) -> SimResult<()> {
        if noise_std.is_finite() && noise_std > 0.0 {
            Ok(())
        } else {
            Err(SimError::out_of_range(
                "noise_std",
                "finite and > 0",
                noise_std,
            ))
        }
    }

    /// Writes the `kind` score at noise standard deviation `noise_std` (normalised units)
    /// of each state (rows of `states`, the Navigation layout) into `out` (`[B, 2]`).
    pub fn scores(
        &mut self,
        kind: ExactKind,
        noise_std: f32,
        states: &[f32],
        out: &mut [f32],
    ) -> SimResult<()> {
        self.check_noise_std(noise_std)?;
        let d = encoding::layout(&self.config).dim();
        if !states.len().is_multiple_of(d) || out.len() != states.len() / d * encoding::AGENT_DIM {
            return Err(SimError::InvalidScene(format!(
                "states hold {} values, not rows of {d}, or the output of {} values does not \
                 hold 2 per row",
                states.len(),
                out.len()
            )));
        }
        check_finite("states", states)?;
        let scenes: Vec<_> = states
            .chunks_exact(d)
            .map(|row| encoding::decode(&self.config, row))
            .collect();
        let quadratures = self.quadratures(&scenes);
        let scale = f64::from(self.config.position_scale());
        let s2 = f64::from(noise_std).powi(2);
        let t2 = f64::from(self.config.target_std).powi(2);
        out.par_chunks_exact_mut(encoding::AGENT_DIM)
            .zip(scenes.par_iter().zip(quadratures.par_iter()))
            .for_each(|(o, (scene, q))| {
                let x = scene.agent.map(|c| f64::from(c) / scale);
                let g = scene.goal.map(|c| f64::from(c) / scale);
                let score = match kind {
                    ExactKind::Support => q.log_gradient(x, s2.sqrt()),
                    ExactKind::Target => {
                        let total = t2 + s2;
                        let m = [0, 1].map(|k| (s2 * g[k] + t2 * x[k]) / total);
                        let inner = q.log_gradient(m, (t2 * s2 / total).sqrt());
                        [0, 1].map(|k| (g[k] - x[k]) / total + t2 / total * inner[k])
                    }
                };
                o[0] = score[0] as f32;
                o[1] = score[1] as f32;
            });
        Ok(())
    }
}

fn layout_key(obstacles: &[BoxObstacle]) -> Vec<u32> {
    obstacles
        .iter()
        .flat_map(|o| [o.center[0], o.center[1], o.yaw, o.side].map(f32::to_bits))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> NavigationConfig {
        NavigationConfig::default()
    }

    fn state(config: &NavigationConfig, obstacles: &[BoxObstacle], agent: [f32; 2]) -> Vec<f32> {
        let scene = Scene {
            obstacles: obstacles.to_vec(),
            goal: [0.0, 0.0],
            agent,
        };
        let mut row = vec![0.0; encoding::layout(config).dim()];
        encoding::encode(config, &scene, agent, &mut row);
        row
    }

    fn far_boxes() -> Vec<BoxObstacle> {
        // Four small boxes pushed into the corners, out of the way of the tests below.
        [[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]]
            .map(|c| BoxObstacle {
                center: [c[0] * 0.11, c[1] * 0.11],
                yaw: 0.0,
                side: 0.02,
            })
            .to_vec()
    }

    #[test]
    fn normal_mass_is_accurate_in_the_tails() {
        assert!((normal_mass(-1.0, 1.0) - 0.682_689_492_137_086).abs() < 1e-12);
        // 1 − Φ(10) = 7.619853024160527e-24, 1 − Φ(11) = 1.910659574498e-28.
        let tail = normal_mass(10.0, 11.0);
        let expected = 7.619_853_024_160_527e-24 - 1.910_659_574_498e-28;
        assert!((tail / expected - 1.0).abs() < 1e-9, "{tail}");
    }

    #[test]
    fn the_support_score_is_zero_in_the_open_and_points_inward_at_a_wall() {
        let config = config();
        let mut exact = ExactScores::new(config.clone(), 0.0005).unwrap();
        let s = 0.1;
        let boxes = far_boxes();
        let states: Vec<f32> = [[0.0, 0.0], [0.1085, 0.0]]
            .iter()
            .flat_map(|&p| state(&config, &boxes, p))
            .collect();
        let mut out = vec![0.0; 4];
        exact
            .scores(ExactKind::Support, s, &states, &mut out)
            .unwrap();
        // At the centre the nearest boundary is 0.8 normalised units (8 stds) away.
        assert!(out[0].abs() < 1e-6 && out[1].abs() < 1e-6, "{out:?}");
        // Near the right wall, the half-plane's score −φ(z)/(Φ(z)·s), z the distance to the
        // free space's edge in stds (the edge: wall − radius − contact tolerance).
        let edge = config.arena_half_extent - config.agent_radius - config.contact_tolerance;
        let wall = f64::from((edge - 0.1085) / config.position_scale()) / 0.1;
        let expected = normal_pdf(-wall) / (1.0 - normal_mass(wall, f64::INFINITY)) / 0.1;
        let tolerance = 0.02 * expected;
        assert!(
            (f64::from(-out[2]) - expected).abs() < tolerance && out[3].abs() < 0.05,
            "{out:?}, expected {expected}"
        );
    }

    #[test]
    fn the_target_score_is_the_gaussian_score_far_from_obstacles() {
        let config = config();
        let mut exact = ExactScores::new(config.clone(), 0.0005).unwrap();
        let boxes = far_boxes();
        let row = state(&config, &boxes, [0.01, -0.005]);
        let mut out = vec![0.0; 2];
        let s = 0.1f32;
        exact.scores(ExactKind::Target, s, &row, &mut out).unwrap();
        let total = 0.1f64.powi(2) + f64::from(s).powi(2);
        let x = [0.01 / 0.11, -0.005 / 0.11];
        for k in 0..2 {
            let expected = -x[k] / total;
            assert!(
                (f64::from(out[k]) - expected).abs() < 1e-3 * expected.abs().max(1.0),
                "{out:?}"
            );
        }
    }

    #[test]
    fn inside_a_box_the_support_score_points_out_of_it() {
        let config = config();
        let mut exact = ExactScores::new(config.clone(), 0.001).unwrap();
        let mut boxes = far_boxes();
        boxes[0] = BoxObstacle {
            center: [0.0, 0.0],
            yaw: 0.0,
            side: 0.06,
        };
        // Just left of the box centre: the nearest way out is to the left.
        let row = state(&config, &boxes, [-0.005, 0.0]);
        let mut out = vec![0.0; 2];
        exact
            .scores(ExactKind::Support, 0.1, &row, &mut out)
            .unwrap();
        assert!(
            out[0] < 0.0 && out[0].abs() > 10.0 * out[1].abs(),
            "{out:?}"
        );
        // Deep inside with a tiny noise the window holds no free cell: the tail limit.
        exact
            .scores(ExactKind::Support, 0.01, &row, &mut out)
            .unwrap();
        assert!(out[0] < 0.0 && out.iter().all(|v| v.is_finite()), "{out:?}");
    }

    #[test]
    fn the_quadrature_agrees_with_monte_carlo_near_a_rotated_box() {
        // ∇_m log P(m, w) = E[(y − m) / w² | y ~ N(m, w²), y ∈ F]: estimated by sampling.
        use rand::{RngExt, SeedableRng};
        let config = config();
        let mut boxes = far_boxes();
        boxes[0] = BoxObstacle {
            center: [0.02, 0.01],
            yaw: 0.4,
            side: 0.05,
        };
        let checker = CollisionChecker::new(&config, &boxes);
        let q = FreeSpaceQuadrature::new(&config, &boxes, 0.0005);
        let scale = f64::from(config.position_scale());
        let w = 0.1;
        let normal = rand_distr::Normal::new(0.0, w).unwrap();
        let mut rng = crate::seeding::Rng::seed_from_u64(3);
        for m in [[-0.25, 0.05], [0.2, 0.45], [-0.1, -0.3]] {
            let (mut sum, mut count) = ([0.0f64; 2], 0usize);
            for _ in 0..400_000 {
                let d = [rng.sample(normal), rng.sample(normal)];
                let y = [(m[0] + d[0]) * scale, (m[1] + d[1]) * scale];
                if checker.is_free([y[0] as f32, y[1] as f32]) {
                    sum[0] += d[0];
                    sum[1] += d[1];
                    count += 1;
                }
            }
            let monte_carlo = sum.map(|v| v / count as f64 / (w * w));
            let exact = q.log_gradient(m, w);
            // Monte-Carlo standard error ≈ 1 / (w √count) ≈ 0.02.
            for k in 0..2 {
                assert!(
                    (exact[k] - monte_carlo[k]).abs() < 0.1 + 0.02 * monte_carlo[k].abs(),
                    "at {m:?}: quadrature {exact:?}, Monte Carlo {monte_carlo:?}"
                );
            }
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let config = config();
        assert!(ExactScores::new(config.clone(), 0.0).is_err());
        let mut exact = ExactScores::new(config.clone(), 0.001).unwrap();
        let mut out = vec![0.0; 2];
        assert!(
            exact
                .scores(ExactKind::Support, 0.1, &[0.0; 5], &mut out)
                .is_err()
        );
        let mut row = state(&config, &far_boxes(), [0.0, 0.0]);
        assert!(
            exact
                .scores(ExactKind::Support, -1.0, &row, &mut out)
                .is_err()
        );
        row[0] = f32::NAN;
        assert!(
            exact
                .scores(ExactKind::Support, 0.1, &row, &mut out)
                .is_err()
        );
        assert!(ExactKind::from_name("both").is_err());
    }
}

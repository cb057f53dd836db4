//! ORCA collision avoidance for TarGF(ORCA), the model-based baseline of App. C.3.
//!
//! Optimal Reciprocal Collision Avoidance (van den Berg, Guy, Lin & Manocha 2011,
//! "Reciprocal n-body collision avoidance") for equal discs in the plane, computed as the
//! RVO2 library computes it. Each step, for agent `i` at `p_i` with current velocity `v_i`
//! and preferred velocity `v_i^pref`:
//!
//! 1. take its `K` nearest agents by Euclidean distance (TarGF: `K = 2`, recomputed every
//!    step, with no distance cut-off);
//! 2. for each neighbour `j`, with `p_ij = p_j − p_i`, `v_ij = v_i − v_j` and combined radius
//!    `R = 2r`, the velocity obstacle `VO^τ_ij` is the set of relative velocities that
//!    collide within the time horizon τ: the cone from the origin tangent to the disc
//!    `D(p_ij, R)`, truncated by the disc `D(p_ij/τ, R/τ)`. `u` is the smallest change of
//!    `v_ij` that takes it to the boundary of `VO^τ_ij`, with `n` the boundary's outward
//!    normal there; agent `i` takes half of it, so its half-plane is
//!    `ORCA^τ_ij = {v : (v − (v_i + u/2)) · n ≥ 0}`. When the discs already overlap
//!    (`‖p_ij‖ ≤ R`) RVO2 uses the step `Δt` instead of τ, asking to be apart after one step;
//! 3. the new velocity is the point of `∩_j ORCA^τ_ij ∩ {‖v‖ ≤ v_max}` closest to
//!    `v_i^pref`, found by RVO2's incremental 2-D linear program (`linearProgram1/2`). When
//!    that set is empty the [`Infeasible`] option decides.
//!
//! If every agent takes its ORCA velocity, no two discs meet within τ.
//!
//! **Units.** Positions are in metres and velocities in m/s, so τ and `Δt` are seconds. The
//! reference TarGF(ORCA) feeds *normalised* positions (metres / 0.275) with m/s velocities;
//! in metres that is ORCA with τ and `Δt` shrunk by 0.275 (its τ = 0.2 s acts as
//! 0.055 s). *[inference]*
//!
//! **Differences from the reference** (TarGF's pure-Python `pyorca`, not RVO2): it has no
//! speed disc (`max_speed` is stored but unused) and falls back to velocity 0 whenever the
//! half-planes have no common point. Its half-planes follow the same construction, but it
//! chooses between the cut-off arc and the legs by the chord through the tangent points
//! instead of RVO2's angular test, which differs for some relative velocities deep inside
//! the velocity obstacle. To mimic the missing disc for ∞-norm-limited preferred velocities
//! (components ≤ 0.3 m/s), set `max_speed` to at least `√2 · 0.3` m/s.
//!
//! **Differences from RVO2.** Neighbours are the `K` nearest with no distance cut-off (as
//! TarGF), there are no obstacle lines, and the arithmetic is `f64` (RVO2's is `f32`); the
//! outputs are `f32`, pulled back onto the speed disc should rounding leave it.
//!
//! TarGF then rescales all the outputs jointly with
//! [`scale_joint_inf_norm`](super::speed_limit::scale_joint_inf_norm); [`Orca`] leaves that
//! to the caller.

use super::{ConfigError, check_positive};

/// RVO2's tolerance for parallel lines.
const EPSILON: f64 = 1e-5;

/// What an agent does when its ORCA half-planes and the speed disc have no common point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Infeasible {
    /// Stand still (velocity 0), as TarGF's `pyorca` does. Default.
    #[default]
    ZeroVelocity,
    /// RVO2's `linearProgram3`: the velocity in the speed disc that minimises the largest
    /// distance by which it violates any of the half-planes.
    LeastViolation,
}

/// Settings of [`Orca`]; lengths in metres, times in seconds, speeds in m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrcaConfig {
    /// Number `K` of nearest agents each agent avoids. App. C.3: 2, since ORCA "often has
    /// no solution when the number of neighbours is larger than 2".
    pub neighbours: usize,
    /// Time horizon τ. App. C.3: 0.1 s (the default); the reference code uses
    /// `10 · Δt` = 0.2 s.
    pub time_horizon: f32,
    /// Environment step `Δt`, used instead of τ for overlapping discs. App. C.3: 0.02 s.
    pub dt: f32,
    /// Radius `r` of each agent disc. Default 1.1 × the ball radius 0.025 m = 0.0275 m, the
    /// reference's 10 % margin (0.1 in its normalised units).
    pub radius: f32,
    /// Speed limit `v_max` (the disc `‖v‖ ≤ v_max`). Default 0.3 m/s, the ball
    /// environment's `max_action`.
    pub max_speed: f32,
    /// Fallback when the linear program has no solution. Default
    /// [`Infeasible::ZeroVelocity`], as in TarGF.
    pub infeasible: Infeasible,
}

impl Default for OrcaConfig {
    fn default() -> Self {
        OrcaConfig {
            neighbours: 2,
            time_horizon: 0.1,
            dt: 0.02,
            radius: 1.1 * 0.025,
            max_speed: 0.3,
            infeasible: Infeasible::ZeroVelocity,
        }
    }
}

impl OrcaConfig {
    /// Checks that `neighbours ≥ 1` and that τ, `Δt`, `r` and `v_max` are finite and > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.neighbours == 0 {
            return Err(ConfigError::new("neighbours", ">= 1", self.neighbours));
        }
        check_positive("time_horizon", self.time_horizon)?;
        check_positive("dt", self.dt)?;
        check_positive("radius", self.radius)?;
        check_positive("max_speed", self.max_speed)
    }
}

/// ORCA for a group of equal discs (stateless: the caller keeps the velocities).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orca {
    config: OrcaConfig,
}

impl Orca {
    /// ORCA with a validated configuration.
    pub fn new(config: OrcaConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Orca { config })
    }

    /// The configuration.
    pub fn config(&self) -> &OrcaConfig {
        &self.config
    }

    /// The ORCA velocities of all `N` agents at once, written to `out`.
    ///
    /// `positions_m` (metres), `velocities` (the current velocities, m/s: in TarGF the
    /// previous step's outputs), `preferred` (m/s) and `out` are flat `[x_0, y_0, x_1, …]`
    /// slices of `2N` values. Returns the number of agents whose linear program was
    /// infeasible (handled as [`OrcaConfig::infeasible`] says). Inputs must be finite.
    ///
    /// An agent whose half-planes all admit its preferred velocity, inside the speed disc,
    /// gets it back exactly. Two agents at the very same place and velocity (where ORCA has
    /// no direction) push apart along ±x, the lower index to −x.
    ///
    /// # Panics
    ///
    /// When the four slices do not have the same, even length.
    pub fn velocities(
        &self,
        positions_m: &[f32],
        velocities: &[f32],
        preferred: &[f32],
        out: &mut [f32],
    ) -> usize {
        let len = positions_m.len();
        assert!(
            len.is_multiple_of(2)
                && velocities.len() == len
                && preferred.len() == len
                && out.len() == len,
            "positions, velocities, preferred and out must have the same even length, got \
             {len}, {}, {} and {}",
            velocities.len(),
            preferred.len(),
            out.len()
        );
        let at = |s: &[f32], i: usize| [s[2 * i] as f64, s[2 * i + 1] as f64];
        let max_speed = self.config.max_speed as f64;
        let n = len / 2;
        let mut candidates: Vec<(f64, usize)> = Vec::with_capacity(n);
        let mut lines: Vec<Line> = Vec::with_capacity(self.config.neighbours);
        let mut infeasible = 0;
        for i in 0..n {
            let p_i = at(positions_m, i);
            let v_i = at(velocities, i);
            // The K nearest agents, nearest first (ties by index).
            candidates.clear();
            candidates.extend(
                (0..n)
                    .filter(|&j| j != i)
                    .map(|j| (abs_sq(sub(at(positions_m, j), p_i)), j)),
            );
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            lines.clear();
            lines.extend(
                candidates
                    .iter()
                    .take(self.config.neighbours)
                    .map(|&(_, j)| {
                        let relative_position = sub(at(positions_m, j), p_i);
                        let relative_velocity = sub(v_i, at(velocities, j));
                        let tie_break = if i < j { 1.0 } else { -1.0 };
                        self.half_plane(v_i, relative_position, relative_velocity, tie_break)
                    }),
            );
            let (failed, mut v) = linear_program2(&lines, max_speed, at(preferred, i), false);
            if failed < lines.len() {
                infeasible += 1;
                match self.config.infeasible {
                    Infeasible::ZeroVelocity => v = [0.0, 0.0],
                    Infeasible::LeastViolation => {
                        linear_program3(&lines, failed, max_speed, &mut v)
                    }
                }
            }
            // Rounding guard: a point computed on a line far from the origin can leave the
            // speed disc by a few ulps.
            let speed = abs_sq(v).sqrt();
            if speed > max_speed {
                v = scale(v, max_speed / speed);
            }
            out[2 * i] = v[0] as f32;
            out[2 * i + 1] = v[1] as f32;
        }
        infeasible
    }

    /// The half-plane `ORCA^τ_ij` of an agent with velocity `velocity` against one
    /// neighbour (RVO2's agent-agent lines). `tie_break` (±1) picks the push direction of
    /// two coincident discs with equal velocities, opposite for the two agents.
    fn half_plane(
        &self,
        velocity: V,
        relative_position: V,
        relative_velocity: V,
        tie_break: f64,
    ) -> Line {
        let combined_radius = 2.0 * self.config.radius as f64;
        let combined_radius_sq = combined_radius * combined_radius;
        let dist_sq = abs_sq(relative_position);
        let (direction, u);
        if dist_sq > combined_radius_sq {
            // No overlap yet. w: from the centre of the truncating disc D(p_ij/τ, R/τ) to v_ij.
            let inv_tau = 1.0 / self.config.time_horizon as f64;
            let w = sub(relative_velocity, scale(relative_position, inv_tau));
            let w_length_sq = abs_sq(w);
            let dot1 = dot(w, relative_position);
            if dot1 < 0.0 && dot1 * dot1 > combined_radius_sq * w_length_sq {
                // v_ij is nearest to the truncating disc's arc: project on it.
                let w_length = w_length_sq.sqrt();
                let unit_w = scale(w, 1.0 / w_length);
                direction = [unit_w[1], -unit_w[0]];
                u = scale(unit_w, combined_radius * inv_tau - w_length);
            } else {
                // v_ij is nearest to a leg of the cone: project on that leg.
                let leg = (dist_sq - combined_radius_sq).sqrt();
                let [px, py] = relative_position;
                direction = if det(relative_position, w) > 0.0 {
                    // Left leg.
                    scale(
                        [
                            px * leg - py * combined_radius,
                            px * combined_radius + py * leg,
                        ],
                        1.0 / dist_sq,
                    )
                } else {
                    // Right leg.
                    scale(
                        [
                            px * leg + py * combined_radius,
                            -px * combined_radius + py * leg,
                        ],
                        -1.0 / dist_sq,
                    )
                };
                let dot2 = dot(relative_velocity, direction);
                u = sub(scale(direction, dot2), relative_velocity);
            }
        } else {
            // Overlapping: be apart after one step, D(p_ij/Δt, R/Δt).
            let inv_dt = 1.0 / self.config.dt as f64;
            let w = sub(relative_velocity, scale(relative_position, inv_dt));
            let w_length = abs_sq(w).sqrt();
            let unit_w = if w_length > 0.0 {
                scale(w, 1.0 / w_length)
            } else if dist_sq > 0.0 {
                // v_ij = p_ij/Δt exactly: every direction costs the same; push apart.
                scale(relative_position, -1.0 / dist_sq.sqrt())
            } else {
                [-tie_break, 0.0]
            };
            direction = [unit_w[1], -unit_w[0]];
            u = scale(unit_w, combined_radius * inv_dt - w_length);
        }
        Line {
            point: add(velocity, scale(u, 0.5)),
            direction,
        }
    }
}

/// A 2-D vector.
type V = [f64; 2];

/// A directed line; the admissible half-plane lies on its left:
/// `{v : det(direction, v − point) ≥ 0}`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Line {
    point: V,
    /// Unit direction.
    direction: V,
}

/// RVO2's `linearProgram1`: the best point on `lines[index]` that satisfies `lines[..index]`
/// and `‖v‖ ≤ radius`. With `direction_opt`, `opt` is a unit direction to go as far as
/// possible along; otherwise the point nearest to `opt`. `None` when infeasible.
fn linear_program1(
    lines: &[Line],
    index: usize,
    radius: f64,
    opt: V,
    direction_opt: bool,
) -> Option<V> {
    let line = lines[index];
    let dot_product = dot(line.point, line.direction);
    let discriminant = dot_product * dot_product + radius * radius - abs_sq(line.point);
    if discriminant < 0.0 {
        // The speed disc misses the line.
        return None;
    }
    let sqrt_discriminant = discriminant.sqrt();
    let mut t_left = -dot_product - sqrt_discriminant;
    let mut t_right = -dot_product + sqrt_discriminant;
    for other in &lines[..index] {
        let denominator = det(line.direction, other.direction);
        let numerator = det(other.direction, sub(line.point, other.point));
        if denominator.abs() <= EPSILON {
            // Parallel lines: either `other` excludes all of `line`, or none of it.
            if numerator < 0.0 {
                return None;
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            // `other` bounds `line` on the right.
            t_right = t_right.min(t);
        } else {
            // `other` bounds `line` on the left.
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return None;
        }
    }
    let t = if direction_opt {
        if dot(opt, line.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        dot(line.direction, sub(opt, line.point)).clamp(t_left, t_right)
    };
    Some(add(line.point, scale(line.direction, t)))
}

/// RVO2's `linearProgram2`: the best point satisfying all `lines` and `‖v‖ ≤ radius`
/// (see [`linear_program1`] for `opt`). Returns `(lines.len(), result)` on success, or the
/// index of the first line that made it infeasible, with the optimum of the lines before it.
fn linear_program2(lines: &[Line], radius: f64, opt: V, direction_opt: bool) -> (usize, V) {
    let mut result = if direction_opt {
        // `opt` is a unit direction: the far end of the disc along it.
        scale(opt, radius)
    } else if abs_sq(opt) > radius * radius {
        // The nearest point of the disc to an `opt` outside it.
        scale(opt, radius / abs_sq(opt).sqrt())
    } else {
        opt
    };
    for (i, line) in lines.iter().enumerate() {
        if det(line.direction, sub(line.point, result)) > 0.0 {
            // `result` violates line i: the new optimum lies on it.
            match linear_program1(lines, i, radius, opt, direction_opt) {
                Some(on_line) => result = on_line,
                None => return (i, result),
            }
        }
    }
    (lines.len(), result)
}

/// RVO2's `linearProgram3` (with no obstacle lines): from the optimum `result` of
/// `lines[..begin]`, the point of the disc that minimises the largest violation distance of
/// the remaining lines, found line by line as a 1-D problem on their bisectors.
fn linear_program3(lines: &[Line], begin: usize, radius: f64, result: &mut V) {
    let mut distance = 0.0;
    let mut projected: Vec<Line> = Vec::with_capacity(lines.len());
    for i in begin..lines.len() {
        let line = lines[i];
        if det(line.direction, sub(line.point, *result)) <= distance {
            // `result` violates line i by no more than the current worst violation.
            continue;
        }
        // The lines at equal violation distance from line i and each earlier line.
        projected.clear();
        for other in &lines[..i] {
            let determinant = det(line.direction, other.direction);
            let point = if determinant.abs() <= EPSILON {
                if dot(line.direction, other.direction) > 0.0 {
                    // Same direction: `other` adds nothing.
                    continue;
                }
                // Opposite directions: the mid-line.
                scale(add(line.point, other.point), 0.5)
            } else {
                let t = det(other.direction, sub(line.point, other.point)) / determinant;
                add(line.point, scale(line.direction, t))
            };
            let d = sub(other.direction, line.direction);
            projected.push(Line {
                point,
                direction: scale(d, 1.0 / abs_sq(d).sqrt()),
            });
        }
        let before = *result;
        let inward = [-line.direction[1], line.direction[0]];
        let (failed, on_bisectors) = linear_program2(&projected, radius, inward, true);
        // Failure can only come from rounding (the current result is feasible by
        // construction); RVO2 then keeps the result it had.
        *result = if failed < projected.len() {
            before
        } else {
            on_bisectors
        };
        distance = det(line.direction, sub(line.point, *result));
    }
}

fn add(a: V, b: V) -> V {
    [a[0] + b[0], a[1] + b[1]]
}

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1]]
}

fn scale(a: V, s: f64) -> V {
    [a[0] * s, a[1] * s]
}

fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The 2-D cross product `a × b`.
fn det(a: V, b: V) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn abs_sq(a: V) -> f64 {
    dot(a, a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    fn orca(infeasible: Infeasible) -> Orca {
        Orca::new(OrcaConfig {
            infeasible,
            ..OrcaConfig::default()
        })
        .unwrap()
    }

    fn run(orca: &Orca, p: &[f32], v: &[f32], pref: &[f32]) -> (Vec<f32>, usize) {
        let mut out = vec![f32::NAN; p.len()];
        let failed = orca.velocities(p, v, pref, &mut out);
        (out, failed)
    }

    /// The smallest distance between two discs' centres over `[0, horizon]` when they move
    /// from `p_ij` apart at the relative velocity `v_ji = v_j − v_i`.
    fn closest_approach(p_ij: [f32; 2], v_ji: [f32; 2], horizon: f32) -> f32 {
        let (p, v) = (p_ij.map(f64::from), v_ji.map(f64::from));
        let vv = abs_sq(v);
        let t = if vv > 0.0 {
            (-dot(p, v) / vv).clamp(0.0, horizon as f64)
        } else {
            0.0
        };
        abs_sq(add(p, scale(v, t))).sqrt() as f32
    }

    #[test]
    fn head_on_agents_sidestep_symmetrically_and_stop_colliding() {
        let o = orca(Infeasible::ZeroVelocity);
        let c = *o.config();
        // 58 mm apart (R = 55 mm), closing at 0.6 m/s: they would touch after 5 ms.
        let p = [-0.029, 0.0, 0.029, 0.0];
        let v = [0.3, 0.0, -0.3, 0.0];
        let (out, failed) = run(&o, &p, &v, &v);
        assert_eq!(failed, 0);
        assert!(out[1] * out[3] < 0.0, "opposite y components: {out:?}");
        assert!(out[1].abs() > 0.01, "{out:?}");
        for k in 0..2 {
            assert!(
                (out[k] + out[k + 2]).abs() < 1e-6,
                "point-symmetric: {out:?}"
            );
        }
        // Before: the relative velocity leads to a collision within τ. After: it doesn't.
        let p_ij = [p[2] - p[0], p[3] - p[1]];
        let before = closest_approach(p_ij, [v[2] - v[0], v[3] - v[1]], c.time_horizon);
        assert!(before < 2.0 * c.radius);
        let after = closest_approach(p_ij, [out[2] - out[0], out[3] - out[1]], c.time_horizon);
        assert!(after >= 2.0 * c.radius * (1.0 - 1e-4), "{after}");
    }

    #[test]
    fn an_agent_with_no_neighbour_in_reach_keeps_its_preferred_velocity() {
        let o = orca(Infeasible::ZeroVelocity);
        // Alone.
        let pref = [0.1, -0.25];
        assert_eq!(run(&o, &[0.0, 0.0], &[0.0, 0.0], &pref).0, pref.to_vec());
        // A neighbour 1 m away: its velocity obstacle starts near (1 m − R)/τ ≈ 9.5 m/s.
        let p = [0.0, 0.0, 1.0, 0.0];
        let pref = [0.3, 0.0, -0.2, 0.1];
        for v in [pref, [0.0; 4]] {
            let (out, failed) = run(&o, &p, &v, &pref);
            assert_eq!((out, failed), (pref.to_vec(), 0));
        }
    }

    #[test]
    fn a_preferred_velocity_that_satisfies_the_half_plane_is_returned_unchanged() {
        let o = orca(Infeasible::ZeroVelocity);
        // Close and approaching (their half-planes cap the approach speed at 0.125 m/s),
        // but they prefer to move apart.
        let p = [-0.04, 0.0, 0.04, 0.0];
        let v = [0.3, 0.0, -0.3, 0.0];
        let pref = [-0.2, 0.1, 0.2, -0.1];
        assert_eq!(run(&o, &p, &v, &pref).0, pref.to_vec());
        // Preferring to keep approaching is capped on the half-plane's boundary.
        let (out, _) = run(&o, &p, &v, &v);
        assert!(
            (out[0] - 0.125).abs() < 1e-6 && out[1].abs() < 1e-6,
            "{out:?}"
        );
    }

    #[test]
    fn overlapping_discs_use_the_step_not_the_horizon() {
        let o = orca(Infeasible::ZeroVelocity);
        let c = *o.config();
        // 1 mm overlap, at rest, no wish to move: each backs off by half the overlap in one
        // step, 0.5 mm / 0.02 s = 0.025 m/s (with τ it would be 5× less).
        let d = 2.0 * c.radius - 0.001;
        let p = [0.0, 0.0, d, 0.0];
        let (out, failed) = run(&o, &p, &[0.0; 4], &[0.0; 4]);
        assert_eq!(failed, 0);
        assert!(
            (out[0] + 0.025).abs() < 1e-4 && (out[2] - 0.025).abs() < 1e-4,
            "{out:?}"
        );
        assert!(out[1].abs() < 1e-6 && out[3].abs() < 1e-6, "{out:?}");
        // Coincident discs with equal velocities push apart along ±x (infeasibly: full
        // speed falls short of clearing the overlap in one step).
        let o = orca(Infeasible::LeastViolation);
        let (out, _) = run(&o, &[0.1, 0.1, 0.1, 0.1], &[0.0; 4], &[0.0; 4]);
        assert!(out[0] < 0.0 && out[2] > 0.0 && out.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn the_output_never_exceeds_max_speed() {
        let mut rng = dualgf_sim::seeding::stream(3, 0x0bca, 0);
        for mode in [Infeasible::ZeroVelocity, Infeasible::LeastViolation] {
            let o = orca(mode);
            let vmax = o.config().max_speed;
            for _ in 0..200 {
                let n = rng.random_range(1..12usize);
                let mut r =
                    |s: f32| -> Vec<f32> { (0..2 * n).map(|_| rng.random_range(-s..s)).collect() };
                let (p, v, pref) = (r(0.15), r(0.3), r(1.0));
                let (out, _) = run(&o, &p, &v, &pref);
                for w in out.chunks(2) {
                    assert!(w[0].is_finite() && w[1].is_finite(), "{out:?}");
                    assert!(w[0].hypot(w[1]) <= vmax * (1.0 + 1e-5), "{w:?} ({mode:?})");
                }
            }
        }
    }

    #[test]
    fn converging_agents_never_overlap() {
        // Three agents 120° apart on a 0.2 m circle head for its centre at full speed (and,
        // in a second scene, for the antipodal point), Euler-integrated with Δt.
        for mode in [Infeasible::ZeroVelocity, Infeasible::LeastViolation] {
            for antipodal in [false, true] {
                let o = orca(mode);
                let c = *o.config();
                let true_radius = c.radius / 1.1;
                let mut p: Vec<f32> = (0..3)
                    .flat_map(|k| {
                        let a = 0.4 + k as f32 * std::f32::consts::TAU / 3.0;
                        [0.2 * a.cos(), 0.2 * a.sin()]
                    })
                    .collect();
                let goals: Vec<f32> = if antipodal {
                    // The antipodal points, turned by 0.3 rad: in a perfectly symmetric
                    // swap the three agents jam at the centre (safely, but for good).
                    (0..3)
                        .flat_map(|k| {
                            let a =
                                0.7 + std::f32::consts::PI + k as f32 * std::f32::consts::TAU / 3.0;
                            [0.2 * a.cos(), 0.2 * a.sin()]
                        })
                        .collect()
                } else {
                    vec![0.0; 6]
                };
                let mut v = vec![0.0f32; 6];
                let mut out = vec![0.0f32; 6];
                let mut closest = f32::INFINITY;
                for _ in 0..200 {
                    let pref: Vec<f32> = (0..3)
                        .flat_map(|i| {
                            let d = [goals[2 * i] - p[2 * i], goals[2 * i + 1] - p[2 * i + 1]];
                            let len = d[0].hypot(d[1]);
                            let speed = c.max_speed.min(len / c.dt);
                            if len > 0.0 {
                                [d[0] * speed / len, d[1] * speed / len]
                            } else {
                                [0.0, 0.0]
                            }
                        })
                        .collect();
                    o.velocities(&p, &v, &pref, &mut out);
                    v.copy_from_slice(&out);
                    for (x, dx) in p.iter_mut().zip(&v) {
                        *x += dx * c.dt;
                    }
                    for i in 0..3 {
                        for j in i + 1..3 {
                            let d = (p[2 * i] - p[2 * j]).hypot(p[2 * i + 1] - p[2 * j + 1]);
                            closest = closest.min(d);
                        }
                    }
                }
                assert!(
                    closest >= 2.0 * true_radius - 1e-4,
                    "{mode:?}, antipodal {antipodal}: closest {closest}"
                );
                if antipodal {
                    // They got past each other: all within 2 cm of their goals.
                    for i in 0..3 {
                        let e = (p[2 * i] - goals[2 * i]).hypot(p[2 * i + 1] - goals[2 * i + 1]);
                        assert!(e < 0.02, "agent {i} is {e} m from its goal");
                    }
                }
            }
        }
    }

    #[test]
    fn infeasible_agents_stand_still_or_minimise_the_violation() {
        // 20 mm overlap at rest: separating within one step needs 0.5 m/s each, more than
        // v_max = 0.3 m/s, so the disc misses the half-plane.
        let p = [0.0, 0.0, 0.035, 0.0];
        let pref = [0.1, 0.05, 0.0, 0.2];
        let (out, failed) = run(&orca(Infeasible::ZeroVelocity), &p, &[0.0; 4], &pref);
        assert_eq!((out, failed), (vec![0.0; 4], 2));
        let o = orca(Infeasible::LeastViolation);
        let (out, failed) = run(&o, &p, &[0.0; 4], &pref);
        assert_eq!(failed, 2);
        // With one half-plane, the least violation is full speed straight apart.
        let vmax = o.config().max_speed;
        assert!(
            (out[0] + vmax).abs() < 1e-5 && out[1].abs() < 1e-5,
            "{out:?}"
        );
        assert!(
            (out[2] - vmax).abs() < 1e-5 && out[3].abs() < 1e-5,
            "{out:?}"
        );
        // Squeezed from both sides: the violations balance, it stays put in x.
        let p = [0.0, 0.0, 0.035, 0.0, -0.035, 0.0];
        let (out, failed) = run(&o, &p, &[0.0; 6], &[0.0; 6]);
        assert!(failed >= 1);
        assert!(out[0].abs() < 1e-5, "{out:?}");
    }

    #[test]
    fn only_the_k_nearest_neighbours_are_avoided() {
        // Agent 0 heads right at 0.3 m/s for agent 3, 58 mm ahead. Agents 1 (56 mm behind)
        // and 2 (57 mm to the side) are nearer but out of its way. With K = 2 agent 3 is
        // ignored; with K = 3 its half-plane caps agent 0 at 0.165 m/s.
        let p = [0.0, 0.0, -0.056, 0.0, 0.0, -0.057, 0.058, 0.0];
        let v = [0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let k2 = orca(Infeasible::ZeroVelocity);
        let (out, _) = run(&k2, &p, &v, &v);
        assert_eq!(&out[..2], &[0.3, 0.0]);
        let k3 = Orca::new(OrcaConfig {
            neighbours: 3,
            ..OrcaConfig::default()
        })
        .unwrap();
        let (out, _) = run(&k3, &p, &v, &v);
        assert!((out[0] - 0.165).abs() < 1e-5, "{out:?}");
    }

    #[test]
    fn invalid_configs_are_refused() {
        for bad in [
            OrcaConfig {
                neighbours: 0,
                ..OrcaConfig::default()
            },
            OrcaConfig {
                time_horizon: 0.0,
                ..OrcaConfig::default()
            },
            OrcaConfig {
                dt: f32::NAN,
                ..OrcaConfig::default()
            },
            OrcaConfig {
                radius: -0.01,
                ..OrcaConfig::default()
            },
            OrcaConfig {
                max_speed: f32::INFINITY,
                ..OrcaConfig::default()
            },
        ] {
            assert!(Orca::new(bad).is_err(), "{bad:?}");
        }
        assert!(Orca::new(OrcaConfig::default()).is_ok());
    }
}

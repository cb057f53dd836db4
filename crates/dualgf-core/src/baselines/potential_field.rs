//! Artificial potential field (Khatib 1986; Lee & Park 2003), the baseline of App. C.7.
//!
//! The agent descends `U(x) = U_att(x) + Σ_i U_rep,i(x)` with
//!
//! - attraction `U_att = ½ ζ ‖x − g‖²`, so `−∇U_att = −ζ (x − g)`;
//! - repulsion from body `i` (each box and each wall) at distance `D_i` from the agent disc,
//!   `U_rep,i = ½ η (1/D_i − 1/Q*)²` when `D_i ≤ Q*` and 0 beyond, so
//!   `−∇U_rep,i = η (1/D_i − 1/Q*) (1/D_i²) ∇D_i`, where `∇D_i` is the unit vector from
//!   the closest point of body `i` to the agent centre.
//!
//! The force `F = −∇U` is turned into a velocity by the controller of Eq. 11,
//! `v = v_max · F/‖F‖`, capped so that one step does not pass the goal (`‖v‖ ≤ ‖g − x‖/Δt`).
//!
//! **Units.** The paper's ζ = 1, η = 1, Q* = 0.1 are unitless and its state is normalised,
//! so the field is computed on normalised positions `x / position_scale` and distances
//! `D / position_scale` (Q* = 0.1 ↔ 11 mm). Only the direction of `F` reaches the agent.
//!
//! **Differences from PythonRobotics.** `potential_field_planning.py` evaluates the field on
//! a grid against point obstacles and repels only from the nearest one; here the distances
//! to the boxes and walls are exact (parry), every body within Q* repels, and the agent
//! moves continuously.

use dualgf_sim::navigation::{CollisionChecker, NavigationConfig};

use super::follow::VelocityController;
use super::{ConfigError, check_positive, distance};

/// Gains and ranges of the field, in normalised units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PotentialFieldConfig {
    /// Attractive gain ζ. C.7: 1.0.
    pub attractive_gain: f32,
    /// Repulsive gain η. C.7: 1.0 (the paper prints ζ for both gains).
    pub repulsive_gain: f32,
    /// Influence distance Q*: bodies farther than this do not repel. C.7: 0.1.
    pub influence_distance: f32,
    /// Distances below this are raised to it, so that the repulsion stays finite when the
    /// disc touches or overlaps a body (ours: 1e-3, i.e. 0.11 mm; the force then dwarfs
    /// the attraction, which is all the guard has to keep).
    pub min_distance: f32,
}

impl Default for PotentialFieldConfig {
    fn default() -> Self {
        PotentialFieldConfig {
            attractive_gain: 1.0,
            repulsive_gain: 1.0,
            influence_distance: 0.1,
            min_distance: 1e-3,
        }
    }
}

impl PotentialFieldConfig {
    /// Checks that gains and distances are finite and positive, with `min_distance < Q*`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("attractive_gain", self.attractive_gain)?;
        check_positive("repulsive_gain", self.repulsive_gain)?;
        check_positive("influence_distance", self.influence_distance)?;
        check_positive("min_distance", self.min_distance)?;
        if self.min_distance >= self.influence_distance {
            return Err(ConfigError::new(
                "min_distance",
                "smaller than influence_distance",
                self.min_distance,
            ));
        }
        Ok(())
    }
}

/// The potential-field policy: position and goal in, velocity out (stateless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PotentialField {
    config: PotentialFieldConfig,
    controller: VelocityController,
    /// Metres per normalised unit.
    position_scale: f32,
}

impl PotentialField {
    /// The field for the navigation tasks (their `v_max`, `Δt` and `position_scale`).
    pub fn new(config: PotentialFieldConfig, nav: &NavigationConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        let controller = VelocityController::for_navigation(nav);
        controller.validate()?;
        check_positive("position_scale", nav.position_scale())?;
        Ok(PotentialField {
            config,
            controller,
            position_scale: nav.position_scale(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PotentialFieldConfig {
        &self.config
    }

    /// The force `F = −∇U` at `position` for `goal` (both in metres), in normalised units.
    pub fn force(
        &self,
        checker: &CollisionChecker,
        position: [f32; 2],
        goal: [f32; 2],
    ) -> [f32; 2] {
        let PotentialFieldConfig {
            attractive_gain: zeta,
            repulsive_gain: eta,
            influence_distance: q_star,
            min_distance,
        } = self.config;
        let s = self.position_scale;
        // Attraction −ζ (x − g), normalised.
        let mut f = [
            -zeta * (position[0] - goal[0]) / s,
            -zeta * (position[1] - goal[1]) / s,
        ];
        // Repulsion from each body within Q*.
        for (gap, closest) in checker.nearest_points(position) {
            let d = gap / s;
            if d > q_star {
                continue;
            }
            // ∇D: unit vector from the closest point to the agent centre. A centre inside
            // a box projects onto itself and has no direction; such a body is skipped.
            let away = [position[0] - closest[0], position[1] - closest[1]];
            let norm = away[0].hypot(away[1]);
            if norm == 0.0 {
                continue;
            }
            let d = d.max(min_distance);
            let magnitude = eta * (1.0 / d - 1.0 / q_star) / (d * d);
            f[0] += magnitude * away[0] / norm;
            f[1] += magnitude * away[1] / norm;
        }
        f
    }

    /// The velocity command (m/s): `v_max · F/‖F‖`, at most `‖g − x‖/Δt`; zero when `F = 0`.
    pub fn act(&self, checker: &CollisionChecker, position: [f32; 2], goal: [f32; 2]) -> [f32; 2] {
        let f = self.force(checker, position, goal);
        self.controller.command(f, distance(position, goal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dualgf_sim::navigation::BoxObstacle;

    fn field() -> (NavigationConfig, PotentialField) {
        let nav = NavigationConfig::default();
        let pf = PotentialField::new(PotentialFieldConfig::default(), &nav).unwrap();
        (nav, pf)
    }

    #[test]
    fn far_from_bodies_the_force_is_the_attraction() {
        let (nav, pf) = field();
        let checker = CollisionChecker::new(&nav, &[]);
        let f = pf.force(&checker, [0.0, 0.0], [0.055, 0.0]);
        assert!((f[0] - 0.5).abs() < 1e-5 && f[1].abs() < 1e-7, "{f:?}");
        let v = pf.act(&checker, [0.0, 0.0], [0.055, 0.0]);
        assert!((v[0] - nav.v_max).abs() < 1e-6 && v[1] == 0.0, "{v:?}");
    }

    #[test]
    fn the_repulsion_matches_the_formula() {
        let (nav, pf) = field();
        let s = nav.position_scale();
        let obstacle = BoxObstacle {
            center: [0.0, 0.0],
            yaw: 0.0,
            side: 0.04,
        };
        let checker = CollisionChecker::new(&nav, &[obstacle]);
        // Agent on the +x side, gap D = 0.05 normalised; goal at the agent (no attraction).
        let x = [0.02 + nav.agent_radius + 0.05 * s, 0.0];
        let f = pf.force(&checker, x, x);
        let d: f32 = 0.05;
        let expected = (1.0 / d - 1.0 / 0.1) / (d * d);
        assert!(
            (f[0] / expected - 1.0).abs() < 1e-3 && f[1].abs() < 1e-3,
            "{f:?} vs {expected}"
        );
    }

    #[test]
    fn invalid_configs_are_refused() {
        let nav = NavigationConfig::default();
        for bad in [
            PotentialFieldConfig {
                attractive_gain: -1.0,
                ..PotentialFieldConfig::default()
            },
            PotentialFieldConfig {
                influence_distance: f32::NAN,
                ..PotentialFieldConfig::default()
            },
            PotentialFieldConfig {
                min_distance: 0.2,
                ..PotentialFieldConfig::default()
            },
        ] {
            assert!(PotentialField::new(bad, &nav).is_err(), "{bad:?}");
        }
    }
}

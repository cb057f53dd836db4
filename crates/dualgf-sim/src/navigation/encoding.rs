//! The normalised state vector of App. A.1.
//!
//! `s = [x, y | g_x, g_y | o_1 .. o_n]`, `o_i = [p_x, p_y, sin ψ, cos ψ, side]`:
//! positions divided by [`NavigationConfig::position_scale`], the yaw taken modulo a quarter
//! turn (a square's pose repeats every π/2, so each box has one encoding), and the side
//! mapped linearly from `[side_min, side_max]` to `[-1, 1]`.

use std::f32::consts::FRAC_PI_2;

use super::{BoxObstacle, NavigationConfig, Scene};
use crate::{Segment, StateLayout};

/// Entries per obstacle in the state vector.
pub const OBSTACLE_WIDTH: usize = 5;
/// Entries of the agent part `s_a`.
pub const AGENT_DIM: usize = 2;
/// Entries of the goal block.
pub const GOAL_DIM: usize = 2;

/// The layout of navigation states for this configuration.
pub fn layout(config: &NavigationConfig) -> StateLayout {
    let mut segments = vec![
        Segment::agent("agent", AGENT_DIM),
        Segment::condition("goal", GOAL_DIM),
    ];
    segments.extend(
        (0..config.num_obstacles)
            .map(|i| Segment::condition(format!("obstacle{i}"), OBSTACLE_WIDTH)),
    );
    StateLayout::new(segments, config.num_obstacles).expect("the navigation layout is valid")
}

/// Writes the state of `scene` with the agent at `agent` (metres) into `out`.
pub fn encode(config: &NavigationConfig, scene: &Scene, agent: [f32; 2], out: &mut [f32]) {
    let scale = config.position_scale();
    // Physics may press the disc a hair into a wall: clamp so states stay in [-1, 1].
    out[0] = (agent[0] / scale).clamp(-1.0, 1.0);
    out[1] = (agent[1] / scale).clamp(-1.0, 1.0);
    out[2] = scene.goal[0] / scale;
    out[3] = scene.goal[1] / scale;
    for (o, chunk) in scene
        .obstacles
        .iter()
        .zip(out[AGENT_DIM + GOAL_DIM..].chunks_exact_mut(OBSTACLE_WIDTH))
    {
        let yaw = o.yaw.rem_euclid(FRAC_PI_2);
        chunk[0] = o.center[0] / scale;
        chunk[1] = o.center[1] / scale;
        chunk[2] = yaw.sin();
        chunk[3] = yaw.cos();
        chunk[4] = encode_side(config, o.side);
    }
}

/// Decodes a state into its scene (agent, goal, obstacles in metres).
pub fn decode(config: &NavigationConfig, state: &[f32]) -> Scene {
    let scale = config.position_scale();
    let obstacles = state[AGENT_DIM + GOAL_DIM..]
        .chunks_exact(OBSTACLE_WIDTH)
        .map(|c| BoxObstacle {
            center: [c[0] * scale, c[1] * scale],
            yaw: c[2].atan2(c[3]),
            side: decode_side(config, c[4]),
        })
        .collect();
    Scene {
        obstacles,
        agent: [state[0] * scale, state[1] * scale],
        goal: [state[2] * scale, state[3] * scale],
    }
}

fn encode_side(config: &NavigationConfig, side: f32) -> f32 {
    let span = config.obstacle_side_max - config.obstacle_side_min;
    if span > 0.0 {
        2.0 * (side - config.obstacle_side_min) / span - 1.0
    } else {
        0.0
    }
}

fn decode_side(config: &NavigationConfig, code: f32) -> f32 {
    let span = config.obstacle_side_max - config.obstacle_side_min;
    config.obstacle_side_min + (code + 1.0) / 2.0 * span
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_decode_round_trip_and_range() {
        let cfg = NavigationConfig::default();
        let scene = Scene {
            obstacles: vec![
                BoxObstacle {
                    center: [0.05, -0.11],
                    yaw: 0.3,
                    side: 0.02,
                },
                BoxObstacle {
                    center: [-0.11, 0.0],
                    yaw: 1.2,
                    side: 0.06,
                },
                BoxObstacle {
                    center: [0.0, 0.02],
                    yaw: 0.0,
                    side: 0.04,
                },
                BoxObstacle {
                    center: [0.1, 0.1],
                    yaw: 1.5,
                    side: 0.03,
                },
            ],
            goal: [0.09, -0.02],
            agent: [-0.03, 0.07],
        };
        let layout = layout(&cfg);
        assert_eq!(layout.dim(), 24);
        let mut s = vec![0.0; layout.dim()];
        encode(&cfg, &scene, scene.agent, &mut s);
        assert!(s.iter().all(|v| (-1.0..=1.0).contains(v)), "{s:?}");
        assert_eq!(
            s[AGENT_DIM + GOAL_DIM + 4],
            -1.0,
            "smallest side maps to -1"
        );
        let back = decode(&cfg, &s);
        for (a, b) in back.obstacles.iter().zip(&scene.obstacles) {
            assert!((a.center[0] - b.center[0]).abs() < 1e-6);
            assert!((a.side - b.side).abs() < 1e-6);
            assert!((a.yaw - b.yaw).abs() < 1e-5, "yaw already in [0, π/2)");
        }
        assert!((back.agent[1] - 0.07).abs() < 1e-6);
    }

    #[test]
    fn yaw_is_taken_modulo_a_quarter_turn() {
        let cfg = NavigationConfig::default();
        let mut scene = Scene {
            obstacles: vec![
                BoxObstacle {
                    center: [0.0, 0.0],
                    yaw: 0.2,
                    side: 0.03
                };
                4
            ],
            goal: [0.0; 2],
            agent: [0.0; 2],
        };
        let mut a = vec![0.0; 24];
        encode(&cfg, &scene, [0.0; 2], &mut a);
        scene.obstacles[0].yaw = 0.2 + 3.0 * FRAC_PI_2;
        let mut b = vec![0.0; 24];
        encode(&cfg, &scene, [0.0; 2], &mut b);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5);
        }
    }
}

//! A scene with a known free path can be driven through without a collision.

use std::sync::Arc;

use dualgf_sim::Environment;
use dualgf_sim::FamilyEnv;
use dualgf_sim::navigation::{BoxObstacle, NavigationConfig, NavigationEnv, NavigationTask, Scene};

/// Two boxes leave a gap of 0.035 m (the agent's diameter is 0.030 m) on the line x = 0.
fn corridor_scene() -> Scene {
    let side = 0.06;
    let half_gap = 0.0175;
    let box_at = |x: f32, y: f32| BoxObstacle {
        center: [x, y],
        yaw: 0.0,
        side,
    };
    Scene {
        obstacles: vec![
            box_at(-(half_gap + side / 2.0), 0.0),
            box_at(half_gap + side / 2.0, 0.0),
            box_at(-0.08, 0.08),
            box_at(0.08, -0.08),
        ],
        agent: [0.0, -0.09],
        goal: [0.0, 0.09],
    }
}

#[test]
fn drive_through_a_narrow_gap_without_collision() {
    let cfg = Arc::new(NavigationConfig::default());
    let mut env = NavigationEnv::new(cfg.clone(), NavigationTask::NavigationDynamic, 0).unwrap();
    let scene = corridor_scene();
    env.reset_to_scene(scene.clone(), None).unwrap();
    let mut collisions = 0;
    for _ in 0..cfg.horizon {
        let p = env.scene().agent;
        // Proportional controller towards the goal, saturating at v_max.
        let v = [
            (scene.goal[0] - p[0]) / cfg.dt,
            (scene.goal[1] - p[1]) / cfg.dt,
        ];
        collisions += env.step(&v).collisions;
    }
    let p = env.scene().agent;
    assert_eq!(collisions, 0);
    assert!(
        (p[0] - scene.goal[0]).abs() < 1e-3 && (p[1] - scene.goal[1]).abs() < 1e-3,
        "{p:?}"
    );
}

#[test]
fn an_offset_path_through_the_same_gap_collides() {
    let cfg = Arc::new(NavigationConfig::default());
    let mut env = NavigationEnv::new(cfg.clone(), NavigationTask::NavigationDynamic, 0).unwrap();
    let mut scene = corridor_scene();
    scene.agent = [0.01, -0.09];
    scene.goal = [0.01, 0.09];
    env.reset_to_scene(scene, None).unwrap();
    let collisions: u32 = (0..cfg.horizon)
        .map(|_| env.step(&[0.0, cfg.v_max]).collisions)
        .sum();
    assert!(collisions > 0);
}

#[test]
fn invalid_scenes_are_refused() {
    let cfg = Arc::new(NavigationConfig::default());
    let mut env = NavigationEnv::new(cfg, NavigationTask::NavigationDynamic, 0).unwrap();
    let mut inside = corridor_scene();
    inside.agent = [0.05, 0.0];
    let err = env.reset_to_scene(inside, None).unwrap_err();
    assert!(err.to_string().contains("agent"), "{err}");
    let mut outside = corridor_scene();
    outside.goal = [0.3, 0.0];
    assert!(
        env.reset_to_scene(outside, None)
            .unwrap_err()
            .to_string()
            .contains("outside")
    );
    let mut nan = corridor_scene();
    nan.obstacles[1].yaw = f32::NAN;
    assert!(
        env.reset_to_scene(nan, None)
            .unwrap_err()
            .to_string()
            .contains("non-finite")
    );
    let mut three = corridor_scene();
    three.obstacles.pop();
    assert!(env.reset_to_scene(three, None).is_err());
}

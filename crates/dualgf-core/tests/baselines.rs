//! The PRM and potential-field baselines on scenes whose answers are known, and driven in
//! the real `NavigationEnv`.

use std::f32::consts::{FRAC_PI_2, TAU};
use std::sync::Arc;
use std::time::Instant;

use dualgf_core::baselines::{
    NoPathReason, PotentialField, PotentialFieldConfig, Prm, PrmConfig, PrmOutcome, PrmPath,
    PrmPlanner, PrmPlannerConfig, SampleBounds,
};
use dualgf_sim::navigation::{
    BoxObstacle, CollisionChecker, NavigationConfig, NavigationEnv, NavigationTask, Scene, samplers,
};
use dualgf_sim::{Environment, FamilyEnv};

fn nav() -> NavigationConfig {
    NavigationConfig::default()
}

fn square(x: f32, y: f32, side: f32) -> BoxObstacle {
    BoxObstacle {
        center: [x, y],
        yaw: 0.0,
        side,
    }
}

fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn plan(obstacles: &[BoxObstacle], start: [f32; 2], goal: [f32; 2], seed: u64) -> PrmOutcome {
    let cfg = nav();
    let checker = CollisionChecker::new(&cfg, obstacles);
    let config = PrmConfig {
        seed,
        ..PrmConfig::default()
    };
    let prm = Prm::build(&checker, &config, SampleBounds::arena(&cfg)).unwrap();
    prm.plan(&checker, start, goal)
}

/// Checks that the path joins start and goal, that its length is right, and that the disc
/// swept along every segment is free.
fn check_path(obstacles: &[BoxObstacle], path: &PrmPath, start: [f32; 2], goal: [f32; 2]) {
    let checker = CollisionChecker::new(&nav(), obstacles);
    assert_eq!(path.waypoints.first(), Some(&start));
    assert_eq!(path.waypoints.last(), Some(&goal));
    let mut length = 0.0;
    for w in path.waypoints.windows(2) {
        assert!(
            checker.is_segment_free(w[0], w[1]),
            "{:?} → {:?}",
            w[0],
            w[1]
        );
        length += distance(w[0], w[1]);
    }
    assert!(
        (length - path.length).abs() < 1e-5,
        "{length} vs {}",
        path.length
    );
}

/// Four boxes of the largest side in a row across the arena at y = 0, leaving one gap of
/// `gap` metres at x = 0; the boxes at the ends reach into the walls.
fn wall_with_gap(gap: f32) -> Vec<BoxObstacle> {
    let side = 0.06;
    let inner = gap / 2.0 + side / 2.0;
    let outer = inner + side;
    vec![
        square(-outer, 0.0, side),
        square(-inner, 0.0, side),
        square(inner, 0.0, side),
        square(outer, 0.0, side),
    ]
}

#[test]
fn prm_in_an_empty_arena_is_close_to_the_straight_line() {
    let (start, goal) = ([-0.1, -0.1], [0.1, 0.1]);
    let outcome = plan(&[], start, goal, 0);
    let path = outcome.path().expect("a path in an empty arena");
    check_path(&[], path, start, goal);
    let straight = distance(start, goal);
    assert!(path.length >= straight - 1e-6);
    assert!(
        path.length <= 1.15 * straight,
        "{} vs straight {straight}",
        path.length
    );
}

/// The shortest path for the disc from `(-p, 0)` to `(p, 0)` around a square of half-side
/// `a` at the origin: the configuration-space obstacle is the square grown by `rho` (agent
/// radius plus contact tolerance), with rounded corners. The path runs along a tangent to
/// the corner circle at `(-a, a)`, round its arc to the top, along the top face, and back
/// down symmetrically.
fn shortest_around_square(p: f32, a: f32, rho: f32) -> f32 {
    let c = [-a, a];
    let s = [-p, 0.0];
    let d = distance(s, c);
    let mut alpha = (s[1] - c[1]).atan2(s[0] - c[0]);
    if alpha < 0.0 {
        alpha += TAU;
    }
    let phi = alpha - (rho / d).acos(); // angle of the tangent point seen from c
    let tangent = (d * d - rho * rho).sqrt();
    2.0 * (tangent + rho * (phi - FRAC_PI_2)) + 2.0 * a
}

#[test]
fn prm_detour_around_a_box_is_close_to_the_hand_computed_shortest_path() {
    let cfg = nav();
    let (side, p) = (0.06, 0.09);
    let obstacles = [square(0.0, 0.0, side)];
    let (start, goal) = ([-p, 0.0], [p, 0.0]);
    let shortest = shortest_around_square(p, side / 2.0, cfg.agent_radius + cfg.contact_tolerance);
    assert!((shortest - 0.2120).abs() < 1e-3, "{shortest}");
    for seed in 0..3 {
        let outcome = plan(&obstacles, start, goal, seed);
        let path = outcome.path().expect("a path round the box");
        check_path(&obstacles, path, start, goal);
        assert!(
            path.length >= shortest - 1e-5,
            "{} < {shortest}",
            path.length
        );
        assert!(
            path.length <= 1.15 * shortest,
            "seed {seed}: {} vs shortest {shortest}",
            path.length
        );
    }
}

#[test]
fn prm_goes_through_the_one_gap_of_a_wall() {
    let obstacles = wall_with_gap(0.04);
    let (start, goal) = ([-0.08, -0.09], [0.08, 0.09]);
    let outcome = plan(&obstacles, start, goal, 1);
    let path = outcome.path().expect("a path through the gap");
    check_path(&obstacles, path, start, goal);
    // The polyline crosses y = 0 inside the gap.
    let crossing = path
        .waypoints
        .windows(2)
        .find(|w| w[0][1] < 0.0 && w[1][1] >= 0.0)
        .map(|w| w[0][0] + (w[1][0] - w[0][0]) * (-w[0][1]) / (w[1][1] - w[0][1]))
        .unwrap();
    assert!(crossing.abs() < 0.005, "crosses at x = {crossing}");
    // The shortest path bends round two corners of the gap: about 0.254 m (the straight
    // line, 0.241 m, is blocked).
    assert!(path.length < 1.15 * 0.254, "{}", path.length);
}

/// Two boxes close the (+x, +y) corner of the arena; the pocket left inside is free.
fn corner_pocket() -> Vec<BoxObstacle> {
    vec![square(0.05, 0.1, 0.06), square(0.1, 0.05, 0.06)]
}

#[test]
fn prm_reports_no_path_to_an_enclosed_goal() {
    let cfg = nav();
    let obstacles = corner_pocket();
    let checker = CollisionChecker::new(&cfg, &obstacles);
    let pocket = [0.103, 0.103];
    assert!(checker.is_free(pocket), "the pocket is free space");
    for seed in 0..3 {
        assert_eq!(
            plan(&obstacles, [-0.05, -0.05], pocket, seed),
            PrmOutcome::NoPath(NoPathReason::Disconnected)
        );
    }
    // And from inside the pocket out.
    assert_eq!(
        plan(&obstacles, pocket, [-0.05, -0.05], 0),
        PrmOutcome::NoPath(NoPathReason::Disconnected)
    );
}

#[test]
fn prm_reports_no_path_from_or_to_a_collision() {
    let obstacles = [square(0.0, 0.0, 0.06)];
    assert_eq!(
        plan(&obstacles, [0.01, 0.0], [0.09, 0.09], 0),
        PrmOutcome::NoPath(NoPathReason::StartInCollision)
    );
    assert_eq!(
        plan(&obstacles, [0.09, 0.09], [0.03 + 0.015, 0.0], 0),
        PrmOutcome::NoPath(NoPathReason::GoalInCollision),
        "a goal touching the box"
    );
    assert!(
        !plan(&[], [-0.1, 0.0], [0.2, 0.0], 0).is_found(),
        "outside the arena"
    );
}

#[test]
fn prm_same_seed_same_roadmap_and_path() {
    let cfg = nav();
    let scene =
        &samplers::initial_scenes(&cfg, NavigationTask::NavigationDynamic, 1, 5).unwrap()[0];
    let checker = CollisionChecker::new(&cfg, &scene.obstacles);
    let bounds = SampleBounds::arena(&cfg);
    let build = |seed| {
        let config = PrmConfig {
            seed,
            ..PrmConfig::default()
        };
        Prm::build(&checker, &config, bounds).unwrap()
    };
    let (a, b, c) = (build(3), build(3), build(4));
    assert_eq!(a.nodes(), b.nodes());
    assert_eq!(a.edges().collect::<Vec<_>>(), b.edges().collect::<Vec<_>>());
    assert_eq!(a.stats(), b.stats());
    assert_ne!(a.nodes(), c.nodes());
    let first = a.plan(&checker, scene.agent, scene.goal);
    assert_eq!(first, b.plan(&checker, scene.agent, scene.goal));
    assert_eq!(
        first,
        a.plan(&checker, scene.agent, scene.goal),
        "queries do not mutate"
    );
}

/// Runs `policy(env)` for `steps` steps; returns the collisions and the steps taken until
/// the agent was within 1 mm of the (fixed) goal, if it got there.
fn drive(
    env: &mut NavigationEnv,
    steps: usize,
    mut policy: impl FnMut(&NavigationEnv) -> [f32; 2],
) -> (u32, Option<usize>) {
    let goal = env.scene().goal;
    let mut collisions = 0;
    let mut arrived = None;
    for step in 0..steps {
        let v = policy(env);
        assert!(v.iter().all(|c| c.is_finite()), "{v:?}");
        collisions += env.step(&v).collisions;
        if arrived.is_none() && distance(env.scene().agent, goal) < 1e-3 {
            arrived = Some(step + 1);
        }
    }
    (collisions, arrived)
}

fn env_at(scene: Scene, task: NavigationTask) -> NavigationEnv {
    let mut env = NavigationEnv::new(Arc::new(nav()), task, 0).unwrap();
    env.reset_to_scene(scene, Some(0)).unwrap();
    env
}

#[test]
fn prm_path_drives_through_a_narrow_corridor_without_collision() {
    // The gap of the drive-through test: 0.035 m for a disc of 0.030 m, so the agent centre
    // has a band 4 mm wide; the wall of boxes closes every other way.
    let cfg = nav();
    let scene = Scene {
        obstacles: wall_with_gap(0.035),
        agent: [-0.06, -0.09],
        goal: [0.06, 0.09],
    };
    let mut env = env_at(scene.clone(), NavigationTask::NavigationDynamic);
    let mut planner = PrmPlanner::new(PrmPlannerConfig::default(), &cfg).unwrap();
    planner.reset(0);
    let (collisions, arrived) = drive(&mut env, 2 * cfg.horizon, |env| {
        let s = env.scene();
        planner.act(env.checker(), s.agent, s.goal)
    });
    let path = planner
        .last_outcome()
        .and_then(PrmOutcome::path)
        .expect("a path");
    check_path(&scene.obstacles, path, scene.agent, scene.goal);
    assert_eq!(collisions, 0);
    let arrived = arrived.expect("reached the goal");
    let full_speed = (path.length / (cfg.v_max * cfg.dt)).ceil() as usize;
    println!(
        "corridor: path {:.4} m, {} waypoints, arrived after {arrived} steps (≥ {full_speed})",
        path.length,
        path.waypoints.len()
    );
    assert!(arrived <= full_speed + path.waypoints.len());
    assert_eq!(planner.stats().plans, 1);
}

#[test]
fn prm_planner_tracks_moving_goals_without_collision() {
    let cfg = nav();
    let scenes = samplers::initial_scenes(&cfg, NavigationTask::Tracking, 3, 11).unwrap();
    let config = PrmPlannerConfig {
        prm: PrmConfig {
            num_samples: 500,
            ..PrmConfig::default()
        },
        ..PrmPlannerConfig::default()
    };
    let mut planner = PrmPlanner::new(config, &cfg).unwrap();
    let mut total_plans = 0;
    for (i, scene) in scenes.into_iter().enumerate() {
        let mut env = env_at(scene, NavigationTask::Tracking);
        planner.reset(i as u64);
        let (collisions, _) = drive(&mut env, cfg.horizon, |env| {
            let s = env.scene();
            planner.act(env.checker(), s.agent, s.goal)
        });
        let stats = planner.stats();
        assert_eq!(collisions, 0, "episode {i}: {stats:?}");
        assert_eq!(stats.steps, cfg.horizon);
        total_plans += stats.plans;
    }
    assert!(
        total_plans > 3,
        "goals were reached and re-planned: {total_plans}"
    );
}

#[test]
fn potential_field_reaches_the_goal_in_an_empty_arena() {
    let cfg = nav();
    let pf = PotentialField::new(PotentialFieldConfig::default(), &cfg).unwrap();
    // Plain integration x += v·Δt, no obstacles.
    let checker = CollisionChecker::new(&cfg, &[]);
    let goal = [0.07, 0.05];
    let mut x = [-0.06f32, -0.04];
    for _ in 0..cfg.horizon {
        let v = pf.act(&checker, x, goal);
        x = [x[0] + v[0] * cfg.dt, x[1] + v[1] * cfg.dt];
    }
    assert!(distance(x, goal) < 1e-5, "{x:?}");
    // In the simulator, with the four boxes parked in the corners.
    let scene = Scene {
        obstacles: vec![
            square(0.1, 0.1, 0.02),
            square(-0.1, 0.1, 0.02),
            square(0.1, -0.1, 0.02),
            square(-0.1, -0.1, 0.02),
        ],
        agent: [-0.06, -0.04],
        goal,
    };
    let mut env = env_at(scene, NavigationTask::NavigationDynamic);
    let (collisions, arrived) = drive(&mut env, cfg.horizon, |env| {
        let s = env.scene();
        pf.act(env.checker(), s.agent, s.goal)
    });
    assert_eq!(collisions, 0);
    let straight = (distance([-0.06, -0.04], goal) / (cfg.v_max * cfg.dt)).ceil() as usize;
    assert!(
        arrived.expect("arrived") <= straight + 1,
        "{arrived:?} vs {straight}"
    );
}

#[test]
fn potential_field_pushes_away_from_an_obstacle_it_heads_into() {
    let cfg = nav();
    let s = cfg.position_scale();
    let pf = PotentialField::new(PotentialFieldConfig::default(), &cfg).unwrap();
    let checker = CollisionChecker::new(&cfg, &[square(0.0, 0.0, 0.04)]);
    let goal = [0.09, 0.0];
    let face = 0.02 + cfg.agent_radius; // the agent centre touches the box at x = -face
    // Beyond Q* the agent heads straight in; within Q* it is pushed back.
    let far = pf.act(&checker, [-face - 0.2 * s, 0.0], goal);
    assert!(far[0] > 0.0, "{far:?}");
    let near = pf.act(&checker, [-face - 0.05 * s, 0.003], goal);
    assert!(near[0] < 0.0, "pushed back: {near:?}");
    // Heading straight in, in the simulator: the field holds the agent short of the box
    // (at full speed it chatters by about one step round the edge of Q*).
    let scene = Scene {
        obstacles: vec![
            square(0.0, 0.0, 0.04),
            square(-0.1, 0.1, 0.02),
            square(0.1, -0.1, 0.02),
            square(-0.1, -0.1, 0.02),
        ],
        agent: [-0.08, 0.0],
        goal,
    };
    let mut env = env_at(scene, NavigationTask::NavigationDynamic);
    let (collisions, arrived) = drive(&mut env, cfg.horizon, |env| {
        let st = env.scene();
        pf.act(env.checker(), st.agent, st.goal)
    });
    assert_eq!(collisions, 0);
    assert!(arrived.is_none(), "a local minimum in front of the box");
    let x = env.scene().agent;
    let step = cfg.v_max * cfg.dt;
    assert!(
        x[0] < -face && x[0] > -face - 0.1 * s - step,
        "held near Q*: {x:?}"
    );
}

#[test]
fn potential_field_is_zero_at_equilibrium_and_never_nan() {
    let cfg = nav();
    let pf = PotentialField::new(PotentialFieldConfig::default(), &cfg).unwrap();
    let checker = CollisionChecker::new(&cfg, &[square(0.0, 0.0, 0.04)]);
    // At the goal, far from every body: F = 0, so v = 0.
    let goal = [0.07, 0.07];
    assert_eq!(pf.force(&checker, goal, goal), [0.0, 0.0]);
    assert_eq!(pf.act(&checker, goal, goal), [0.0, 0.0]);
    // Touching the box (D = 0), overlapping it, and with the centre inside it.
    for x in [[-0.035, 0.0], [-0.03, 0.0], [-0.01, 0.005], [0.0, 0.0]] {
        let f = pf.force(&checker, x, [0.09, 0.0]);
        let v = pf.act(&checker, x, [0.09, 0.0]);
        assert!(
            f.iter().chain(&v).all(|c| c.is_finite()),
            "{x:?}: {f:?} {v:?}"
        );
        assert!(v[0].hypot(v[1]) <= cfg.v_max * (1.0 + 1e-6));
        if x[0] < -0.02 {
            assert!(v[0] < 0.0, "{x:?}: pushed out, {v:?}");
        }
    }
}

/// Time per PRM query (build + plan) on random scenes; printed, not asserted.
///
/// `cargo test --release -p dualgf-core --test baselines -- --ignored --nocapture`
#[test]
#[ignore]
fn prm_query_timing() {
    let cfg = nav();
    let scenes =
        samplers::initial_scenes(&cfg, NavigationTask::NavigationDynamic, 20, 2024).unwrap();
    let bounds = SampleBounds::arena(&cfg);
    // The exact edge test alone, on short random edges of the first scene.
    let checker = CollisionChecker::new(&cfg, &scenes[0].obstacles);
    let edges: Vec<([f32; 2], [f32; 2])> = (0..10_000)
        .map(|i| {
            let t = i as f32;
            let a = [0.1 * (t * 0.37).sin(), 0.1 * (t * 0.91).cos()];
            (
                a,
                [a[0] + 0.01 * (t * 1.3).cos(), a[1] + 0.01 * (t * 1.3).sin()],
            )
        })
        .collect();
    let t0 = Instant::now();
    let free = edges
        .iter()
        .filter(|(a, b)| checker.is_segment_free(*a, *b))
        .count();
    let per_check = t0.elapsed().as_secs_f64() / edges.len() as f64;
    let t0 = Instant::now();
    let clear = edges
        .iter()
        .filter(|(a, _)| checker.clearance(*a) > 0.0)
        .count();
    let per_point = t0.elapsed().as_secs_f64() / edges.len() as f64;
    println!(
        "is_segment_free {:.2} µs per edge ({free} free), clearance {:.3} µs per point ({clear})",
        1e6 * per_check,
        1e6 * per_point
    );
    for num_samples in [500, 2000] {
        let (mut build_s, mut plan_s, mut found, mut waypoints) = (0.0, 0.0, 0, 0);
        let (mut capsules, mut certified, mut edges) = (0, 0, 0);
        for (i, scene) in scenes.iter().enumerate() {
            let checker = CollisionChecker::new(&cfg, &scene.obstacles);
            let config = PrmConfig {
                num_samples,
                seed: i as u64,
                ..PrmConfig::default()
            };
            let t0 = Instant::now();
            let prm = Prm::build(&checker, &config, bounds).unwrap();
            let t1 = Instant::now();
            let outcome = prm.plan(&checker, scene.agent, scene.goal);
            let t2 = Instant::now();
            build_s += (t1 - t0).as_secs_f64();
            plan_s += (t2 - t1).as_secs_f64();
            if let Some(path) = outcome.path() {
                found += 1;
                waypoints += path.waypoints.len();
            }
            let stats = prm.stats();
            capsules += stats.capsule_checks;
            certified += stats.certified_edges;
            edges += stats.num_edges;
        }
        let n = scenes.len() as f64;
        println!(
            "N = {num_samples}: build {:.2} ms + plan {:.3} ms per query; found {found}/{}; \
             {:.1} waypoints per path; per roadmap {:.0} edges, {:.0} capsule checks, {:.0} \
             certified",
            1e3 * build_s / n,
            1e3 * plan_s / n,
            scenes.len(),
            waypoints as f64 / found.max(1) as f64,
            edges as f64 / n,
            capsules as f64 / n,
            certified as f64 / n,
        );
    }
}

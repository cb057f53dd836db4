//! Tests of DualGF+.

use super::*;
use crate::dualgf::LambdaRule;

fn config(barrier: bool, escape: bool) -> DualGfPlusConfig {
    DualGfPlusConfig {
        dual: DualGfConfig {
            v_max: 0.3,
            lambda0: 0.0,
            mu_lambda: 0.01,
            c_prime: 0.0,
            lambda_grad_clip: 10.0,
            rule: LambdaRule::Zero,
            step_norm: StepNorm::Euclidean,
            settle: None,
        },
        noise_std: 0.1,
        step_length: 0.05,
        barrier: barrier.then_some(Barrier {
            safe_clearance: 1.0,
            rate: 0.5,
            object_dim: 0,
        }),
        escape: escape.then_some(Escape {
            window: 5,
            min_progress: 0.2,
            near_boundary: 2.5,
            follow_clearance: 1.1,
            follow_gain: 0.5,
            timeout: 60,
            exit_margin: 0.0,
            lookahead: 0,
            circling_window: 0,
            circling_ratio: 0.3,
        }),
    }
}

/// The exact smoothed score of a uniform density on the half-plane `y > 0`.
fn half_plane_score(y: f32, s: f32) -> [f32; 2] {
    [0.0, (mills_ratio(f64::from(y / s)) / f64::from(s)) as f32]
}

#[test]
fn the_clearance_estimate_inverts_the_half_plane_score() {
    let s = 0.1;
    for d in [-0.05f32, 0.0, 0.02, 0.1, 0.25, 0.35] {
        let g = half_plane_score(d, s);
        let mut n = [0.0; 2];
        let est = boundary_estimate(&g, s, &mut n);
        assert!((est - d).abs() < 1e-4, "d = {d}: estimated {est}");
        assert_eq!(n, [0.0, 1.0]);
    }
    // Out of reach and zero scores read as far away, with no normal.
    let mut n = [1.0; 2];
    assert_eq!(boundary_estimate(&[0.0, 0.0], s, &mut n), 0.4);
    assert_eq!(n, [0.0, 0.0]);
}

#[test]
fn the_inverse_mills_ratio_matches_a_fine_bisection() {
    let bisect = |ratio: f64| {
        let (mut lo, mut hi) = (U_DEEP, U_FAR);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mills_ratio(mid) > ratio {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    for k in 0..=1200 {
        let u = U_DEEP + (U_FAR - U_DEEP) * f64::from(k) / 1200.0;
        let ratio = mills_ratio(u);
        let newton = inverse_mills_ratio(ratio);
        assert!((newton - bisect(ratio)).abs() < 1e-9, "u = {u}: {newton}");
        assert!((newton - u).abs() < 1e-7, "u = {u}: {newton}");
    }
    assert_eq!(inverse_mills_ratio(f64::NAN), U_FAR);
    assert_eq!(inverse_mills_ratio(1e9), U_DEEP);
    assert_eq!(inverse_mills_ratio(0.0), U_FAR);
}

#[test]
fn the_barrier_turns_a_step_into_the_wall_along_it() {
    let cfg = config(true, false);
    let mut state = DualGfPlusState::new(&cfg, 1);
    // At clearance 0.05 < d_safe = 0.1, a target straight into the wall (−y) with a
    // little +x: the step's normal part becomes −α(d − d_safe)/ε = +0.5 and the rest
    // slides along +x at full length.
    let g_sup = half_plane_score(0.05, 0.1);
    let mut action = [0.0; 2];
    state.plan(&cfg, &[0.1, -10.0], &g_sup, &[0.0, 0.05], &mut action);
    assert_eq!(state.modes[0], mode::BARRIER);
    assert!((action[1] - 0.3 * 0.5).abs() < 1e-4, "{action:?}");
    assert!(
        (action[0] - 0.3 * 0.75f32.sqrt()).abs() < 1e-4,
        "{action:?}"
    );
    // Far from the wall the nominal step passes unchanged.
    let g_sup = half_plane_score(0.35, 0.1);
    state.plan(&cfg, &[0.0, -10.0], &g_sup, &[0.0, 0.35], &mut action);
    assert_eq!(state.modes[0], 0);
    assert!((action[1] + 0.3).abs() < 1e-6 && action[0] == 0.0);
}

#[test]
fn the_object_barrier_holds_each_object_to_its_own_boundary() {
    // Two objects, each at clearance 0.05 < d_safe = 0.1 from its own wall (object 0:
    // below it, −y; object 1: left of it, −x), stepping straight into it. Read as one
    // state, the two parts add up to a score √2 larger, a clearance nearer than
    // either; read per object, each is held to its own bound.
    let mut cfg = config(true, false);
    let barrier = cfg.barrier.as_mut().unwrap();
    barrier.object_dim = 2;
    let [_, gy] = half_plane_score(0.05, 0.1);
    let g_sup = [0.0, gy, gy, 0.0];
    let mut state = DualGfPlusState::new(&cfg, 1);
    let mut action = [0.0; 4];
    state.plan(
        &cfg,
        &[0.0, -1.0, -1.0, 0.0],
        &g_sup,
        &[0.0; 4],
        &mut action,
    );
    assert_eq!(state.modes[0], mode::BARRIER);
    // Object 0's normal part, −1/√2 (its share of the unit step), is raised to the
    // bound −α(d̂ − d_safe)/ε = +0.5: it backs off its wall; likewise object 1 along x.
    // The step's length, 1/√2, stays under 1.
    let expected = 0.3 * 0.5;
    assert!((action[1] - expected).abs() < 1e-3, "{action:?}");
    assert!((action[2] - expected).abs() < 1e-3, "{action:?}");
    assert!(
        action[0].abs() < 1e-6 && action[3].abs() < 1e-6,
        "{action:?}"
    );
    // An object far from every boundary is not touched, the other still is.
    let [_, far] = half_plane_score(0.35, 0.1);
    let g_sup = [0.0, gy, far, 0.0];
    state.plan(
        &cfg,
        &[0.0, -1.0, -1.0, 0.0],
        &g_sup,
        &[0.0; 4],
        &mut action,
    );
    assert!(action[1] > 0.0 && action[2] < 0.0, "{action:?}");
}

#[test]
fn the_largest_component_controller_moves_each_object_at_up_to_full_speed() {
    // The same two objects as above with the controller `v_max · g / ‖g‖_∞`: the free
    // object 1 moves at v_max, not v_max/√2; object 0, at its wall, is still held to
    // its bound (+0.5 of a unit step), which is within the unit, so nothing rescales.
    let mut cfg = config(true, false);
    cfg.dual.step_norm = StepNorm::LargestComponent;
    cfg.barrier.as_mut().unwrap().object_dim = 2;
    let [_, gy] = half_plane_score(0.05, 0.1);
    let [_, far] = half_plane_score(0.35, 0.1);
    let mut state = DualGfPlusState::new(&cfg, 1);
    let mut action = [0.0; 4];
    state.plan(
        &cfg,
        &[0.0, -1.0, -1.0, 0.0],
        &[0.0, gy, far, 0.0],
        &[0.0; 4],
        &mut action,
    );
    assert_eq!(state.modes[0], mode::BARRIER);
    assert!((action[1] - 0.3 * 0.5).abs() < 1e-3, "{action:?}");
    assert!((action[2] + 0.3).abs() < 1e-3, "{action:?}");
    assert!(action.iter().all(|a| a.abs() <= 0.3 + 1e-6), "{action:?}");
}

#[test]
fn a_stall_in_front_of_a_wall_starts_the_follower_and_progress_ends_it() {
    let cfg = config(true, true);
    let mut state = DualGfPlusState::new(&cfg, 1);
    let g_sup = half_plane_score(0.1, 0.1);
    let mut action = [0.0; 2];
    // The target pulls straight into the wall and the agent does not move: after the
    // window the follower takes over and moves along the wall.
    for _ in 0..=cfg.escape.unwrap().window {
        state.plan(&cfg, &[0.0, -10.0], &g_sup, &[0.0, 0.1], &mut action);
    }
    assert_eq!(state.modes[0] & mode::FOLLOW, mode::FOLLOW);
    assert!(action[0].abs() > 0.2, "{action:?}");
    // Once the target log-density has risen and the target points away from the wall,
    // the follower lets go.
    state.plan(&cfg, &[0.0, 10.0], &g_sup, &[0.0, 0.2], &mut action);
    state.plan(&cfg, &[0.0, 10.0], &g_sup, &[0.0, 0.3], &mut action);
    assert_eq!(state.modes[0] & mode::FOLLOW, 0);
}

/// A target that leans to +x at the wall y = 0.1 but rises steeply to the left of
/// x = −0.02 (and always pulls into the wall): the long way round is the lean's side.
fn lean_wrong_target(x: f32) -> [f32; 2] {
    [if x > -0.02 { 0.1 } else { -2.0 }, -10.0]
}

fn lean_wrong_fields() -> impl FieldPair<Error = ()> {
    crate::FnFields {
        target: |states: &[f32], _: usize, out: &mut [f32]| {
            for (row, g) in states.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
                g.copy_from_slice(&lean_wrong_target(row[0]));
            }
            Ok(())
        },
        support: |states: &[f32], _: usize, out: &mut [f32]| {
            for (row, g) in states.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
                g.copy_from_slice(&half_plane_score(row[1], 0.1));
            }
            Ok(())
        },
    }
}

/// A wall below (`y = 0`, the half-plane support score) and a target the same at every
/// state, `target()` at each call.
fn wall_fields(target: impl Fn() -> [f32; 2]) -> impl FieldPair<Error = ()> {
    crate::FnFields {
        target: move |_: &[f32], _: usize, out: &mut [f32]| {
            out.chunks_exact_mut(2)
                .for_each(|g| g.copy_from_slice(&target()));
            Ok(())
        },
        support: |states: &[f32], _: usize, out: &mut [f32]| {
            for (row, g) in states.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
                g.copy_from_slice(&half_plane_score(row[1], 0.1));
            }
            Ok(())
        },
    }
}

#[test]
fn the_lookahead_takes_the_side_whose_imagined_path_gains_more() {
    for (lookahead, side) in [(0, 1.0f32), (10, -1.0)] {
        let mut cfg = config(true, true);
        cfg.escape.as_mut().unwrap().lookahead = lookahead;
        let mut state = DualGfPlusState::new(&cfg, 1);
        let mut fields = lean_wrong_fields();
        let at = [0.0f32, 0.1];
        let (g_tar, g_sup) = (lean_wrong_target(at[0]), half_plane_score(at[1], 0.1));
        let mut action = [0.0; 2];
        for _ in 0..=cfg.escape.unwrap().window {
            state.plan(&cfg, &g_tar, &g_sup, &at, &mut action);
            state
                .lookahead(&cfg, &mut fields, &at, &[0, 1], &g_tar, &g_sup, &mut action)
                .unwrap();
        }
        assert_eq!(state.modes[0] & mode::FOLLOW, mode::FOLLOW);
        assert!(action[0] * side > 0.2, "lookahead {lookahead}: {action:?}");
        // Both sides were imagined for K steps at the stall, the first at the real state
        // (none without a lookahead).
        assert_eq!(state.evaluations, 2 * lookahead.saturating_sub(1));
        // The next step follows the chosen side without imagining again.
        state.plan(&cfg, &g_tar, &g_sup, &at, &mut action);
        state
            .lookahead(&cfg, &mut fields, &at, &[0, 1], &g_tar, &g_sup, &mut action)
            .unwrap();
        assert!(
            action[0] * side > 0.2 && state.evaluations == 0,
            "{action:?}"
        );
    }
}

#[test]
fn a_review_leaves_the_boundary_when_the_imagined_nominal_path_gains_most() {
    use std::cell::Cell;
    let mut cfg = config(true, true);
    cfg.escape.as_mut().unwrap().lookahead = 10;
    let window = cfg.escape.unwrap().window;
    // Into the wall until `away` is set; then back from it and to −x.
    let away = Cell::new(false);
    let target = |away: bool| if away { [-1.0f32, 0.2] } else { [0.0, -10.0] };
    let mut fields = wall_fields(|| target(away.get()));
    let mut state = DualGfPlusState::new(&cfg, 1);
    let at = [0.0f32, 0.1];
    let g_sup = half_plane_score(at[1], 0.1);
    let mut action = [0.0; 2];
    let step = |state: &mut DualGfPlusState, fields: &mut _, action: &mut [f32; 2]| {
        let g_tar = target(away.get());
        state.plan(&cfg, &g_tar, &g_sup, &at, action);
        state
            .lookahead(&cfg, fields, &at, &[0, 1], &g_tar, &g_sup, action)
            .unwrap();
    };
    // The stall starts the follower; it follows until its first review.
    while state.follow[0]
        .as_ref()
        .is_none_or(|f| f.steps + 1 < window)
    {
        step(&mut state, &mut fields, &mut action);
    }
    assert_eq!(state.modes[0] & mode::FOLLOW, mode::FOLLOW);
    away.set(true);
    step(&mut state, &mut fields, &mut action);
    // The review took the nominal step: off the boundary, towards −x, and no new stall
    // is detected for a window.
    assert!(state.follow[0].is_none(), "{:?}", state.follow[0]);
    assert_eq!(state.modes[0] & mode::FOLLOW, 0);
    assert!(action[0] < -0.25 && action[1] > 0.0, "{action:?}");
    assert_eq!(state.evaluations, 3 * (10 - 1));
    assert_eq!(state.cooldown[0], window);
}

#[test]
fn a_follower_is_circling_when_its_trail_closes_and_not_when_it_runs_straight() {
    let mut escape = config(true, true).escape.unwrap();
    escape.circling_window = 12;
    let follower = || Follow {
        direction: vec![1.0, 0.0],
        start_log_density: 0.0,
        steps: 0,
        timeout: 60,
        fresh: false,
        trail: VecDeque::new(),
        heading: false,
        circled: false,
    };
    let (mut round, mut straight) = (follower(), follower());
    let mut found = (false, false);
    for k in 0..=12 {
        let angle = std::f32::consts::TAU * k as f32 / 12.0;
        found.0 |= round.circling(&[0.1 * angle.cos(), 0.1 * angle.sin()], escape);
        found.1 |= straight.circling(&[0.05 * k as f32, 0.01 * k as f32], escape);
        // Not before W_o steps have been recorded.
        assert!(k == 12 || !found.0, "step {k}");
    }
    assert_eq!(found, (true, false));
    escape.circling_window = 0;
    assert!(!follower().circling(&[0.0, 0.0], escape));
}

#[test]
fn a_circling_follower_takes_the_heading_whose_imagined_path_gains_most() {
    let mut cfg = config(true, true);
    let k = 10;
    {
        let escape = cfg.escape.as_mut().unwrap();
        escape.lookahead = k;
        escape.circling_window = 12;
        // No review of the course within the 13 steps of the loop below.
        escape.window = 30;
    }
    let window = cfg.escape.unwrap().window;
    // A wall below (y = 0), the target into it and leaning to +x.
    let target = [1.0f32, -10.0];
    let mut fields = wall_fields(|| target);
    let mut state = DualGfPlusState::new(&cfg, 1);
    let mut action = [0.0; 2];
    let at = [0.0f32, 0.1];
    let g_sup = half_plane_score(at[1], 0.1);
    for _ in 0..=window {
        state.plan(&cfg, &target, &g_sup, &at, &mut action);
        state
            .lookahead(
                &cfg,
                &mut fields,
                &at,
                &[0, 1],
                &target,
                &g_sup,
                &mut action,
            )
            .unwrap();
    }
    assert!(state.follow[0].is_some());
    // Say it went the wrong way (−x) and came round in a closed loop of 12 steps.
    let follow = state.follow[0].as_mut().unwrap();
    follow.direction = vec![-1.0, 0.0];
    follow.steps = 0;
    let mut found = false;
    for step in 0..=12 {
        let angle = std::f32::consts::TAU * step as f32 / 12.0;
        let here = [0.01 * angle.cos(), 0.1 + 0.01 * angle.sin()];
        state.plan(&cfg, &target, &g_sup, &here, &mut action);
        found |= state.modes[0] & mode::CIRCLING != 0;
        state
            .lookahead(
                &cfg,
                &mut fields,
                &here,
                &[0, 1],
                &target,
                &g_sup,
                &mut action,
            )
            .unwrap();
        if found {
            break;
        }
    }
    assert!(found);
    // Going on and the eight headings were imagined for K steps each. A heading that
    // leans to +x won (the barrier slides it along the wall, where going on loses).
    assert_eq!(state.evaluations, (RAY_HEADINGS + 1) * (k - 1));
    let follow = state.follow[0].as_ref().unwrap();
    assert!(follow.heading && follow.direction[0] > 0.0, "{follow:?}");
    assert_eq!(state.modes[0] & mode::HEADING, mode::HEADING);
    assert!(action[0] > 0.2, "{action:?}");
    let held = follow.direction.clone();
    // It holds that heading for K steps, then hands over to the nominal step with a
    // cool-down of W steps.
    for _ in 0..k {
        state.plan(&cfg, &target, &g_sup, &at, &mut action);
        assert_eq!(state.follow[0].as_ref().unwrap().direction, held);
    }
    state.plan(&cfg, &target, &g_sup, &at, &mut action);
    assert!(state.follow[0].is_none());
    assert_eq!(state.cooldown[0], window);
}

#[test]
fn zero_fields_hold_still() {
    for (barrier, escape) in [(false, false), (true, true)] {
        let cfg = config(barrier, escape);
        let mut state = DualGfPlusState::new(&cfg, 2);
        let mut actions = [f32::NAN; 4];
        for _ in 0..20 {
            state.plan(&cfg, &[0.0; 4], &[0.0; 4], &[0.0; 4], &mut actions);
            assert_eq!(actions, [0.0; 4]);
        }
    }
}

#[test]
fn settings_are_checked() {
    let mut cfg = config(true, true);
    assert!(cfg.validate().is_ok());
    cfg.barrier = Some(Barrier {
        safe_clearance: 1.0,
        rate: 0.0,
        object_dim: 0,
    });
    assert!(cfg.validate().is_err());
    let mut cfg = config(true, true);
    cfg.dual.step_norm = StepNorm::LargestComponent;
    assert!(cfg.validate().is_err());
    // The largest-component controller: with the escape off and a per-object barrier
    // (or none), not with the whole-state barrier, which refills to Euclidean length.
    cfg.escape = None;
    assert!(cfg.validate().is_err());
    cfg.barrier.as_mut().unwrap().object_dim = 2;
    assert!(cfg.validate().is_ok());
    cfg.barrier = None;
    assert!(cfg.validate().is_ok());
    // Circling is answered by the lookahead, so it needs one.
    let mut cfg = config(true, true);
    cfg.escape.as_mut().unwrap().circling_window = 12;
    assert!(cfg.validate().is_err());
    cfg.escape.as_mut().unwrap().lookahead = 10;
    assert!(cfg.validate().is_ok());
    cfg.escape.as_mut().unwrap().circling_ratio = 0.0;
    assert!(cfg.validate().is_err());
}

//! One environment's step: the nominal dual step, the follower's or a held heading, then the
//! barrier, written as a velocity command.

use super::*;

/// How a step is chosen before the barrier.
#[derive(Debug, Clone, Copy)]
pub(super) enum Course<'a> {
    /// The nominal dual step.
    Nominal,
    /// Along the support field's level set at the clearance `d_f`, on the side of the
    /// committed direction.
    Follow(&'a [f32]),
    /// The fixed heading `direction`.
    Heading(&'a [f32]),
}

/// The factor `c` of the follower's normal component is clipped to `±MAX_NORMAL_SHARE`, so
/// that it always moves along the boundary too.
pub(super) const MAX_NORMAL_SHARE: f32 = 0.7;

/// The unit direction of a step into `scratch.dir` (the normal already in `scratch.normal`,
/// read from `g_sup` with the clearance `clearance`): the follower's along `following` (its
/// committed direction) or the nominal dual step, then the barrier. Returns the [`mode`]
/// flags it set.
pub(super) fn step_direction(
    config: &DualGfPlusConfig,
    g_tar: &[f32],
    g_sup: &[f32],
    lambda: f32,
    course: Course<'_>,
    clearance: f32,
    scratch: &mut Scratch,
) -> u8 {
    let Scratch {
        normal,
        dir,
        tangent,
    } = scratch;
    let mut flags = 0;
    match course {
        Course::Heading(direction) => {
            dir.copy_from_slice(direction);
            flags |= mode::FOLLOW | mode::HEADING;
        }
        Course::Follow(direction) => {
            let escape = config.escape.expect("following needs the escape settings");
            unit_tangent(direction, normal, tangent);
            let c = (escape.follow_gain * (escape.follow_clearance * config.noise_std - clearance)
                / config.step_length)
                .clamp(-MAX_NORMAL_SHARE, MAX_NORMAL_SHARE);
            let share = (1.0 - c * c).sqrt();
            for ((d, t), n) in dir.iter_mut().zip(tangent.iter()).zip(normal.iter()) {
                *d = share * t + c * n;
            }
            flags |= mode::FOLLOW;
        }
        Course::Nominal => {
            let sup = config.dual.uses_support().then_some(g_sup);
            dual_step_with(g_tar, sup, lambda, 1.0, config.dual.step_norm, dir);
        }
    }
    if let Some(barrier) = config.barrier
        && dir.iter().any(|d| *d != 0.0)
    {
        let changed = if barrier.object_dim > 0 {
            // The whole-state normal is not needed after this step: reuse it as scratch.
            apply_object_barriers(barrier, g_sup, config, normal, dir, config.dual.step_norm)
        } else {
            apply_barrier(barrier, clearance, normal, config, tangent, dir)
        };
        if changed {
            flags |= mode::BARRIER;
        }
    }
    flags
}

/// The velocity command `v_max · dir` (SI) of a unit direction.
pub(super) fn write_command(dir: &[f32], v_max: f32, action: &mut [f32]) {
    let da = dir.len();
    let mut a = DVectorViewMut::from_slice(action, da);
    a.copy_from(&DVectorView::from_slice(dir, da));
    a.scale_mut(v_max);
}

/// Batches from this size on plan their environments over rayon's pool (each is planned
/// the same way either way, so the results do not change).
pub(super) const PARALLEL_MIN_BATCH: usize = 256;

/// Scratch vectors of one environment's step, reused across environments.
pub(super) struct Scratch {
    pub(super) normal: Vec<f32>,
    pub(super) dir: Vec<f32>,
    pub(super) tangent: Vec<f32>,
}

impl Scratch {
    pub(super) fn new(da: usize) -> Self {
        Scratch {
            normal: vec![0.0; da],
            dir: vec![0.0; da],
            tangent: vec![0.0; da],
        }
    }
}

/// What one environment's step reads: its fields, `L_t`, `L_{t−W}` once the window is full,
/// and its λ.
pub(super) struct EnvStep<'a> {
    pub(super) agent: &'a [f32],
    pub(super) g_tar: &'a [f32],
    pub(super) g_sup: &'a [f32],
    pub(super) log_density: f32,
    pub(super) window_start: Option<f32>,
    pub(super) lambda: f32,
}

impl EnvStep<'_> {
    /// Plans this environment's step into `action` (SI); returns its [`mode`] flags.
    pub(super) fn plan(
        &self,
        config: &DualGfPlusConfig,
        follow: &mut Option<Follow>,
        cooldown: &mut usize,
        action: &mut [f32],
        scratch: &mut Scratch,
    ) -> u8 {
        let (gt, gs) = (self.g_tar, self.g_sup);
        let clearance = boundary_estimate(gs, config.noise_std, &mut scratch.normal);
        if let Some(settle) = config.dual.settle
            && settle_step(gt, settle, &config.dual, action)
        {
            *follow = None;
            return mode::SETTLE;
        }
        let mut flags = 0;
        let target_norm = gt.iter().map(|g| g * g).sum::<f32>().sqrt();
        if let Some(escape) = config.escape {
            flags |= self.leave_or_turn(follow, escape, &scratch.normal, cooldown);
            if *cooldown == 0 {
                self.detect_stall(
                    follow,
                    escape,
                    clearance,
                    target_norm,
                    &scratch.normal,
                    config,
                );
            }
        }
        let course = follow.as_ref().map_or(Course::Nominal, Follow::course);
        flags |= step_direction(config, gt, gs, self.lambda, course, clearance, scratch);
        if let Some(follow) = follow
            && !follow.heading
        {
            follow.direction.copy_from_slice(&scratch.dir);
        }
        write_command(&scratch.dir, config.dual.v_max, action);
        flags
    }

    pub(super) fn detect_stall(
        &self,
        follow: &mut Option<Follow>,
        escape: Escape,
        clearance: f32,
        target_norm: f32,
        normal: &[f32],
        config: &DualGfPlusConfig,
    ) {
        // The window is full once W steps have been taken since the start.
        let Some(window_start) = self.window_start else {
            return;
        };
        if follow.is_some() || target_norm <= ZERO_GRADIENT {
            return;
        }
        let progress = self.log_density - window_start;
        let straight = target_norm * config.step_length * escape.window as f32;
        let near = clearance < escape.near_boundary * config.noise_std;
        if progress < escape.min_progress * straight && near {
            let mut direction = vec![0.0; self.g_tar.len()];
            unit_tangent(self.g_tar, normal, &mut direction);
            *follow = Some(Follow {
                direction,
                start_log_density: self.log_density,
                steps: 0,
                timeout: escape.timeout,
                fresh: escape.lookahead > 0,
                trail: VecDeque::new(),
                heading: false,
                circled: false,
            });
        }
    }

    /// Ends, turns or keeps the follower; returns [`mode::CIRCLING`] when it was found
    /// circling (the lookahead then weighs headings), else 0.
    pub(super) fn leave_or_turn(
        &self,
        follow: &mut Option<Follow>,
        escape: Escape,
        normal: &[f32],
        cooldown: &mut usize,
    ) -> u8 {
        let Some(current) = follow else {
            return 0;
        };
        let gained = self.log_density > current.start_log_density + escape.exit_margin;
        if gained && dot(self.g_tar, normal) > 0.0 {
            *follow = None;
            return 0;
        }
        current.steps += 1;
        if current.heading {
            // A heading is held for the K steps the lookahead weighed it over, then the
            // nominal step takes over, with no new stall until the window has refilled.
            if current.steps > escape.lookahead {
                *follow = None;
                // This step and the next W (the count falls after each planned step).
                *cooldown = escape.window + 1;
            }
            return 0;
        }
        if current.circling(self.agent, escape) {
            current.trail.clear();
            current.circled = true;
            return mode::CIRCLING;
        }
        if current.steps > current.timeout {
            current.direction.iter_mut().for_each(|d| *d = -*d);
            current.steps = 0;
            current.timeout *= 2;
        }
        0
    }
}

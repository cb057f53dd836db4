//! The lookahead: each option rolled out on the fields for `K` imagined steps, the one
//! whose path gains the most target log-density taken.

use super::*;

impl DualGfPlusState {
    /// The lookahead (see the module docs): for each environment at a decision point, its
    /// options rolled out on `fields` for `K` imagined steps from the current `states`
    /// (`B × d`, agent part at `agent_columns`), and the option whose path gains the most
    /// target log-density taken: this step's command in `actions` is re-planned for it. A
    /// follower that has just started chooses its side; one that has followed for a multiple
    /// of `W` steps chooses between going on, turning round and leaving. Call after
    /// [`plan`](Self::plan) with the fields it read. Sets [`evaluations`](Self::evaluations).
    #[allow(clippy::too_many_arguments)]
    pub fn lookahead<F: FieldPair>(
        &mut self,
        config: &DualGfPlusConfig,
        fields: &mut F,
        states: &[f32],
        agent_columns: &[usize],
        g_tar: &[f32],
        g_sup: &[f32],
        actions: &mut [f32],
    ) -> Result<(), F::Error> {
        self.evaluations = 0;
        let Some(escape) = config.escape.filter(|e| e.lookahead > 0) else {
            return Ok(());
        };
        // (environment, its options), options in order of preference on a tie.
        let decisions: Vec<(usize, &[Choice])> = self
            .follow
            .iter()
            .enumerate()
            .filter_map(|(i, f)| {
                let f = f.as_ref()?;
                if f.circled {
                    Some((i, &RAY_CHOICES[..]))
                } else if f.fresh {
                    Some((i, &[Choice::Keep, Choice::Turn][..]))
                } else if f.steps > 0 && f.steps % escape.window == 0 {
                    Some((i, &[Choice::Keep, Choice::Leave, Choice::Turn][..]))
                } else {
                    None
                }
            })
            .collect();
        if decisions.is_empty() {
            return Ok(());
        }
        let b = self.follow.len();
        let (d, da) = (states.len() / b, g_tar.len() / b);
        let rows: Vec<(usize, Choice)> = decisions
            .iter()
            .flat_map(|&(i, options)| options.iter().map(move |&c| (i, c)))
            .collect();
        let n = rows.len();
        let mut imagined = Vec::with_capacity(n * d);
        let mut committed = Vec::with_capacity(n * da);
        let mut following = Vec::with_capacity(n);
        let mut heading = Vec::with_capacity(n);
        let mut scratch = Scratch::new(da);
        for &(i, choice) in &rows {
            imagined.extend_from_slice(&states[i * d..(i + 1) * d]);
            let follow = self.follow[i].as_ref().expect("a decision follows");
            if let Choice::Ray(k) = choice {
                let rr = i * da..(i + 1) * da;
                boundary_estimate(&g_sup[rr.clone()], config.noise_std, &mut scratch.normal);
                ray_heading(
                    k,
                    &g_tar[rr],
                    &scratch.normal,
                    &mut scratch.dir,
                    &mut scratch.tangent,
                );
                committed.extend_from_slice(&scratch.dir);
            } else {
                let sign = if choice == Choice::Turn { -1.0 } else { 1.0 };
                committed.extend(follow.direction.iter().map(|x| sign * x));
            }
            heading.push(matches!(choice, Choice::Ray(_)) || follow.heading);
            following.push(choice != Choice::Leave);
        }
        let mut gained = vec![0.0f32; n];
        let (mut gt, mut gs) = (vec![0.0; n * da], vec![0.0; n * da]);
        // Cut short by an interrupt, the decision is made on fewer steps; the rollout's
        // own watch (older) sees the interrupt too and discards the step.
        let watch = Watch::start();
        for step in 0..escape.lookahead {
            if watch.interrupted() {
                break;
            }
            if step == 0 {
                // Every option starts from its environment's state, where the real step has
                // just read both fields (finite: the rollout checked them).
                for (r, &(i, _)) in rows.iter().enumerate() {
                    let (rr, ri) = (r * da..(r + 1) * da, i * da..(i + 1) * da);
                    gt[rr.clone()].copy_from_slice(&g_tar[ri.clone()]);
                    gs[rr].copy_from_slice(&g_sup[ri]);
                }
            } else {
                fields.evaluate(&imagined, n, &mut gt, Some(&mut gs))?;
                self.evaluations += n;
            }
            for (r, &(i, _)) in rows.iter().enumerate() {
                let (gt_r, gs_r) = (&gt[r * da..(r + 1) * da], &gs[r * da..(r + 1) * da]);
                if gained[r] == f32::NEG_INFINITY {
                    continue;
                }
                if !gt_r.iter().chain(gs_r).all(|g| g.is_finite()) {
                    // A bad imagined value rules the option out; the real step's checks
                    // stand for the states actually reached.
                    gained[r] = f32::NEG_INFINITY;
                    continue;
                }
                let clearance = boundary_estimate(gs_r, config.noise_std, &mut scratch.normal);
                if following[r]
                    && gained[r] > escape.exit_margin
                    && dot(gt_r, &scratch.normal) > 0.0
                {
                    following[r] = false;
                }
                let row = &committed[r * da..(r + 1) * da];
                let course = match (following[r], heading[r]) {
                    (false, _) => Course::Nominal,
                    (true, true) => Course::Heading(row),
                    (true, false) => Course::Follow(row),
                };
                let lambda = self.dual.lambda[i];
                step_direction(config, gt_r, gs_r, lambda, course, clearance, &mut scratch);
                if following[r] && !heading[r] {
                    committed[r * da..(r + 1) * da].copy_from_slice(&scratch.dir);
                }
                // Δ = ε·dir; the gain ⟨g_tar, Δ⟩ (a left Riemann sum, alike for every option).
                let row = &mut imagined[r * d..(r + 1) * d];
                for (k, &column) in agent_columns.iter().enumerate() {
                    let delta = config.step_length * scratch.dir[k];
                    row[column] += delta;
                    gained[r] += gt_r[k] * delta;
                }
            }
        }
        let mut r = 0;
        for &(i, options) in &decisions {
            let scores = &gained[r..r + options.len()];
            r += options.len();
            let best = (0..options.len())
                .fold(0, |best, k| if scores[k] > scores[best] { k } else { best });
            let follow = self.follow[i].as_mut().expect("a decision follows");
            follow.fresh = false;
            follow.circled = false;
            let choice = options[best];
            match choice {
                Choice::Keep => continue,
                Choice::Turn => {
                    follow.direction.iter_mut().for_each(|x| *x = -*x);
                    follow.steps = 0;
                }
                Choice::Ray(_) => {
                    let k = r - options.len() + best;
                    follow
                        .direction
                        .copy_from_slice(&committed[k * da..(k + 1) * da]);
                    follow.heading = true;
                    follow.steps = 0;
                }
                Choice::Leave => {
                    self.follow[i] = None;
                    // No new stall until the window has refilled with steps of the new course.
                    self.cooldown[i] = escape.window;
                }
            }
            let rr = i * da..(i + 1) * da;
            let clearance =
                boundary_estimate(&g_sup[rr.clone()], config.noise_std, &mut scratch.normal);
            let course = self.follow[i]
                .as_ref()
                .map_or(Course::Nominal, Follow::course);
            let flags = step_direction(
                config,
                &g_tar[rr.clone()],
                &g_sup[rr.clone()],
                self.dual.lambda[i],
                course,
                clearance,
                &mut scratch,
            );
            if let Some(follow) = self.follow[i].as_mut()
                && !follow.heading
            {
                follow.direction.copy_from_slice(&scratch.dir);
            }
            write_command(&scratch.dir, config.dual.v_max, &mut actions[rr]);
            self.modes[i] = flags | (self.modes[i] & mode::CIRCLING);
        }
        Ok(())
    }
}

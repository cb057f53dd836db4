//! The planner's state over a batch: per environment the dual state, the follower, the
//! log-density history; one planned step for the whole batch.

use super::*;

/// The per-environment state of DualGF+ across an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct DualGfPlusState {
    /// λ and the support sum of the nominal dual step.
    pub dual: DualGfState,
    /// `L_t` per environment: the target log-density gained since the start.
    pub log_density: Vec<f32>,
    /// What each environment's last step did ([`mode`] flags).
    pub modes: Vec<u8>,
    /// Field rows the last step evaluated beyond the batch's own (the lookahead's imagined
    /// states).
    pub evaluations: usize,
    /// Steps during which no stall is detected, per environment (after the lookahead left a
    /// boundary).
    pub(super) cooldown: Vec<usize>,
    /// `L` of the last `W + 1` steps, oldest first (the stall window).
    pub(super) history: VecDeque<Vec<f32>>,
    pub(super) previous: Option<(Vec<f32>, Vec<f32>)>,
    pub(super) follow: Vec<Option<Follow>>,
}

impl DualGfPlusState {
    /// The start of an episode in `batch` environments.
    pub fn new(config: &DualGfPlusConfig, batch: usize) -> Self {
        DualGfPlusState {
            dual: DualGfState::new(&config.dual, batch),
            log_density: vec![0.0; batch],
            modes: vec![0; batch],
            evaluations: 0,
            cooldown: vec![0; batch],
            history: VecDeque::new(),
            previous: None,
            follow: vec![None; batch],
        }
    }

    /// Plans one step for every environment from the fields at the current states, whose
    /// agent parts are `agent` (`B × d_a`); writes velocity commands (SI) into `actions`.
    pub fn plan(
        &mut self,
        config: &DualGfPlusConfig,
        g_tar: &[f32],
        g_sup: &[f32],
        agent: &[f32],
        actions: &mut [f32],
    ) {
        let b = self.log_density.len();
        let da = g_tar.len() / b;
        // L_t: the trapezoid rule along the states actually reached.
        if let Some((g_prev, x_prev)) = &self.previous {
            for i in 0..b {
                let r = i * da..(i + 1) * da;
                let gain: f32 = (0..da)
                    .map(|k| {
                        let j = r.start + k;
                        0.5 * (g_prev[j] + g_tar[j]) * (agent[j] - x_prev[j])
                    })
                    .sum();
                self.log_density[i] += gain;
            }
        }
        let window = config.escape.map_or(0, |e| e.window);
        let mut current = if self.history.len() > window {
            self.history.pop_front().expect("a full window")
        } else {
            Vec::with_capacity(b)
        };
        current.clone_from(&self.log_density);
        self.history.push_back(current);
        // Each environment's step reads only its own rows, so the batch can be split freely.
        let window_start = (self.history.len() > window).then(|| &self.history[0]);
        let log_density = &self.log_density;
        let lambda = &self.dual.lambda;
        let one = |i: usize,
                   mode: &mut u8,
                   follow: &mut Option<Follow>,
                   cooldown: &mut usize,
                   action: &mut [f32],
                   scratch: &mut Scratch| {
            let r = i * da..(i + 1) * da;
            let env = EnvStep {
                agent: &agent[r.clone()],
                g_tar: &g_tar[r.clone()],
                g_sup: &g_sup[r],
                log_density: log_density[i],
                window_start: window_start.map(|h| h[i]),
                lambda: lambda[i],
            };
            *mode = env.plan(config, follow, cooldown, action, scratch);
        };
        let modes = &mut self.modes;
        let follows = &mut self.follow;
        let cooldowns = &mut self.cooldown;
        if b < PARALLEL_MIN_BATCH {
            let mut scratch = Scratch::new(da);
            for (i, (((mode, follow), cooldown), action)) in modes
                .iter_mut()
                .zip(follows.iter_mut())
                .zip(cooldowns.iter_mut())
                .zip(actions.chunks_exact_mut(da))
                .enumerate()
            {
                one(i, mode, follow, cooldown, action, &mut scratch);
            }
        } else {
            modes
                .par_iter_mut()
                .zip(follows.par_iter_mut())
                .zip(cooldowns.par_iter_mut())
                .zip(actions.par_chunks_exact_mut(da))
                .enumerate()
                .for_each_init(
                    || Scratch::new(da),
                    |scratch, (i, (((mode, follow), cooldown), action))| {
                        one(i, mode, follow, cooldown, action, scratch)
                    },
                );
        }
        // A cool-down (set after leaving a boundary) lasts W planned steps.
        self.cooldown
            .iter_mut()
            .for_each(|c| *c = c.saturating_sub(1));
        let (g_prev, x_prev) = self.previous.get_or_insert_with(Default::default);
        g_prev.clear();
        g_prev.extend_from_slice(g_tar);
        x_prev.clear();
        x_prev.extend_from_slice(agent);
    }

    /// After the environments moved from `before` to `after` (agent parts), updates λ of
    /// the nominal step (Eq. 12).
    pub fn update(
        &mut self,
        config: &DualGfPlusConfig,
        g_sup: &[f32],
        before: &[f32],
        after: &[f32],
    ) {
        let sup = config.dual.uses_support().then_some(g_sup);
        self.dual.update(&config.dual, sup, before, after);
    }
}

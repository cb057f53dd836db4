//! Metrics of Navigation and Tracking (§5.2, App. D.10): TRS, SR, TR, ACN.

/// Per-episode outcomes of a batch, computed from per-step rewards and collisions.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeMetrics {
    /// `Σ_t r_t` per episode.
    pub returns: Vec<f64>,
    /// No collision in the episode (§5.2: "success").
    pub success: Vec<bool>,
    /// `Σ_t c_t` per episode.
    pub collisions: Vec<u64>,
    /// Steps per episode.
    pub steps: usize,
}

/// The summary of a batch of episodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Task Return weighted by Success: `E[1(success)·Σ_t r_t]`.
    pub trs: f64,
    /// Success rate: the fraction of episodes without a collision.
    pub sr: f64,
    /// Task return over successful episodes only (Table 4); `None` when none succeeded.
    pub tr: Option<f64>,
    /// Averaged collision number `E[c_t]` over steps and episodes.
    pub acn: f64,
    /// Number of episodes.
    pub episodes: usize,
}

impl EpisodeMetrics {
    /// From `T × B` rewards and collisions (step-major, as in a rollout record).
    pub fn from_steps(rewards: &[f32], collisions: &[u32], batch: usize) -> Self {
        let steps = rewards.len().checked_div(batch).unwrap_or(0);
        let mut returns = vec![0.0f64; batch];
        let mut hits = vec![0u64; batch];
        for t in 0..steps {
            for i in 0..batch {
                returns[i] += rewards[t * batch + i] as f64;
                hits[i] += collisions[t * batch + i] as u64;
            }
        }
        EpisodeMetrics {
            success: hits.iter().map(|h| *h == 0).collect(),
            returns,
            collisions: hits,
            steps,
        }
    }

    /// TRS, SR, TR and ACN of these episodes.
    pub fn summary(&self) -> Summary {
        let n = self.returns.len();
        let nf = n.max(1) as f64;
        let successes = self.success.iter().filter(|s| **s).count();
        let success_return: f64 = self
            .returns
            .iter()
            .zip(&self.success)
            .filter(|(_, s)| **s)
            .map(|(r, _)| r)
            .sum();
        let total_hits: u64 = self.collisions.iter().sum();
        Summary {
            trs: success_return / nf,
            sr: successes as f64 / nf,
            tr: (successes > 0).then(|| success_return / successes as f64),
            acn: total_hits as f64 / (nf * self.steps.max(1) as f64),
            episodes: n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_match_a_hand_computation() {
        // 3 steps × 2 episodes. Episode 0: rewards 1, 2, 3, no collision. Episode 1:
        // rewards 0.5 each, one collision at step 1 and two at step 2.
        let rewards = [1.0, 0.5, 2.0, 0.5, 3.0, 0.5];
        let collisions = [0, 0, 0, 1, 0, 2];
        let m = EpisodeMetrics::from_steps(&rewards, &collisions, 2);
        assert_eq!(m.returns, vec![6.0, 1.5]);
        assert_eq!(m.success, vec![true, false]);
        let s = m.summary();
        assert_eq!(s.trs, 3.0); // (6 + 0) / 2
        assert_eq!(s.sr, 0.5);
        assert_eq!(s.tr, Some(6.0));
        assert_eq!(s.acn, 0.5); // 3 collisions / (2 episodes × 3 steps)
        let none = EpisodeMetrics::from_steps(&[1.0], &[1], 1).summary();
        assert_eq!((none.tr, none.sr, none.trs), (None, 0.0, 0.0));
    }
}

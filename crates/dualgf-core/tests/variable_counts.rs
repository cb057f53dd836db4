//! Scenes of different object counts in one batch: padded to the largest count, with a
//! presence entry per slot (`Role::Presence`), through the planner loop. A toy family of
//! points on a line: each row must plan exactly as the same scene alone without padding,
//! and a padding slot must never move.

mod common;

use dualgf_core::{DualGfConfig, FieldPair, run_dualgf};
use dualgf_sim::{Environment, Segment, SimResult, StateLayout, Transition, VecEnv};

const DT: f32 = 0.1;

/// `count` points on a line in a layout of `slots` slots (`*x{i}:1` and, when `padded`,
/// `?present{i}:1`); point `i` starts at `0.1 (i + 1) (−1)^i`.
struct Points {
    layout: StateLayout,
    count: usize,
    slots: usize,
    padded: bool,
    x: Vec<f32>,
    steps: usize,
}

impl Points {
    fn new(count: usize, slots: usize, padded: bool) -> Self {
        let mut segments = Vec::new();
        for i in 0..slots {
            segments.push(Segment::agent(format!("x{i}"), 1));
            if padded {
                segments.push(Segment::presence(format!("present{i}")));
            }
        }
        let mut env = Points {
            layout: StateLayout::new(segments, slots).unwrap(),
            count,
            slots,
            padded,
            x: vec![0.0; slots],
            steps: 0,
        };
        env.reset(None).unwrap();
        env
    }
}

impl Environment for Points {
    fn layout(&self) -> &StateLayout {
        &self.layout
    }

    fn action_dim(&self) -> usize {
        self.slots
    }

    fn reset(&mut self, _seed: Option<u64>) -> SimResult<()> {
        for (i, x) in self.x.iter_mut().enumerate() {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            *x = if i < self.count {
                0.1 * (i + 1) as f32 * sign
            } else {
                0.0
            };
        }
        self.steps = 0;
        Ok(())
    }

    fn observe(&self, out: &mut [f32]) {
        let per = if self.padded { 2 } else { 1 };
        for i in 0..self.slots {
            out[i * per] = self.x[i];
            if self.padded {
                out[i * per + 1] = if i < self.count { 1.0 } else { 0.0 };
            }
        }
    }

    fn step(&mut self, action: &[f32]) -> Transition {
        // A padding slot is no body: whatever it is told, it stays.
        for (x, v) in self.x.iter_mut().zip(action).take(self.count) {
            *x += v * DT;
        }
        self.steps += 1;
        Transition::default()
    }

    fn elapsed(&self) -> usize {
        self.steps
    }
}

/// Every point pulled to 0.5 (padding slots too: the loop must drop their score); no
/// support. States hold `per` entries a slot.
struct PullToHalf {
    per: usize,
}

impl FieldPair for PullToHalf {
    type Error = ();

    fn evaluate(
        &mut self,
        states: &[f32],
        _batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> Result<(), ()> {
        for (k, g) in target.iter_mut().enumerate() {
            *g = 0.5 - states[k * self.per];
        }
        if let Some(s) = support {
            s.fill(0.0);
        }
        Ok(())
    }
}

fn fields(padded: bool) -> PullToHalf {
    PullToHalf {
        per: if padded { 2 } else { 1 },
    }
}

fn config() -> DualGfConfig {
    common::target_only_config(0.3)
}

#[test]
fn a_batch_of_mixed_counts_plans_each_row_as_it_would_alone() {
    const SLOTS: usize = 3;
    const STEPS: usize = 20;
    let counts = [1usize, 3, 2];
    let envs = counts
        .iter()
        .map(|&k| Points::new(k, SLOTS, true))
        .collect();
    let mut batch = VecEnv::new(envs).unwrap();
    let mixed = run_dualgf(&mut batch, &mut fields(true), &config(), STEPS).unwrap();
    let d = 2 * SLOTS;
    for (row, &count) in counts.iter().enumerate() {
        let mut alone = VecEnv::new(vec![Points::new(count, count, false)]).unwrap();
        let single = run_dualgf(&mut alone, &mut fields(false), &config(), STEPS).unwrap();
        for t in 0..=STEPS {
            let state = &mixed.states[(t * counts.len() + row) * d..][..d];
            for slot in 0..SLOTS {
                let x = state[2 * slot];
                if slot < count {
                    assert_eq!(
                        x,
                        single.states[t * count + slot],
                        "row {row} slot {slot} t {t}"
                    );
                } else {
                    assert_eq!(x, 0.0, "padding slot {slot} of row {row} moved at t {t}");
                }
            }
            if t < STEPS {
                let action = &mixed.actions[(t * counts.len() + row) * SLOTS..][..SLOTS];
                assert!(
                    action[count..].iter().all(|&v| v == 0.0),
                    "a command to padding"
                );
            }
        }
    }
}

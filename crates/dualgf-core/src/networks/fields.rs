//! A [`FieldPair`] of two native networks.

use std::sync::Arc;

use dualgf_sim::interrupt::Watch;
use rayon::prelude::*;

use super::NetworkError;
use super::file::FieldFile;
use super::native::{NativeNetwork, NetworkScratch};
use crate::field::FieldPair;

/// The target and support networks, evaluated natively. Cheap to clone: the weights are
/// shared, the scratch is per instance.
#[derive(Debug, Clone)]
pub struct NativeFields {
    target: Arc<NativeNetwork>,
    support: Arc<NativeNetwork>,
    scratch: NetworkScratch,
}

impl NativeFields {
    /// The pair; where both read a fixed state width, it must be the same, and so must
    /// their outputs.
    pub fn new(
        target: Arc<NativeNetwork>,
        support: Arc<NativeNetwork>,
    ) -> Result<Self, NetworkError> {
        let fits = match (target.dim(), support.dim()) {
            (Some(a), Some(b)) => a == b && target.output_dim(a) == support.output_dim(b),
            (Some(d), None) => support.reads(d) && target.output_dim(d) == support.output_dim(d),
            (None, Some(d)) => target.reads(d) && target.output_dim(d) == support.output_dim(d),
            (None, None) => true,
        };
        if !fits {
            return Err(NetworkError::Invalid(format!(
                "the target and support networks read different states: d = {:?} / {:?}",
                target.dim(),
                support.dim(),
            )));
        }
        Ok(NativeFields {
            target,
            support,
            scratch: NetworkScratch::default(),
        })
    }

    /// The pair of two field files.
    pub fn from_files(target: &FieldFile, support: &FieldFile) -> Result<Self, NetworkError> {
        Self::new(
            Arc::new(NativeNetwork::from_file(target)?),
            Arc::new(NativeNetwork::from_file(support)?),
        )
    }

    /// The parallel tasks an evaluation of `batch` rows is split into (each a few hundred
    /// microseconds of work at most), a measure of how long it runs.
    pub fn tasks(&self, batch: usize) -> usize {
        batch.div_ceil(self.target.rows_per_task())
    }

    /// The state width d both read, or `None` when both read any number of objects.
    pub fn dim(&self) -> Option<usize> {
        self.target.dim().or(self.support.dim())
    }

    /// Whether both read states of width `dim`.
    pub fn reads(&self, dim: usize) -> bool {
        self.target.reads(dim) && self.support.reads(dim)
    }

    /// The agent part's width for states of width `dim`.
    pub fn agent_dim(&self, dim: usize) -> usize {
        self.target.output_dim(dim)
    }

    fn run(
        net: &NativeNetwork,
        states: &[f32],
        batch: usize,
        out: &mut [f32],
        scratch: &mut NetworkScratch,
    ) -> Result<(), NetworkError> {
        if batch == 0 {
            return Ok(());
        }
        // Batches up to one task run on the calling thread; larger ones are split over
        // rayon's pool (the rows are independent, each computed the same way either way).
        let d = states.len() / batch;
        let task = net.rows_per_task();
        if batch <= task {
            return net.evaluate(states, batch, d, out, scratch);
        }
        let da = net.output_dim(d);
        // A large batch of the ball networks runs for seconds; a task is one row of them.
        let watch = Watch::start();
        states[..batch * d]
            .par_chunks(task * d)
            .zip(out[..batch * da].par_chunks_mut(task * da))
            .try_for_each_init(NetworkScratch::default, |scratch, (s, o)| {
                if watch.interrupted() {
                    return Err(NetworkError::Interrupted);
                }
                net.evaluate(s, s.len() / d, d, o, scratch)
            })
    }
}

impl FieldPair for NativeFields {
    type Error = NetworkError;

    fn evaluate(
        &mut self,
        states: &[f32],
        batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> Result<(), NetworkError> {
        Self::run(&self.target, states, batch, target, &mut self.scratch)?;
        if let Some(support) = support {
            Self::run(&self.support, states, batch, support, &mut self.scratch)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::networks::{NavigationMlp, NavigationMlpSpec, Parameters};

    /// An agent-only network (no goal, no obstacles) of width `hidden` on `da` entries.
    fn net(hidden: usize, da: usize) -> Arc<NativeNetwork> {
        let spec = NavigationMlpSpec {
            agent_dim: da,
            goal_dim: 0,
            num_obstacles: 0,
            obstacle_dim: 0,
            goal_relative: false,
            obstacle_frame: false,
            box_half_side: None,
            boundary_gate: None,
            goal_skip: false,
            target_variance: None,
            posterior_inputs: false,
            t: 0.01,
            sigma: 25.0,
            std_eps: 1e-7,
        };
        let mut p = Parameters::new();
        let mut add = |name: &str, shape: Vec<usize>| {
            let n = shape.iter().product::<usize>();
            let values = (0..n).map(|k| ((k % 13) as f32 - 6.0) * 0.05).collect();
            p.insert(name, shape, values).unwrap();
        };
        add("time_embed.0.W", vec![2]);
        add("time_embed.1.weight", vec![4, 4]);
        add("time_embed.1.bias", vec![4]);
        add("agent_encoder.0.weight", vec![hidden, da]);
        add("agent_encoder.0.bias", vec![hidden]);
        add("agent_encoder.2.weight", vec![hidden, hidden]);
        add("agent_encoder.2.bias", vec![hidden]);
        add("fusion.0.weight", vec![hidden, hidden + 4]);
        add("fusion.0.bias", vec![hidden]);
        add("fusion.2.weight", vec![hidden, hidden]);
        add("fusion.2.bias", vec![hidden]);
        add("fusion.4.weight", vec![da, hidden]);
        add("fusion.4.bias", vec![da]);
        Arc::new(NativeNetwork::Navigation(Box::new(
            NavigationMlp::new(spec, &p).unwrap(),
        )))
    }

    #[test]
    fn the_parallel_path_gives_the_serial_bits() {
        let mut fields = NativeFields::new(net(16, 2), net(32, 2)).unwrap();
        let batch = 3 * 64 + 5;
        let states: Vec<f32> = (0..batch * 2)
            .map(|k| (k % 17) as f32 * 0.1 - 0.8)
            .collect();
        let (mut t, mut s) = (vec![0.0; batch * 2], vec![0.0; batch * 2]);
        fields
            .evaluate(&states, batch, &mut t, Some(&mut s))
            .unwrap();
        for row in [0, 64, batch - 1] {
            let (mut t1, mut s1) = ([0.0; 2], [0.0; 2]);
            fields
                .evaluate(&states[2 * row..2 * row + 2], 1, &mut t1, Some(&mut s1))
                .unwrap();
            assert_eq!(t1, [t[2 * row], t[2 * row + 1]]);
            assert_eq!(s1, [s[2 * row], s[2 * row + 1]]);
        }
    }

    #[test]
    fn a_pair_must_read_the_same_states() {
        let err = NativeFields::new(net(16, 2), net(16, 3)).unwrap_err();
        assert!(err.to_string().contains("different states"), "{err}");
        let pair = NativeFields::new(net(16, 3), net(8, 3)).unwrap();
        assert_eq!((pair.dim(), pair.agent_dim(3)), (Some(3), 3));
    }
}

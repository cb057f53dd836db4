//! [`NativeNetwork`]: every network the core evaluates, behind one type.
//!
//! A field file names its network by its registry name (`python/dualgf/fields/registry.py`)
//! and records the constructor's options; this module maps the names the core implements to
//! their native evaluators, so the bindings, the planner and the benches are written once for
//! every variant (the tokenizers pattern).

use super::ball_gnn::{BallActivation, BallGnn, BallGnnSpec, BallScratch};
use super::ball_pair::{BallPair, BallPairSpec};
use super::file::{FieldFile, FieldMetadata};
use super::navigation::{NavigationMlp, NavigationMlpSpec, Scratch};
use super::navigation_image::{ImageNet, ImageNetSpec, ImageScratch};
use super::{NetworkError, Parameters};

/// Added to σ(t) before dividing a network's output by it (`STD_EPS` of
/// python/dualgf/fields/constants.py; reference code `h / (σ(t) + 1e-7)`).
pub const STD_EPS: f32 = 1e-7;

/// The registry names of `NavigationScoreNet` (python/dualgf/fields/networks.py): its
/// variants differ only in their options, which the file records resolved.
pub const NAVIGATION_NETWORKS: [&str; 7] = [
    "navigation-mlp",
    "navigation-box-mlp",
    "navigation-goal-mlp",
    "navigation-goal-box-mlp",
    "navigation-gated-mlp",
    "navigation-posterior-gated-mlp",
    "navigation-posterior-mlp",
];
/// The registry names of `ImageScoreNet` (python/dualgf/families/navigation/image_networks.py;
/// App. D.4): ours and D.4's literal one, which differ only in their options.
pub const IMAGE_NETWORKS: [&str; 3] = [
    "navigation-image",
    "navigation-image-gated",
    "navigation-image-d4",
];
/// The registry name of `BallScoreNet` (python/dualgf/fields/ball_network.py).
pub const BALL_GNN: &str = "ball-gnn";
/// The registry name of `BallPairNet` (python/dualgf/fields/ball_pair_network.py).
pub const BALL_PAIR: &str = "ball-pair";
/// Per-ball width of a ball state: x, y, class.
const BALL_WIDTH: usize = 3;

/// Reusable buffers of every native network; one per thread.
#[derive(Debug, Default, Clone)]
pub struct NetworkScratch {
    navigation: Scratch,
    balls: BallScratch,
    images: ImageScratch,
}

/// A score network evaluated natively.
#[derive(Debug, Clone)]
pub enum NativeNetwork {
    /// `NavigationScoreNet`: Navigation and Tracking. Every variant is boxed: their layers
    /// differ in size by hundreds of bytes, and a network is built once and shared.
    Navigation(Box<NavigationMlp>),
    /// `ImageScoreNet`: Navigation and Tracking from pictures of the scene (App. D.4).
    NavigationImage(Box<ImageNet>),
    /// `BallScoreNet` (`ball-gnn`): the ball target fields.
    BallGnn(Box<BallGnn>),
    /// `BallPairNet` (`ball-pair`): the ball support field.
    BallPair(Box<BallPair>),
}

impl NativeNetwork {
    /// The network of a field file.
    pub fn from_file(file: &FieldFile) -> Result<Self, NetworkError> {
        Self::new(&file.metadata, &file.parameters)
    }

    /// The network `meta.network` with the weights `params`, read at `meta.t`; an
    /// [`NetworkError::Unknown`] for a network the core does not implement.
    pub fn new(meta: &FieldMetadata, params: &Parameters) -> Result<Self, NetworkError> {
        let name = meta.network.name.as_str();
        let sigma = meta.option_f64("sigma")?;
        if sigma != meta.sigma {
            return Err(NetworkError::File(format!(
                "network option sigma {sigma} disagrees with the field's sigma {}",
                meta.sigma
            )));
        }
        let (t, sigma) = (meta.t as f32, sigma as f32);
        if NAVIGATION_NETWORKS.contains(&name) {
            return Ok(Self::Navigation(Box::new(NavigationMlp::new(
                navigation_spec(meta, t, sigma)?,
                params,
            )?)));
        }
        if IMAGE_NETWORKS.contains(&name) {
            let expected = dualgf_sim::navigation::encoding::layout(
                &dualgf_sim::navigation::NavigationConfig::default(),
            );
            if meta.dim != expected.dim() || meta.agent_dim != 2 {
                return Err(NetworkError::File(format!(
                    "an image network reads Navigation states of width {}, the file says {}",
                    expected.dim(),
                    meta.dim
                )));
            }
            let fusion = meta.option_str("fusion")?;
            if fusion != "mlp" && fusion != "linear" {
                return Err(NetworkError::File(format!(
                    "image network fusion must be mlp or linear, got {fusion:?}"
                )));
            }
            let spec = ImageNetSpec {
                target: meta.kind == "target",
                position_scale: meta.option_f64("position_scale")? as f32,
                local_features: meta.option_bool("local_features")?,
                mlp_head: fusion == "mlp",
                coordinates: meta.option_bool("coordinates")?,
                // Absent in files written before the option: off, as in the module.
                boundary_gate: if meta.network.options.contains_key("boundary_gate") {
                    meta.option_floats::<2>("boundary_gate")?
                        .map(|[r, c]| [r as f32, c as f32])
                } else {
                    None
                },
                t,
                sigma,
                std_eps: STD_EPS,
            };
            return Ok(Self::NavigationImage(Box::new(ImageNet::new(
                spec, params,
            )?)));
        }
        if name == BALL_GNN || name == BALL_PAIR {
            check_ball_layout(meta)?;
        }
        match name {
            BALL_GNN => {
                let activation = match meta.option_str("activation")? {
                    "relu" => BallActivation::Relu,
                    "silu" => BallActivation::Silu,
                    other => {
                        return Err(NetworkError::File(format!(
                            "ball-gnn activation must be relu or silu, got {other:?}"
                        )));
                    }
                };
                let num_classes = meta.option_f64("num_classes")?;
                if !(num_classes >= 1.0 && num_classes.fract() == 0.0 && num_classes <= 1e6) {
                    return Err(NetworkError::File(format!(
                        "ball-gnn num_classes must be a positive integer, got {num_classes}"
                    )));
                }
                let spec = BallGnnSpec {
                    use_classes: meta.option_bool("use_classes")?,
                    num_classes: num_classes as usize,
                    activation,
                    t,
                    sigma,
                    std_eps: STD_EPS,
                };
                Ok(Self::BallGnn(Box::new(BallGnn::new(spec, params)?)))
            }
            BALL_PAIR => {
                let spec = BallPairSpec {
                    t,
                    sigma,
                    std_eps: STD_EPS,
                };
                Ok(Self::BallPair(Box::new(BallPair::new(spec, params)?)))
            }
            other => Err(NetworkError::Unknown(other.to_string())),
        }
    }

    /// The state width it reads, or `None` when it reads any number of balls.
    pub fn dim(&self) -> Option<usize> {
        match self {
            Self::Navigation(net) => Some(net.dim()),
            Self::NavigationImage(net) => Some(net.dim()),
            Self::BallGnn(_) | Self::BallPair(_) => None,
        }
    }

    /// Rows per parallel task when a batch is split over rayon's threads: a Navigation row
    /// costs microseconds (tasks of 64 amortise the split), a ball row a hundred.
    pub fn rows_per_task(&self) -> usize {
        match self {
            Self::Navigation(_) => 64,
            // A row whose scene is new encodes its picture (a millisecond or so).
            Self::NavigationImage(_) => 16,
            Self::BallGnn(_) | Self::BallPair(_) => 1,
        }
    }

    /// Whether it reads states of width `dim`.
    pub fn reads(&self, dim: usize) -> bool {
        match self.dim() {
            Some(d) => d == dim,
            None => dim > 0 && dim.is_multiple_of(BALL_WIDTH),
        }
    }

    /// The width of its output for states of width `dim` (which it must read).
    pub fn output_dim(&self, dim: usize) -> usize {
        match self {
            Self::Navigation(net) => net.agent_dim(),
            Self::NavigationImage(_) => 2,
            Self::BallGnn(_) | Self::BallPair(_) => 2 * (dim / BALL_WIDTH),
        }
    }

    /// `∇ log p_t` of `batch` states of width `dim` (row-major) into `out`
    /// (`batch × output_dim(dim)`); each row is computed the same way whatever the batch.
    pub fn evaluate(
        &self,
        states: &[f32],
        batch: usize,
        dim: usize,
        out: &mut [f32],
        scratch: &mut NetworkScratch,
    ) -> Result<(), NetworkError> {
        if !self.reads(dim) || states.len() < batch * dim {
            return Err(NetworkError::State(format!(
                "the network cannot read {batch} states of width {dim}"
            )));
        }
        match self {
            Self::Navigation(net) => {
                net.evaluate(states, batch, out, &mut scratch.navigation);
                Ok(())
            }
            Self::NavigationImage(net) => net.evaluate(states, batch, out, &mut scratch.images),
            // One row runs on one thread: spreading a row's nodes over rayon's threads was
            // slower at B = 1 (waking the pool for each layer costs more than it saves).
            Self::BallGnn(net) => {
                net.evaluate(states, batch, dim / BALL_WIDTH, out, &mut scratch.balls)
            }
            Self::BallPair(net) => {
                net.evaluate(states, batch, dim / BALL_WIDTH, out, &mut scratch.balls)
            }
        }
    }
}

/// `NavigationScoreNet`'s settings from the layout and the resolved options
/// (`NavigationScoreNet.options()` and `from_layout` in python/dualgf/fields/networks.py).
fn navigation_spec(
    meta: &FieldMetadata,
    t: f32,
    sigma: f32,
) -> Result<NavigationMlpSpec, NetworkError> {
    let bad = |m: String| NetworkError::File(format!("navigation layout {:?}: {m}", meta.layout));
    let segments = meta.segments()?;
    let (first, rest) = segments.split_first().ok_or_else(|| bad("empty".into()))?;
    if !first.agent || first.width != meta.agent_dim {
        return Err(bad("needs one leading agent segment".into()));
    }
    let agent_dim = first.width;
    let (goal_dim, obstacles) = match rest.split_first() {
        Some((goal, others)) if goal.name == "goal" => (goal.width, others),
        _ => (0, rest),
    };
    for (i, segment) in obstacles.iter().enumerate() {
        if segment.agent
            || segment.name != format!("obstacle{i}")
            || segment.width != obstacles[0].width
        {
            return Err(bad(format!(
                "segment {:?} is not obstacle{i} of the first obstacle's width",
                segment.name
            )));
        }
    }
    let num_obstacles = obstacles.len();
    let obstacle_dim = obstacles.first().map_or(0, |s| s.width);
    let to_f32 = |v: [f64; 2]| [v[0] as f32, v[1] as f32];
    let gate_width = meta.option_f64("gate_width")? as f32;
    Ok(NavigationMlpSpec {
        agent_dim,
        goal_dim,
        num_obstacles,
        obstacle_dim,
        goal_relative: goal_dim == agent_dim,
        obstacle_frame: num_obstacles > 0 && agent_dim == 2 && obstacle_dim >= 4,
        box_half_side: meta.option_floats::<2>("box_half_side")?.map(to_f32),
        boundary_gate: meta
            .option_floats::<2>("boundary_gate")?
            .map(|[radius, extent]| [radius as f32, extent as f32, gate_width]),
        goal_skip: meta.option_bool("goal_skip")?,
        // In the module: `float(posterior_gate) ** 2` in double precision.
        target_variance: meta
            .option_optional_f64("posterior_gate")?
            .map(|std| (std * std) as f32),
        posterior_inputs: meta.option_bool("posterior_inputs")?,
        t,
        sigma,
        std_eps: STD_EPS,
    })
}

/// A ball layout is `*ball<i>:2,class<i>:1` for i = 0..N-1 (`parse_ball_layout`).
fn check_ball_layout(meta: &FieldMetadata) -> Result<(), NetworkError> {
    let segments = meta.segments()?;
    let fits = segments.len() % 2 == 0
        && !segments.is_empty()
        && segments.chunks_exact(2).enumerate().all(|(i, pair)| {
            pair[0].agent
                && pair[0].name == format!("ball{i}")
                && pair[0].width == 2
                && !pair[1].agent
                && pair[1].name == format!("class{i}")
                && pair[1].width == 1
        });
    if fits {
        Ok(())
    } else {
        Err(NetworkError::File(format!(
            "ball layout {:?} is not '*ball<i>:2,class<i>:1' for i = 0..N-1",
            meta.layout
        )))
    }
}

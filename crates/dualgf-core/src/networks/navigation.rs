//! `NavigationScoreNet` (python/dualgf/fields/networks.py) evaluated natively.
//!
//! The same computation, in the same order of layers, read top to bottom:
//!
//! ```text
//! f_t   = SiLU(Linear(sin, cos(2π t W)))                 constant at the planner's t
//! f_a   = MLP_a(s_a)
//! f_g   = MLP_g([g, g − s_a])                             target network only
//! h_i   = MLP_o([o_i, s_a − p_i, |s_a − p_i|, R_iᵀ(s_a − p_i), [e_i, |e_i|], f_t])
//!                                                         per obstacle; e_i: box offset
//! Φ     = (MLP_f([f_a, f_t, f_g, Σ_i h_i, max_i h_i]) γ_m + k (g − s_a)) · γ / (σ(t) + ε)
//! k     = Linear(f_t)                                     goal-skip network only; else 0
//! γ     = exp(−½ (d(s_a) / (c σ(t)))²)                    gated network only; else 1
//! γ_m   = exp(−½ (d(m) / (c τ))²)                         posterior-gated target only; else 1
//! m     = (σ(t)² g + σ_tar² s_a) / v,  τ² = σ_tar² σ(t)² / v,  v = σ_tar² + σ(t)²
//! ```
//!
//! `d(x)` is the distance of `x` to the agent centre's free space's nearest boundary (the
//! boxes less the agent radius, the edge of the square it may occupy), 0 outside it. A
//! posterior-gated target takes `γ_m` in place of `γ`; one that also reads the posterior
//! mean (`posterior_inputs`) has `m` in place of `s_a` in `f_a` and `h_i`, and no `f_g`.
//!
//! Because t is fixed, `f_t` is computed once and its columns of the two layers that read
//! it are folded into their biases ([`Dense::with_inputs_fixed`]).

use super::dense::{Dense, silu_in_place};
use super::{NetworkError, Parameters};

/// Rows evaluated together: large enough to reuse each weight load across rows, small
/// enough for the scratch to stay in L1/L2.
const ROWS_PER_CHUNK: usize = 16;

/// Under the square root of the box distance feature (`BOX_DISTANCE_EPS` of
/// python/dualgf/fields/constants.py).
const BOX_DISTANCE_EPS: f32 = 1e-12;

/// The architecture's settings (the TorchScript module's constants).
#[derive(Debug, Clone, PartialEq)]
pub struct NavigationMlpSpec {
    /// d_a, the agent part's width (the leading entries of the state).
    pub agent_dim: usize,
    /// d_g, the goal's width after the agent (0: no goal).
    pub goal_dim: usize,
    /// N, the number of obstacle blocks after the goal.
    pub num_obstacles: usize,
    /// w, the width of one obstacle block (its position first).
    pub obstacle_dim: usize,
    /// The goal encoder reads `[g, g − s_a]` (the goal has the agent's width).
    pub goal_relative: bool,
    /// The obstacle encoder also reads the agent in the obstacle's frame (`sin, cos` yaw
    /// after its position).
    pub obstacle_frame: bool,
    /// `Some([base, slope])`: the obstacle is a square of half side `base + slope · o[4]`,
    /// and the encoder also reads the agent's offset from the square's nearest point
    /// (world frame) and its length (the `navigation-box-mlp` network).
    pub box_half_side: Option<[f32; 2]>,
    /// `Some([agent_radius, free_half_extent, c])`: the output is multiplied by the boundary
    /// gate `exp(−½ (d / (c σ(t)))²)` (the `navigation-gated-mlp` network; needs
    /// `box_half_side`).
    pub boundary_gate: Option<[f32; 3]>,
    /// The output gains `k(t) · (g − s_a)`, `k = Linear(f_t)` (`goal_gain`; the
    /// `navigation-goal-mlp` target network; needs a relative goal).
    pub goal_skip: bool,
    /// `Some(σ_tar²)`: the boundary gate reads the posterior mean `m` over the width `c τ`
    /// and multiplies the MLP's output only, before the goal skip (the
    /// `navigation-posterior-gated-mlp` target; needs `boundary_gate` and `goal_skip`).
    pub target_variance: Option<f32>,
    /// The MLP reads the posterior mean `m` in place of the agent (its encoder and the
    /// obstacle features; the `navigation-posterior-mlp` target, which has no goal encoder;
    /// needs `target_variance`).
    pub posterior_inputs: bool,
    /// The noise level t the field is read at.
    pub t: f32,
    /// σ of the VE-SDE.
    pub sigma: f32,
    /// Added to σ(t) before dividing the output by it.
    pub std_eps: f32,
}

impl NavigationMlpSpec {
    /// The state width `d_a + d_g + N·w`.
    pub fn dim(&self) -> usize {
        self.agent_dim + self.goal_dim + self.num_obstacles * self.obstacle_dim
    }

    fn obstacle_features(&self) -> usize {
        self.obstacle_dim
            + self.agent_dim
            + 1
            + if self.obstacle_frame { 2 } else { 0 }
            + if self.box_half_side.is_some() { 3 } else { 0 }
    }
}

/// A two- or three-layer SiLU MLP (no activation after the last layer).
#[derive(Debug, Clone)]
struct Mlp {
    layers: Vec<Dense>,
}

impl Mlp {
    fn load(
        params: &Parameters,
        prefix: &str,
        shapes: &[(usize, usize)],
    ) -> Result<Self, NetworkError> {
        let layers = shapes
            .iter()
            .enumerate()
            .map(|(i, &(outputs, inputs))| {
                // nn.Sequential(Linear, SiLU, Linear, ...): linear layers at even indices.
                let name = format!("{prefix}.{}", 2 * i);
                let w = params.get(&format!("{name}.weight"), &[outputs, inputs])?;
                let b = params.get(&format!("{name}.bias"), &[outputs])?;
                Ok(Dense::from_torch(w, b, outputs, inputs))
            })
            .collect::<Result<_, NetworkError>>()?;
        Ok(Mlp { layers })
    }

    /// `x` (`rows × inputs`) through every layer into `out`; `a`, `b` are scratch.
    fn forward(&self, x: &[f32], rows: usize, out: &mut [f32], a: &mut Vec<f32>, b: &mut Vec<f32>) {
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            let input: &[f32] = if i == 0 { x } else { a };
            if i == last {
                layer.forward(input, rows, out);
            } else {
                grow(b, rows * layer.outputs());
                layer.forward(input, rows, b);
                silu_in_place(&mut b[..rows * layer.outputs()]);
                std::mem::swap(a, b);
            }
        }
    }
}

fn grow(v: &mut Vec<f32>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// Reusable buffers for [`NavigationMlp::evaluate`]; one per thread.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    agent_in: Vec<f32>,
    goal_in: Vec<f32>,
    obstacle_in: Vec<f32>,
    obstacle_out: Vec<f32>,
    fused: Vec<f32>,
    feature: Vec<f32>,
    /// Per row, the distance of the point the MLP reads (the agent, or m) to its nearest box
    /// (the gates').
    nearest_box: Vec<f32>,
    /// Per row, the point the MLP reads: the agent, or the posterior mean.
    query: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
}

/// The network, ready to evaluate: `states (B × d) → ∇_{s_a} log p_t (B × d_a)`.
#[derive(Debug, Clone)]
pub struct NavigationMlp {
    spec: NavigationMlpSpec,
    hidden: usize,
    agent: Mlp,
    goal: Option<Mlp>,
    obstacle: Option<Mlp>,
    fusion: Mlp,
    /// σ(t) + ε, the output's divisor.
    divisor: f32,
    /// σ(t), the gate's scale.
    std: f32,
    /// `k(t)` of the goal skip (constant at the fixed t), if on.
    goal_gain: Option<f32>,
    /// The posterior gate's `m = w_g g + w_a s_a` and `τ`, `[w_g, w_a, τ]`, if on.
    posterior: Option<[f32; 3]>,
}

impl NavigationMlp {
    /// The network of `spec` from its PyTorch parameters (`state_dict` names).
    pub fn new(spec: NavigationMlpSpec, params: &Parameters) -> Result<Self, NetworkError> {
        let invalid = |m: String| Err(NetworkError::Invalid(m));
        if spec.agent_dim == 0 {
            return invalid("agent_dim must be at least 1".into());
        }
        if spec.goal_relative && spec.goal_dim != spec.agent_dim {
            return invalid(format!(
                "a relative goal needs goal_dim == agent_dim, got {} and {}",
                spec.goal_dim, spec.agent_dim
            ));
        }
        if spec.num_obstacles > 0 && spec.obstacle_dim < spec.agent_dim {
            return invalid(format!(
                "obstacle_dim ({}) must be >= agent_dim ({})",
                spec.obstacle_dim, spec.agent_dim
            ));
        }
        if spec.obstacle_frame && (spec.agent_dim != 2 || spec.obstacle_dim < 4) {
            return invalid("the obstacle frame needs agent_dim 2 and obstacle_dim >= 4".into());
        }
        if let Some(half) = spec.box_half_side {
            if !spec.obstacle_frame || spec.obstacle_dim < 5 {
                return invalid("box offsets need the obstacle frame and obstacle_dim >= 5".into());
            }
            if !half.iter().all(|v| v.is_finite()) {
                return invalid(format!("box_half_side must be finite, got {half:?}"));
            }
        }
        if let Some(gate) = spec.boundary_gate {
            if spec.box_half_side.is_none() {
                return invalid("the boundary gate needs box offsets".into());
            }
            if !(gate.iter().all(|v| v.is_finite()) && gate[1] > 0.0 && gate[2] > 0.0) {
                return invalid(format!(
                    "boundary_gate must be finite with a positive extent and width, got {gate:?}"
                ));
            }
        }
        if spec.goal_skip && !spec.goal_relative {
            return invalid("the goal skip needs a relative goal (goal_dim == agent_dim)".into());
        }
        if let Some(variance) = spec.target_variance {
            if spec.boundary_gate.is_none() || !spec.goal_skip {
                return invalid(
                    "the posterior gate needs the boundary gate and the goal skip".into(),
                );
            }
            if !(variance.is_finite() && variance > 0.0) {
                return invalid(format!("target_variance must be positive, got {variance}"));
            }
        }
        if spec.posterior_inputs && spec.target_variance.is_none() {
            return invalid("posterior inputs need the posterior gate (target_variance)".into());
        }
        if !(spec.t.is_finite() && spec.t > 0.0 && spec.sigma.is_finite() && spec.sigma > 1.0) {
            return invalid(format!(
                "need t > 0 and sigma > 1, got t = {}, sigma = {}",
                spec.t, spec.sigma
            ));
        }
        let [hidden, first_in] = params
            .shape("agent_encoder.0.weight")?
            .try_into()
            .map_err(|_| NetworkError::Invalid("agent_encoder.0.weight must be a matrix".into()))?;
        if first_in != spec.agent_dim {
            return Err(NetworkError::Shape {
                name: "agent_encoder.0.weight".into(),
                expected: vec![hidden, spec.agent_dim],
                got: vec![hidden, first_in],
            });
        }
        let fourier = 2 * params.shape("time_embed.0.W")?.iter().product::<usize>();
        let f_t = time_features(&spec, params, fourier)?;
        let (h, da) = (hidden, spec.agent_dim);

        let agent = Mlp::load(params, "agent_encoder", &[(h, da), (h, h)])?;
        let goal = if params.contains("goal_encoder.0.weight") {
            let goal_in = if spec.goal_relative {
                2 * spec.goal_dim
            } else {
                spec.goal_dim
            };
            Some(Mlp::load(params, "goal_encoder", &[(h, goal_in), (h, h)])?)
        } else {
            None
        };
        if spec.posterior_inputs && goal.is_some() {
            return invalid("a network that reads the posterior mean has no goal encoder".into());
        }
        let obstacle = if spec.num_obstacles > 0 {
            let features = spec.obstacle_features();
            let mut mlp = Mlp::load(
                params,
                "obstacle_encoder",
                &[(h, features + fourier), (h, h), (h, h)],
            )?;
            mlp.layers[0] = mlp.layers[0].with_inputs_fixed(features, &f_t);
            Some(mlp)
        } else {
            None
        };
        let fused =
            h + fourier + goal.as_ref().map_or(0, |_| h) + obstacle.as_ref().map_or(0, |_| 2 * h);
        let mut fusion = Mlp::load(params, "fusion", &[(h, fused), (h, h), (da, h)])?;
        // Fusion input order (networks.py): [f_a, f_t, f_g?, Σh, max h].
        fusion.layers[0] = fusion.layers[0].with_inputs_fixed(h, &f_t);

        let goal_gain = if spec.goal_skip {
            let mut k = [0.0f32];
            Dense::from_torch(
                params.get("goal_gain.weight", &[1, fourier])?,
                params.get("goal_gain.bias", &[1])?,
                1,
                fourier,
            )
            .forward(&f_t, 1, &mut k);
            Some(k[0])
        } else {
            None
        };

        let log_sigma = f64::from(spec.sigma).ln();
        let std = ((2.0 * log_sigma * f64::from(spec.t)).exp_m1() / (2.0 * log_sigma)).sqrt();
        let divisor = std as f32 + spec.std_eps;
        let posterior = spec.target_variance.map(|target| {
            // In the f32 operations of the module: v = σ_tar² + σ(t)².
            let variance = (std as f32) * (std as f32);
            let total = target + variance;
            [
                variance / total,
                target / total,
                (target * variance / total).sqrt(),
            ]
        });
        Ok(NavigationMlp {
            spec,
            hidden,
            agent,
            goal,
            obstacle,
            fusion,
            divisor,
            std: std as f32,
            goal_gain,
            posterior,
        })
    }

    /// The settings.
    pub fn spec(&self) -> &NavigationMlpSpec {
        &self.spec
    }

    /// The state width d.
    pub fn dim(&self) -> usize {
        self.spec.dim()
    }

    /// The output width d_a.
    pub fn agent_dim(&self) -> usize {
        self.spec.agent_dim
    }

    /// Evaluates `batch` rows of `states` (`batch × d`) into `out` (`batch × d_a`).
    pub fn evaluate(&self, states: &[f32], batch: usize, out: &mut [f32], scratch: &mut Scratch) {
        let (d, da) = (self.dim(), self.spec.agent_dim);
        for (s, o) in states[..batch * d]
            .chunks(ROWS_PER_CHUNK * d)
            .zip(out[..batch * da].chunks_mut(ROWS_PER_CHUNK * da))
        {
            self.evaluate_chunk(s, s.len() / d, o, scratch);
        }
    }

    fn evaluate_chunk(&self, states: &[f32], rows: usize, out: &mut [f32], sc: &mut Scratch) {
        let sp = &self.spec;
        let (d, da, h) = (sp.dim(), sp.agent_dim, self.hidden);
        let width =
            h * (1 + usize::from(self.goal.is_some()) + 2 * usize::from(self.obstacle.is_some()));
        grow(&mut sc.fused, rows * width);
        grow(&mut sc.feature, rows * h);
        let Scratch {
            agent_in,
            goal_in,
            obstacle_in,
            obstacle_out,
            fused,
            feature,
            nearest_box,
            query,
            a,
            b,
        } = sc;

        // Each feature lands in its columns of `fused`, row by row.
        let mut column = 0;
        let mut place = |feature: &[f32], width_of: usize, fused: &mut [f32]| {
            for r in 0..rows {
                fused[r * width + column..][..width_of]
                    .copy_from_slice(&feature[r * width_of..][..width_of]);
            }
            column += width_of;
        };

        // f_a.
        query.clear();
        for s in states.chunks_exact(d) {
            match self.posterior {
                Some([w_goal, w_agent, _]) if sp.posterior_inputs => {
                    query.extend((0..da).map(|j| w_goal * s[da + j] + w_agent * s[j]));
                }
                _ => query.extend_from_slice(&s[..da]),
            }
        }
        agent_in.clear();
        agent_in.extend_from_slice(query);
        self.agent.forward(agent_in, rows, feature, a, b);
        place(feature, h, fused);

        // f_g: [g, g − s_a] or g.
        if let Some(goal) = &self.goal {
            let dg = sp.goal_dim;
            let per = if sp.goal_relative { 2 * dg } else { dg };
            goal_in.clear();
            for s in states.chunks_exact(d) {
                let (agent, g) = (&s[..da], &s[da..da + dg]);
                goal_in.extend_from_slice(g);
                if sp.goal_relative {
                    goal_in.extend(g.iter().zip(agent.iter()).map(|(g, a)| g - a));
                }
            }
            debug_assert_eq!(goal_in.len(), rows * per);
            goal.forward(goal_in, rows, feature, a, b);
            place(feature, h, fused);
        }

        // h_i per obstacle, pooled by sum and max; each row's nearest box on the way.
        nearest_box.clear();
        nearest_box.resize(rows, f32::INFINITY);
        if let Some(obstacle) = &self.obstacle {
            let (n, w) = (sp.num_obstacles, sp.obstacle_dim);
            let start = da + sp.goal_dim;
            obstacle_in.clear();
            for ((s, agent), nearest) in states
                .chunks_exact(d)
                .zip(query.chunks_exact(da))
                .zip(nearest_box.iter_mut())
            {
                for o in s[start..start + n * w].chunks_exact(w) {
                    obstacle_in.extend_from_slice(o);
                    let rel_start = obstacle_in.len();
                    obstacle_in.extend(agent.iter().zip(&o[..da]).map(|(a, p)| a - p));
                    let rel = &obstacle_in[rel_start..];
                    let norm = rel.iter().map(|r| r * r).sum::<f32>().sqrt();
                    let (rx, ry) = (rel[0], rel.get(1).copied().unwrap_or(0.0));
                    obstacle_in.push(norm);
                    if sp.obstacle_frame {
                        let (sin, cos) = (o[2], o[3]);
                        let (bx, by) = in_box_frame(rx, ry, sin, cos);
                        obstacle_in.push(bx);
                        obstacle_in.push(by);
                        if let Some([base, slope]) = sp.box_half_side {
                            let (ex, ey) = box_offset(bx, by, base + slope * o[4]);
                            let squared = ex * ex + ey * ey;
                            obstacle_in.push(cos * ex - sin * ey);
                            obstacle_in.push(sin * ex + cos * ey);
                            obstacle_in.push((squared + BOX_DISTANCE_EPS).sqrt());
                            *nearest = nearest.min(squared.sqrt());
                        }
                    }
                }
            }
            grow(obstacle_out, rows * n * h);
            obstacle.forward(obstacle_in, rows * n, obstacle_out, a, b);
            for pooled_max in [false, true] {
                for r in 0..rows {
                    let dest = &mut feature[r * h..][..h];
                    dest.copy_from_slice(&obstacle_out[r * n * h..][..h]);
                    for i in 1..n {
                        let hi = &obstacle_out[(r * n + i) * h..][..h];
                        for (acc, v) in dest.iter_mut().zip(hi) {
                            *acc = if pooled_max { acc.max(*v) } else { *acc + v };
                        }
                    }
                }
                place(feature, h, fused);
            }
        }

        self.fusion.forward(fused, rows, out, a, b);
        if let (Some([w_goal, w_agent, tau]), Some([radius, extent, width])) =
            (self.posterior, sp.boundary_gate)
        {
            // A gate has box features, so a 2-D agent (checked in `new`).
            for ((s, o), to_box) in states
                .chunks_exact(d)
                .zip(out.chunks_exact_mut(da))
                .zip(nearest_box.iter())
            {
                let mean = [0, 1].map(|j| w_goal * s[da + j] + w_agent * s[j]);
                // Reading m, the box features were m's: its nearest box is known.
                let clearance = if sp.posterior_inputs {
                    free_clearance(&mean, *to_box, radius, extent)
                } else {
                    self.clearance_of(&mean, s, radius, extent)
                };
                let u = clearance / (width * tau);
                let gate = (-0.5 * u * u).exp();
                o.iter_mut().for_each(|v| *v *= gate);
            }
        }
        if let Some(k) = self.goal_gain {
            for (s, o) in states.chunks_exact(d).zip(out.chunks_exact_mut(da)) {
                let (agent, g) = (&s[..da], &s[da..2 * da]);
                for ((o, g), a) in o.iter_mut().zip(g).zip(agent) {
                    *o += k * (g - a);
                }
            }
        }
        if let (Some([radius, extent, width]), None) = (sp.boundary_gate, self.posterior) {
            for ((s, o), to_box) in states
                .chunks_exact(d)
                .zip(out.chunks_exact_mut(da))
                .zip(nearest_box.iter())
            {
                let u = free_clearance(&s[..da], *to_box, radius, extent) / (width * self.std);
                let gate = (-0.5 * u * u).exp();
                o.iter_mut().for_each(|v| *v *= gate);
            }
        }
        out[..rows * da].iter_mut().for_each(|v| *v /= self.divisor);
    }

    /// The gate's `d` for one state, box by box (the evaluation takes the box distances
    /// from the features it computes anyway): a reference for the tests.
    #[cfg(test)]
    fn clearance(&self, state: &[f32], radius: f32, extent: f32) -> f32 {
        self.clearance_of(&state[..self.spec.agent_dim], state, radius, extent)
    }

    /// `d(point)` among the boxes of `state`, box by box.
    fn clearance_of(&self, point: &[f32], state: &[f32], radius: f32, extent: f32) -> f32 {
        let sp = &self.spec;
        let [base, slope] = sp.box_half_side.expect("a gated network has box features");
        let start = sp.agent_dim + sp.goal_dim;
        let obstacles = &state[start..start + sp.num_obstacles * sp.obstacle_dim];
        let to_box = obstacles
            .chunks_exact(sp.obstacle_dim)
            .map(|o| {
                let (bx, by) = in_box_frame(point[0] - o[0], point[1] - o[1], o[2], o[3]);
                let (ex, ey) = box_offset(bx, by, base + slope * o[4]);
                (ex * ex + ey * ey).sqrt()
            })
            .fold(f32::INFINITY, f32::min);
        free_clearance(point, to_box, radius, extent)
    }
}

/// The agent's offset `(rx, ry)` from an obstacle, in the frame of its yaw `(sin, cos)`.
fn in_box_frame(rx: f32, ry: f32, sin: f32, cos: f32) -> (f32, f32) {
    (cos * rx + sin * ry, cos * ry - sin * rx)
}

/// The offset from the nearest point of a square of half side `half` to `(bx, by)`, both in
/// the square's frame (zero inside it).
fn box_offset(bx: f32, by: f32, half: f32) -> (f32, f32) {
    (
        sign(bx) * (bx.abs() - half).max(0.0),
        sign(by) * (by.abs() - half).max(0.0),
    )
}

/// The boundary gate's `d`: the distance `to_box` to the nearest box less `radius`, or to the
/// edge of `|x_k| ≤ extent`, whichever is smaller; 0 outside the free space.
fn free_clearance(agent: &[f32], to_box: f32, radius: f32, extent: f32) -> f32 {
    let to_wall = agent
        .iter()
        .map(|a| extent - a.abs())
        .fold(f32::INFINITY, f32::min);
    (to_box - radius).min(to_wall).max(0.0)
}

/// torch.sign: 0 at 0 (`f32::signum` gives 1 there).
fn sign(x: f32) -> f32 {
    if x == 0.0 { 0.0 } else { x.signum() }
}

/// `f_t = SiLU(Linear([sin(2π t W), cos(2π t W)]))`, in the f32 operations of the module.
fn time_features(
    spec: &NavigationMlpSpec,
    params: &Parameters,
    fourier: usize,
) -> Result<Vec<f32>, NetworkError> {
    let w = params.get("time_embed.0.W", &[fourier / 2])?;
    let angle: Vec<f32> = w
        .iter()
        .map(|w| spec.t * w * (2.0 * std::f32::consts::PI))
        .collect();
    let features: Vec<f32> = angle
        .iter()
        .map(|a| a.sin())
        .chain(angle.iter().map(|a| a.cos()))
        .collect();
    let linear = Dense::from_torch(
        params.get("time_embed.1.weight", &[fourier, fourier])?,
        params.get("time_embed.1.bias", &[fourier])?,
        fourier,
        fourier,
    );
    let mut f_t = vec![0.0; fourier];
    linear.forward(&features, 1, &mut f_t);
    silu_in_place(&mut f_t);
    Ok(f_t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> NavigationMlpSpec {
        NavigationMlpSpec {
            agent_dim: 2,
            goal_dim: 2,
            num_obstacles: 3,
            obstacle_dim: 5,
            goal_relative: true,
            obstacle_frame: true,
            box_half_side: None,
            boundary_gate: None,
            goal_skip: false,
            target_variance: None,
            posterior_inputs: false,
            t: 0.01,
            sigma: 25.0,
            std_eps: 1e-7,
        }
    }

    /// Parameters of the right shapes with deterministic values of ±0.2.
    /// [`spec`] with boxes of half side 0.2.
    fn boxed_spec() -> NavigationMlpSpec {
        NavigationMlpSpec {
            box_half_side: Some([0.2, 0.0]),
            ..spec()
        }
    }

    fn params(spec: &NavigationMlpSpec, hidden: usize, fourier: usize) -> Parameters {
        let mut state = 7u32;
        let mut values = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| {
                    state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    ((state >> 8) as f32 / (1 << 24) as f32 - 0.5) * 0.4
                })
                .collect()
        };
        let mut p = Parameters::new();
        let mut linear = |p: &mut Parameters, name: &str, o: usize, i: usize| {
            p.insert(format!("{name}.weight"), vec![o, i], values(o * i))
                .unwrap();
            p.insert(format!("{name}.bias"), vec![o], values(o))
                .unwrap();
        };
        let h = hidden;
        linear(&mut p, "time_embed.1", fourier, fourier);
        linear(&mut p, "agent_encoder.0", h, spec.agent_dim);
        linear(&mut p, "agent_encoder.2", h, h);
        linear(&mut p, "goal_encoder.0", h, 2 * spec.goal_dim);
        linear(&mut p, "goal_encoder.2", h, h);
        linear(
            &mut p,
            "obstacle_encoder.0",
            h,
            spec.obstacle_features() + fourier,
        );
        linear(&mut p, "obstacle_encoder.2", h, h);
        linear(&mut p, "obstacle_encoder.4", h, h);
        linear(&mut p, "fusion.0", h, 4 * h + fourier);
        linear(&mut p, "fusion.2", h, h);
        linear(&mut p, "fusion.4", spec.agent_dim, h);
        let w: Vec<f32> = (0..fourier / 2).map(|k| k as f32 * 3.0 - 20.0).collect();
        p.insert("time_embed.0.W", vec![fourier / 2], w).unwrap();
        p
    }

    #[test]
    fn a_row_gives_the_same_bits_alone_and_in_any_batch() {
        let spec = spec();
        let net = NavigationMlp::new(spec.clone(), &params(&spec, 32, 8)).unwrap();
        let d = net.dim();
        let batch = 37;
        let states: Vec<f32> = (0..batch * d)
            .map(|k| ((k * 37) % 101) as f32 / 50.0 - 1.0)
            .collect();
        let mut all = vec![0.0; batch * 2];
        net.evaluate(&states, batch, &mut all, &mut Scratch::default());
        assert!(all.iter().all(|v| v.is_finite()) && all.iter().any(|v| *v != 0.0));
        for row in [0, 5, 16, 36] {
            let mut one = [0.0; 2];
            net.evaluate(
                &states[row * d..(row + 1) * d],
                1,
                &mut one,
                &mut Scratch::default(),
            );
            assert_eq!(one, [all[2 * row], all[2 * row + 1]], "row {row}");
        }
    }

    #[test]
    fn box_offsets_widen_the_obstacle_input_and_are_checked() {
        let boxed = NavigationMlpSpec {
            box_half_side: Some([0.18, 0.09]),
            ..spec()
        };
        assert_eq!(boxed.obstacle_features(), spec().obstacle_features() + 3);
        let net = NavigationMlp::new(boxed.clone(), &params(&boxed, 16, 8)).unwrap();
        let d = net.dim();
        let states: Vec<f32> = (0..4 * d)
            .map(|k| ((k * 29) % 97) as f32 / 48.0 - 1.0)
            .collect();
        let mut out = vec![0.0; 8];
        net.evaluate(&states, 4, &mut out, &mut Scratch::default());
        assert!(out.iter().all(|v| v.is_finite()));
        // The plain network's parameters do not fit, and the features need the box frame.
        assert!(NavigationMlp::new(boxed.clone(), &params(&spec(), 16, 8)).is_err());
        let frameless = NavigationMlpSpec {
            obstacle_frame: false,
            ..boxed.clone()
        };
        assert!(NavigationMlp::new(frameless, &params(&boxed, 16, 8)).is_err());
        let nan = NavigationMlpSpec {
            box_half_side: Some([f32::NAN, 0.1]),
            ..boxed
        };
        assert!(NavigationMlp::new(nan, &params(&spec(), 16, 8)).is_err());
    }

    #[test]
    fn the_gate_reads_the_nearest_boundary_and_scales_the_output() {
        let boxed = boxed_spec();
        let gated = NavigationMlpSpec {
            boundary_gate: Some([0.1, 1.0, 1.5]),
            ..boxed.clone()
        };
        let p = params(&boxed, 16, 8);
        let (plain, net) = (
            NavigationMlp::new(boxed, &p).unwrap(),
            NavigationMlp::new(gated.clone(), &p).unwrap(),
        );
        // Boxes of half side 0.2: one at (0.5, 0) turned by 90°, two far away.
        let far = [5.0, 5.0, 0.0, 1.0, 0.0];
        let state = |x: f32, y: f32| -> Vec<f32> {
            let mut s = vec![x, y, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0];
            s.extend(far.iter().chain(&far));
            s
        };
        // Beside the box's face: 0.5 − 0.2 − 0.15 = 0.15 from it, less the radius.
        assert!((net.clearance(&state(0.15, 0.0), 0.1, 1.0) - 0.05).abs() < 1e-6);
        // Nearer the wall at x = −1 than the box: 1 − 0.95.
        assert!((net.clearance(&state(-0.95, 0.0), 0.1, 1.0) - 0.05).abs() < 1e-6);
        // Off the box's corner (0.7, 0.2): 0.1 · √2 − 0.1; inside the box: 0.
        let corner = net.clearance(&state(0.8, 0.3), 0.1, 1.0);
        assert!((corner - (0.02f32.sqrt() - 0.1)).abs() < 1e-6);
        assert_eq!(net.clearance(&state(0.5, 0.1), 0.1, 1.0), 0.0);
        let x = state(0.0, 0.6);
        let (mut gated_out, mut plain_out) = ([0.0; 2], [0.0; 2]);
        net.evaluate(&x, 1, &mut gated_out, &mut Scratch::default());
        plain.evaluate(&x, 1, &mut plain_out, &mut Scratch::default());
        let u = net.clearance(&x, 0.1, 1.0) / (1.5 * net.std);
        for (g, p) in gated_out.iter().zip(plain_out) {
            assert!((g - p * (-0.5 * u * u).exp()).abs() <= 1e-6 * p.abs().max(1.0));
        }
        for bad in [[0.1, 0.0, 1.5], [0.1, 1.0, 0.0], [f32::NAN, 1.0, 1.5]] {
            let spec = NavigationMlpSpec {
                boundary_gate: Some(bad),
                ..gated.clone()
            };
            assert!(NavigationMlp::new(spec, &p).is_err(), "{bad:?}");
        }
        let boxless = NavigationMlpSpec {
            box_half_side: None,
            ..gated
        };
        assert!(NavigationMlp::new(boxless, &params(&spec(), 16, 8)).is_err());
    }

    #[test]
    fn the_posterior_gate_reads_the_posterior_mean_and_scales_the_mlp_only() {
        let boxed = boxed_spec();
        let skipped = NavigationMlpSpec {
            goal_skip: true,
            ..boxed.clone()
        };
        let gated = NavigationMlpSpec {
            boundary_gate: Some([0.1, 1.0, 1.5]),
            target_variance: Some(0.01),
            ..skipped.clone()
        };
        let mut p = params(&boxed, 16, 8);
        p.insert("goal_gain.weight", vec![1, 8], vec![0.25; 8])
            .unwrap();
        p.insert("goal_gain.bias", vec![1], vec![-0.5]).unwrap();
        let (plain, with_skip, net) = (
            NavigationMlp::new(boxed, &p).unwrap(),
            NavigationMlp::new(skipped.clone(), &p).unwrap(),
            NavigationMlp::new(gated.clone(), &p).unwrap(),
        );
        let k = with_skip.goal_gain.unwrap();
        let far = [5.0, 5.0, 0.0, 1.0, 0.0];
        // The agent beside a box at (0.5, 0), the goal across the arena: m is in the open,
        // so the MLP's part is gated off and the field is the goal skip alone.
        let mut state = vec![0.2, 0.0, -0.6, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0];
        state.extend(far.iter().chain(&far));
        let (variance, target) = (net.std * net.std, 0.01f32);
        let m = [0, 1].map(|j| (variance * state[2 + j] + target * state[j]) / (target + variance));
        let tau = (target * variance / (target + variance)).sqrt();
        let u = net.clearance_of(&m, &state, 0.1, 1.0) / (1.5 * tau);
        let gate = (-0.5 * u * u).exp();
        assert!(gate < 1e-3, "{gate}");
        let (mut gated_out, mut plain_out) = ([0.0; 2], [0.0; 2]);
        net.evaluate(&state, 1, &mut gated_out, &mut Scratch::default());
        plain.evaluate(&state, 1, &mut plain_out, &mut Scratch::default());
        for j in 0..2 {
            let expected = plain_out[j] * gate + k * (state[2 + j] - state[j]) / net.divisor;
            let got = gated_out[j];
            assert!(
                (got - expected).abs() <= 1e-5 * expected.abs().max(1.0),
                "{got} {expected}"
            );
        }
        // With the goal beside the box too, m is near it and the MLP's part stays.
        state[2] = 0.2;
        let m = [0, 1].map(|j| (variance * state[2 + j] + target * state[j]) / (target + variance));
        let u = net.clearance_of(&m, &state, 0.1, 1.0) / (1.5 * tau);
        let gate = (-0.5 * u * u).exp();
        assert!(gate > 0.5, "{gate}");
        net.evaluate(&state, 1, &mut gated_out, &mut Scratch::default());
        plain.evaluate(&state, 1, &mut plain_out, &mut Scratch::default());
        for j in 0..2 {
            let expected = plain_out[j] * gate + k * (state[2 + j] - state[j]) / net.divisor;
            assert!((gated_out[j] - expected).abs() <= 1e-5 * expected.abs().max(1.0));
        }
        // Reading m: the MLP's part is the same for every (s_a, g) with the same m, and a
        // network that reads m has no goal encoder.
        let reads_m = NavigationMlpSpec {
            posterior_inputs: true,
            ..gated.clone()
        };
        let mut without_goal = Parameters::new();
        for name in p
            .names()
            .into_iter()
            .filter(|n| !n.starts_with("goal_encoder."))
        {
            let mut shape = p.shape(name).unwrap().to_vec();
            let mut data = p.get(name, &shape).unwrap().to_vec();
            if name == "fusion.0.weight" {
                // Its inputs [f_a (16), f_t (8), f_g (16), Σh, max h] lose f_g.
                let inputs = shape[1];
                data = data
                    .chunks_exact(inputs)
                    .flat_map(|row| row[..24].iter().chain(&row[40..]).copied())
                    .collect();
                shape[1] = inputs - 16;
            }
            without_goal.insert(name, shape, data).unwrap();
        }
        let err = NavigationMlp::new(reads_m.clone(), &p).unwrap_err();
        assert!(err.to_string().contains("no goal encoder"), "{err}");
        let m_net = NavigationMlp::new(reads_m, &without_goal).unwrap();
        let beyond_skip = |s: &[f32]| -> [f32; 2] {
            let mut o = [0.0; 2];
            m_net.evaluate(s, 1, &mut o, &mut Scratch::default());
            [0, 1].map(|j| o[j] * m_net.divisor - k * (s[2 + j] - s[j]))
        };
        let mut moved = state.clone();
        let shift = [0.03f32, -0.02];
        for j in 0..2 {
            moved[j] += shift[j];
            moved[2 + j] -= shift[j] * target / variance;
        }
        let (a, b) = (beyond_skip(&state), beyond_skip(&moved));
        for j in 0..2 {
            assert!(
                (a[j] - b[j]).abs() <= 1e-4 * a[j].abs().max(1.0),
                "{a:?} {b:?}"
            );
        }
        let no_gate = NavigationMlpSpec {
            target_variance: None,
            posterior_inputs: true,
            ..gated.clone()
        };
        assert!(NavigationMlp::new(no_gate, &without_goal).is_err());
        // Only with the boundary gate and the goal skip, and a positive variance.
        for bad in [
            NavigationMlpSpec {
                boundary_gate: None,
                ..gated.clone()
            },
            NavigationMlpSpec {
                goal_skip: false,
                ..gated.clone()
            },
            NavigationMlpSpec {
                target_variance: Some(0.0),
                ..gated.clone()
            },
        ] {
            assert!(NavigationMlp::new(bad, &p).is_err());
        }
    }

    #[test]
    fn the_goal_skip_adds_its_gain_times_the_goal_offset() {
        let skipped = NavigationMlpSpec {
            goal_skip: true,
            ..spec()
        };
        let mut p = params(&spec(), 16, 8);
        let plain = NavigationMlp::new(spec(), &p).unwrap();
        // Missing goal_gain parameters are named.
        let err = NavigationMlp::new(skipped.clone(), &p).unwrap_err();
        assert!(err.to_string().contains("goal_gain"), "{err}");
        p.insert("goal_gain.weight", vec![1, 8], vec![0.25; 8])
            .unwrap();
        p.insert("goal_gain.bias", vec![1], vec![-0.5]).unwrap();
        let net = NavigationMlp::new(skipped.clone(), &p).unwrap();
        // k = 0.25 Σ f_t − 0.5, from the same time features the network folds in.
        let f_t = time_features(&spec(), &p, 8).unwrap();
        let k = 0.25 * f_t.iter().sum::<f32>() - 0.5;
        let d = net.dim();
        let states: Vec<f32> = (0..3 * d)
            .map(|i| ((i * 29) % 17) as f32 / 8.0 - 1.0)
            .collect();
        let (mut with, mut without) = ([0.0; 6], [0.0; 6]);
        net.evaluate(&states, 3, &mut with, &mut Scratch::default());
        plain.evaluate(&states, 3, &mut without, &mut Scratch::default());
        for r in 0..3 {
            let s = &states[r * d..];
            for j in 0..2 {
                let expected = without[2 * r + j] + k * (s[2 + j] - s[j]) / net.divisor;
                assert!((with[2 * r + j] - expected).abs() <= 1e-5 * expected.abs().max(1.0));
            }
        }
        // Only with a relative goal.
        let absolute = NavigationMlpSpec {
            goal_relative: false,
            ..skipped
        };
        assert!(NavigationMlp::new(absolute, &p).is_err());
    }

    #[test]
    fn missing_or_misshapen_parameters_are_named() {
        let spec = spec();
        let mut p = params(&spec, 16, 8);
        p.insert("fusion.2.weight", vec![16, 15], vec![0.0; 240])
            .unwrap();
        let err = NavigationMlp::new(spec.clone(), &p).unwrap_err();
        assert!(err.to_string().contains("fusion.2.weight"), "{err}");

        let mut bare = Parameters::new();
        bare.insert("agent_encoder.0.weight", vec![16, 2], vec![0.0; 32])
            .unwrap();
        let err = NavigationMlp::new(spec.clone(), &bare).unwrap_err();
        assert!(matches!(err, NetworkError::Missing(_)), "{err}");

        let good = params(&spec, 16, 8);
        let bad = NavigationMlpSpec {
            goal_dim: 3,
            ..spec
        };
        assert!(NavigationMlp::new(bad, &good).is_err());
        assert!(
            Parameters::new()
                .insert("x", vec![2], vec![f32::NAN, 0.0])
                .is_err()
        );
    }
}

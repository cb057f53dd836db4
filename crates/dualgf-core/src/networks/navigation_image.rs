//! [`ImageNet`]: the image-conditioned Navigation score networks (`ImageScoreNet`,
//! `navigation-image` and `navigation-image-d4`, in
//! python/dualgf/families/navigation/image_networks.py; paper App. D.4), evaluated natively.
//!
//! Each state's scene is drawn by [`dualgf_sim::navigation::Renderer`] (the picture PyTorch
//! reads), encoded once by the three convolutions and kept by its condition (the state after
//! the agent, and after the goal for the support network): a planner's step then costs the
//! agent-conditioned head only,
//!
//! ```text
//! h = [v(O), f_a(s_a), f_t, local(O, s_a)],   Φ = head(h) / (σ(t) + ε),
//! ```
//!
//! `v` the image vector, `local` the three maps read bilinearly at the agent. The head's first
//! layer is split: the columns of `v` and of `f_t` (fixed at the planner's t) become a bias
//! per scene, computed with the encoding.
//!
//! The convolutions run as dense layers over gathered patches (im2col), so they use
//! [`Dense`]'s SIMD kernel; their outputs are channels last, the order the read-out needs.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use dualgf_sim::navigation::render::{
    IMAGE_BYTES, IMAGE_SIZE, Picture, Renderer, clearance_map, view_half_extent,
};
use dualgf_sim::navigation::{NavigationConfig, encoding};

use super::ball_gnn::{BallActivation, output_divisor, time_features};
use super::dense::{Dense, silu_in_place};
use super::{NetworkError, Parameters};

/// The settings an [`ImageNet`] is built with (`ImageScoreNet.options()`).
#[derive(Debug, Clone, PartialEq)]
pub struct ImageNetSpec {
    /// `true`: the target network (its picture shows the goal).
    pub target: bool,
    /// Metres per normalised unit of the agent's position.
    pub position_scale: f32,
    /// Whether the head reads the maps at the agent.
    pub local_features: bool,
    /// Whether the head is an MLP (ours) or one linear layer (D.4's).
    pub mlp_head: bool,
    /// Whether the input has the two coordinate channels.
    pub coordinates: bool,
    /// `[r, c]`: multiply the output by `exp(−(u/c)²/2)`, `u = max(d − r, 0)/σ(t)`, `d` the
    /// picture's clearance at the agent (metres; [`clearance_map`]), σ(t) in metres.
    pub boundary_gate: Option<[f32; 2]>,
    /// The noise level the field is read at.
    pub t: f32,
    /// σ of the VE-SDE.
    pub sigma: f32,
    /// Added to σ(t) before the division.
    pub std_eps: f32,
}

/// A convolution of stride 2 as a dense layer over patches.
#[derive(Debug, Clone)]
struct Conv {
    kernel: usize,
    padding: usize,
    in_channels: usize,
    layer: Dense,
}

impl Conv {
    fn load(
        params: &Parameters,
        name: &str,
        in_channels: usize,
        kernel: usize,
    ) -> Result<(Self, usize), NetworkError> {
        let shape = params.shape(&format!("{name}.weight"))?.to_vec();
        let out = *shape.first().unwrap_or(&0);
        let w = params.get(
            &format!("{name}.weight"),
            &[out, in_channels, kernel, kernel],
        )?;
        let b = params.get(&format!("{name}.bias"), &[out])?;
        let inputs = in_channels * kernel * kernel;
        let conv = Conv {
            kernel,
            padding: kernel / 2,
            in_channels,
            layer: Dense::from_torch(w, b, out, inputs),
        };
        Ok((conv, out))
    }

    /// `input` (side × side × in_channels, channels last) -> `out` (side/2 × side/2 ×
    /// out_channels), SiLU applied; `patches` is scratch.
    fn forward(&self, input: &[f32], side: usize, out: &mut [f32], patches: &mut Vec<f32>) {
        let (k, c) = (self.kernel, self.in_channels);
        let half = side / 2;
        let width = c * k * k;
        patches.clear();
        patches.resize(half * half * width, 0.0);
        for oy in 0..half {
            for ox in 0..half {
                let patch = &mut patches[(oy * half + ox) * width..][..width];
                for ky in 0..k {
                    let iy = (2 * oy + ky) as isize - self.padding as isize;
                    if iy < 0 || iy >= side as isize {
                        continue;
                    }
                    for kx in 0..k {
                        let ix = (2 * ox + kx) as isize - self.padding as isize;
                        if ix < 0 || ix >= side as isize {
                            continue;
                        }
                        let pixel = &input[(iy as usize * side + ix as usize) * c..][..c];
                        // PyTorch's weight order: [out][in][ky][kx].
                        for (ic, v) in pixel.iter().enumerate() {
                            patch[ic * k * k + ky * k + kx] = *v;
                        }
                    }
                }
            }
        }
        let rows = half * half;
        self.layer.forward(patches, rows, out);
        silu_in_place(&mut out[..rows * self.layer.outputs()]);
    }
}

/// One scene's encoding: the head's first-layer bias for it and the three maps (channels
/// last).
#[derive(Debug)]
struct SceneEncoding {
    bias: Vec<f32>,
    maps: [Vec<f32>; 3],
    /// The picture's clearance map (metres), for the gate; empty without one.
    clearance: Vec<f32>,
}

/// Scenes kept at most (ours: a planner's batch holds one scene per episode; the cache is
/// emptied when it would grow past this).
const CACHE_SCENES: usize = 8192;

/// An image-conditioned Navigation score network.
#[derive(Debug)]
pub struct ImageNet {
    spec: ImageNetSpec,
    dim: usize,
    condition_start: usize,
    renderer: Renderer,
    convs: [Conv; 3],
    channels: [usize; 3],
    /// `v(O)` from the last map, its columns in channels-last order.
    image_vector: Dense,
    /// The head's first-layer columns of `v`, with its bias and `f_t`'s columns folded in.
    scene_part: Dense,
    /// The head's first-layer columns of `f_a` and the local features, no bias.
    row_part: Dense,
    agent_embed: Dense,
    /// The head's later layers (none for D.4's linear head).
    rest: Vec<Dense>,
    to_grid: f32,
    /// σ(t) in normalised units.
    std: f32,
    divisor: f32,
    cache: Mutex<HashMap<Vec<u32>, Arc<SceneEncoding>>>,
}

impl Clone for ImageNet {
    fn clone(&self) -> Self {
        ImageNet {
            spec: self.spec.clone(),
            dim: self.dim,
            condition_start: self.condition_start,
            renderer: self.renderer.clone(),
            convs: self.convs.clone(),
            channels: self.channels,
            image_vector: self.image_vector.clone(),
            scene_part: self.scene_part.clone(),
            row_part: self.row_part.clone(),
            agent_embed: self.agent_embed.clone(),
            rest: self.rest.clone(),
            to_grid: self.to_grid,
            std: self.std,
            divisor: self.divisor,
            cache: Mutex::new(HashMap::new()),
        }
    }
}

fn dense(params: &Parameters, name: &str) -> Result<Dense, NetworkError> {
    let shape = params.shape(&format!("{name}.weight"))?.to_vec();
    let [outputs, inputs] = shape[..] else {
        return Err(NetworkError::Invalid(format!(
            "{name}.weight must be a matrix"
        )));
    };
    Ok(Dense::from_torch(
        params.get(&format!("{name}.weight"), &[outputs, inputs])?,
        params.get(&format!("{name}.bias"), &[outputs])?,
        outputs,
        inputs,
    ))
}

/// `weight`'s columns `columns` (a PyTorch `[outputs, inputs]` matrix) as a new matrix.
fn columns(weight: &[f32], outputs: usize, inputs: usize, columns: &[usize]) -> Vec<f32> {
    let mut out = Vec::with_capacity(outputs * columns.len());
    for o in 0..outputs {
        out.extend(columns.iter().map(|&c| weight[o * inputs + c]));
    }
    out
}

impl ImageNet {
    /// The network for states of the default Navigation configuration with the weights
    /// `params` (PyTorch names).
    pub fn new(spec: ImageNetSpec, params: &Parameters) -> Result<Self, NetworkError> {
        if !(spec.t.is_finite() && spec.t > 0.0 && spec.sigma.is_finite() && spec.sigma > 1.0) {
            return Err(NetworkError::Invalid(format!(
                "need t > 0 and sigma > 1, got t = {}, sigma = {}",
                spec.t, spec.sigma
            )));
        }
        if !(spec.position_scale.is_finite() && spec.position_scale > 0.0) {
            return Err(NetworkError::Invalid(format!(
                "position_scale must be positive, got {}",
                spec.position_scale
            )));
        }
        if let Some([radius, width]) = spec.boundary_gate
            && !(radius.is_finite() && radius >= 0.0 && width.is_finite() && width > 0.0)
        {
            return Err(NetworkError::Invalid(format!(
                "boundary_gate must be [radius >= 0, width > 0], got [{radius}, {width}]"
            )));
        }
        let config = NavigationConfig::default();
        let dim = encoding::layout(&config).dim();
        let in0 = 3 + if spec.coordinates { 2 } else { 0 };
        let (c1_conv, c1) = Conv::load(params, "conv1", in0, 5)?;
        let (c2_conv, c2) = Conv::load(params, "conv2", c1, 5)?;
        let (c3_conv, c3) = Conv::load(params, "conv3", c2, 3)?;
        let side = IMAGE_SIZE / 8;
        let vector_shape = params.shape("image_vector.weight")?.to_vec();
        let hidden = vector_shape[0];
        let flat = c3 * side * side;
        let w = params.get("image_vector.weight", &[hidden, flat])?;
        // PyTorch flattens [C, h, w]; the maps here are [h, w, C].
        let order: Vec<usize> = (0..side * side)
            .flat_map(|p| (0..c3).map(move |c| c * side * side + p))
            .collect();
        let image_vector = Dense::from_torch(
            &columns(w, hidden, flat, &order),
            params.get("image_vector.bias", &[hidden])?,
            hidden,
            flat,
        );
        let agent_embed = dense(params, "agent_embed.0")?;
        if agent_embed.inputs() != 2 || agent_embed.outputs() != hidden {
            return Err(NetworkError::Invalid(
                "agent_embed.0 must map 2 -> hidden".into(),
            ));
        }
        let f_t = time_features(params, spec.t, BallActivation::Silu)?;
        if f_t.len() != hidden {
            return Err(NetworkError::Invalid(
                "time_embed must map to the hidden width".into(),
            ));
        }
        let local = if spec.local_features { c1 + c2 + c3 } else { 0 };
        let width = 3 * hidden + local;
        let first = if spec.mlp_head { hidden } else { 2 };
        let w0 = params.get("head.0.weight", &[first, width])?;
        let b0 = params.get("head.0.bias", &[first])?;
        // Columns: [v (H) | f_a (H) | f_t (H) | local].
        let scene_cols: Vec<usize> = (0..hidden).chain(2 * hidden..3 * hidden).collect();
        let mut scene_part = Dense::from_torch(
            &columns(w0, first, width, &scene_cols),
            b0,
            first,
            2 * hidden,
        );
        scene_part = scene_part.with_inputs_fixed(hidden, &f_t);
        let row_cols: Vec<usize> = (hidden..2 * hidden).chain(3 * hidden..width).collect();
        let row_part = Dense::from_torch(
            &columns(w0, first, width, &row_cols),
            &vec![0.0; first],
            first,
            row_cols.len(),
        );
        let rest = if spec.mlp_head {
            vec![dense(params, "head.2")?, dense(params, "head.4")?]
        } else {
            Vec::new()
        };
        let divisor = output_divisor(spec.t, spec.sigma, spec.std_eps)?;
        let std = divisor - spec.std_eps;
        Ok(ImageNet {
            condition_start: if spec.target { 2 } else { 4 },
            divisor,
            std,
            to_grid: (f64::from(spec.position_scale) / f64::from(view_half_extent(&config))) as f32,
            spec,
            dim,
            renderer: Renderer::new(&config),
            convs: [c1_conv, c2_conv, c3_conv],
            channels: [c1, c2, c3],
            image_vector,
            scene_part,
            row_part,
            agent_embed,
            rest,
            cache: Mutex::new(HashMap::new()),
        })
    }

    /// The state width it reads.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The encoding of the scene of `state`, from the cache or computed (and kept).
    fn encoding(&self, state: &[f32]) -> Result<Arc<SceneEncoding>, NetworkError> {
        let key: Vec<u32> = state[self.condition_start..]
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(found) = cache.get(&key) {
            return Ok(found.clone());
        }
        drop(cache); // encode without holding the lock
        let encoded = Arc::new(self.encode(state)?);
        cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        if cache.len() >= CACHE_SCENES {
            cache.clear();
        }
        cache.insert(key, encoded.clone());
        Ok(encoded)
    }

    fn encode(&self, state: &[f32]) -> Result<SceneEncoding, NetworkError> {
        let mut scene = vec![0.0f32; self.dim];
        scene[self.condition_start..].copy_from_slice(&state[self.condition_start..]);
        let mut pixels = vec![0u8; IMAGE_BYTES];
        let picture = if self.spec.target {
            Picture::WithGoal
        } else {
            Picture::WithoutGoal
        };
        self.renderer
            .render_states(&scene, picture, &mut pixels)
            .map_err(|e| NetworkError::State(e.to_string()))?;
        let channels = 3 + if self.spec.coordinates { 2 } else { 0 };
        let mut input = Vec::with_capacity(IMAGE_SIZE * IMAGE_SIZE * channels);
        let coordinate = |i: usize| -1.0 + (2 * i + 1) as f32 / IMAGE_SIZE as f32;
        for row in 0..IMAGE_SIZE {
            for col in 0..IMAGE_SIZE {
                let p = &pixels[(row * IMAGE_SIZE + col) * 3..][..3];
                input.extend(p.iter().map(|&v| f32::from(v) / 255.0));
                if self.spec.coordinates {
                    input.push(coordinate(col));
                    input.push(-coordinate(row));
                }
            }
        }
        let mut patches = Vec::new();
        let mut side = IMAGE_SIZE;
        let mut maps: [Vec<f32>; 3] = Default::default();
        let mut previous = input;
        for (k, conv) in self.convs.iter().enumerate() {
            let half = side / 2;
            let mut out = vec![0.0; half * half * self.channels[k]];
            conv.forward(&previous, side, &mut out, &mut patches);
            maps[k] = out.clone();
            previous = out;
            side = half;
        }
        let mut vector = vec![0.0; self.image_vector.outputs()];
        self.image_vector.forward(&maps[2], 1, &mut vector);
        let mut bias = vec![0.0; self.scene_part.outputs()];
        self.scene_part.forward(&vector, 1, &mut bias);
        let mut clearance = Vec::new();
        if self.spec.boundary_gate.is_some() {
            clearance.resize(IMAGE_SIZE * IMAGE_SIZE, 0.0);
            clearance_map(&NavigationConfig::default(), &pixels, &mut clearance);
        }
        Ok(SceneEncoding {
            bias,
            maps,
            clearance,
        })
    }

    /// `maps` read bilinearly at the agent `agent` (normalised) into `out`, as
    /// `grid_sample(align_corners=False, padding_mode="border")`.
    fn local(&self, maps: &[Vec<f32>; 3], agent: [f32; 2], out: &mut [f32]) {
        let grid = [agent[0] * self.to_grid, -agent[1] * self.to_grid];
        let mut side = IMAGE_SIZE / 2;
        let mut start = 0;
        for (map, &channels) in maps.iter().zip(&self.channels) {
            let s = side as f32;
            let read = |g: f32| (((g + 1.0) * s - 1.0) * 0.5).clamp(0.0, s - 1.0);
            let (x, y) = (read(grid[0]), read(grid[1]));
            let x0 = x.floor().min(s - 2.0);
            let y0 = y.floor().min(s - 2.0);
            let (wx, wy) = (x - x0, y - y0);
            let (x0, y0) = (x0 as usize, y0 as usize);
            let at = |yy: usize, xx: usize| &map[(yy * side + xx) * channels..][..channels];
            let (a, b, c, d) = (
                at(y0, x0),
                at(y0, x0 + 1),
                at(y0 + 1, x0),
                at(y0 + 1, x0 + 1),
            );
            for (i, o) in out[start..start + channels].iter_mut().enumerate() {
                let top = a[i] * (1.0 - wx) + b[i] * wx;
                let bottom = c[i] * (1.0 - wx) + d[i] * wx;
                *o = top * (1.0 - wy) + bottom * wy;
            }
            start += channels;
            side /= 2;
        }
    }

    /// The boundary gate at the agent (1 without one), as `ImageScoreNet._gate`.
    fn gate(&self, clearance: &[f32], agent: [f32; 2]) -> f32 {
        let Some([radius, width]) = self.spec.boundary_gate else {
            return 1.0;
        };
        let n = IMAGE_SIZE;
        let s = n as f32;
        let read = |g: f32| (((g + 1.0) * s - 1.0) * 0.5).clamp(0.0, s - 1.0);
        let (x, y) = (
            read(agent[0] * self.to_grid),
            read(-agent[1] * self.to_grid),
        );
        let (x0, y0) = (x.floor().min(s - 2.0), y.floor().min(s - 2.0));
        let (wx, wy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as usize, y0 as usize);
        let at = |r: usize, c: usize| clearance[r * n + c];
        let top = at(y0, x0) * (1.0 - wx) + at(y0, x0 + 1) * wx;
        let bottom = at(y0 + 1, x0) * (1.0 - wx) + at(y0 + 1, x0 + 1) * wx;
        let d = top * (1.0 - wy) + bottom * wy;
        let u = (d - radius).max(0.0) / (self.std * self.spec.position_scale * width);
        (-0.5 * u * u).exp()
    }

    /// `∇ log p_t` of `batch` states (rows of [`Self::dim`]) into `out` (`batch × 2`).
    pub fn evaluate(
        &self,
        states: &[f32],
        batch: usize,
        out: &mut [f32],
        scratch: &mut ImageScratch,
    ) -> Result<(), NetworkError> {
        let hidden = self.agent_embed.outputs();
        let local = if self.spec.local_features {
            self.channels.iter().sum()
        } else {
            0
        };
        let first = self.row_part.outputs();
        scratch.row.resize(hidden + local, 0.0);
        scratch.a.resize(first.max(hidden), 0.0);
        scratch.b.resize(first.max(hidden), 0.0);
        for (state, score) in states
            .chunks_exact(self.dim)
            .take(batch)
            .zip(out.chunks_exact_mut(2))
        {
            if let Some(i) = state.iter().position(|v| !v.is_finite()) {
                return Err(NetworkError::State(format!(
                    "a state has a non-finite value at index {i}"
                )));
            }
            let scene = self.encoding(state)?;
            let agent = [state[0], state[1]];
            self.agent_embed
                .forward(&agent, 1, &mut scratch.row[..hidden]);
            silu_in_place(&mut scratch.row[..hidden]);
            if local > 0 {
                self.local(&scene.maps, agent, &mut scratch.row[hidden..]);
            }
            let h = &mut scratch.a[..first];
            self.row_part.forward(&scratch.row, 1, h);
            for (v, b) in h.iter_mut().zip(&scene.bias) {
                *v += b;
            }
            for layer in &self.rest {
                silu_in_place(&mut scratch.a[..layer.inputs()]);
                layer.forward(
                    &scratch.a[..layer.inputs()],
                    1,
                    &mut scratch.b[..layer.outputs()],
                );
                std::mem::swap(&mut scratch.a, &mut scratch.b);
            }
            let gate = self.gate(&scene.clearance, agent);
            for (s, v) in score.iter_mut().zip(&scratch.a[..2]) {
                *s = v * gate / self.divisor;
            }
        }
        Ok(())
    }
}

/// Reusable buffers for [`ImageNet::evaluate`]; one per thread.
#[derive(Debug, Default, Clone)]
pub struct ImageScratch {
    row: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n)
            .map(|i| (((i as u32).wrapping_mul(2_654_435_761) ^ seed) % 1000) as f32 / 500.0 - 1.0)
            .collect()
    }

    /// PyTorch's Conv2d(stride 2, padding k / 2) then SiLU, written out directly, on a
    /// channels-last input.
    fn direct(
        w: &[f32],
        b: &[f32],
        x: &[f32],
        side: usize,
        c: usize,
        o: usize,
        k: usize,
    ) -> Vec<f32> {
        let (half, pad) = (side / 2, (k / 2) as isize);
        let mut out = vec![0.0; half * half * o];
        for oy in 0..half {
            for ox in 0..half {
                for oc in 0..o {
                    let mut acc = b[oc];
                    for ic in 0..c {
                        for ky in 0..k {
                            for kx in 0..k {
                                let iy = (2 * oy + ky) as isize - pad;
                                let ix = (2 * ox + kx) as isize - pad;
                                if iy < 0 || ix < 0 || iy >= side as isize || ix >= side as isize {
                                    continue;
                                }
                                let v = x[(iy as usize * side + ix as usize) * c + ic];
                                acc += w[((oc * c + ic) * k + ky) * k + kx] * v;
                            }
                        }
                    }
                    out[(oy * half + ox) * o + oc] = acc / (1.0 + (-acc).exp());
                }
            }
        }
        out
    }

    #[test]
    fn convolutions_over_patches_are_pytorch_convolutions() {
        for (side, c, o, k) in [(16, 5, 4, 5), (8, 3, 6, 3)] {
            let (w, b, x) = (
                values(o * c * k * k, 1),
                values(o, 2),
                values(side * side * c, 3),
            );
            let mut params = Parameters::new();
            params
                .insert("conv.weight", vec![o, c, k, k], w.clone())
                .unwrap();
            params.insert("conv.bias", vec![o], b.clone()).unwrap();
            let (conv, outputs) = Conv::load(&params, "conv", c, k).unwrap();
            assert_eq!(outputs, o);
            let mut out = vec![0.0; (side / 2) * (side / 2) * o];
            conv.forward(&x, side, &mut out, &mut Vec::new());
            let expected = direct(&w, &b, &x, side, c, o, k);
            for (a, e) in out.iter().zip(&expected) {
                assert!((a - e).abs() < 1e-5, "{a} vs {e}");
            }
        }
    }
}

//! `BallScoreNet` (python/dualgf/fields/ball_network.py, registry name `ball-gnn`), the
//! Ball Rearrangement score network of paper App. C.1, evaluated natively.
//!
//! The same computation, in the same order of layers, read top to bottom, for a scene of
//! N balls at `x_i` with classes `c_i`:
//!
//! ```text
//! f_t     = act(Linear([sin(2π t W), cos(2π t W)]))        constant at the planner's t
//! h⁰_i    = [MLP_x(x_i), E(round(c_i))]                   E(c) only with classes
//! h¹      = act(EC₁(h⁰))
//! h²      = act(EC₂([h¹, f_t]))
//! h³      = EC₃([h², f_t])
//! Φ_i     = h³_i / (σ(t) + ε)
//!
//! MLP_x   = Linear ∘ act ∘ Linear,   E = Linear ∘ act ∘ Embedding
//! EC(h)_i = max_{j ≠ i} Linear₂(act(Linear₁([h_i, h_j − h_i])))     0 when N = 1
//! ```
//!
//! `act` is the spec's activation everywhere; `round` is `torch.round` (half to even).
//! Only the first two EdgeConvs are followed by `act`.
//!
//! EdgeConv's first layer is linear: with `Linear₁ = [W_a | W_b], b₁`,
//! `Linear₁([h_i, h_j − h_i]) = (W_a − W_b) h_i + b₁ + W_b h_j`, so each node's two
//! products are computed once and added per pair; the `N × N × 2F` concatenation is never
//! built. Because t is fixed, `f_t` is computed once and its columns of both products are
//! folded into their biases ([`Dense::with_inputs_fixed`]); `E(c)` is a table, one row
//! per class.

use super::dense::{Dense, relu_in_place, silu_in_place};
use super::{NetworkError, Parameters};

/// The nonlinearity of the hidden layers (`activation` of `BallScoreNet`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BallActivation {
    /// `max(v, 0)`, the reference's (`"relu"`).
    Relu,
    /// `v·sigmoid(v)`, for a smooth field (`"silu"`).
    Silu,
}

impl BallActivation {
    /// Applies the activation to every element of `v`.
    pub fn apply(self, v: &mut [f32]) {
        match self {
            BallActivation::Relu => relu_in_place(v),
            BallActivation::Silu => silu_in_place(v),
        }
    }
}

/// The architecture's settings (the TorchScript module's constants); the widths are read
/// from the parameters' shapes.
#[derive(Debug, Clone, PartialEq)]
pub struct BallGnnSpec {
    /// Each ball's class is encoded (`class_encoder`; the target networks). Without it the
    /// class entries of the state are not read.
    pub use_classes: bool,
    /// The number of classes: a class entry, rounded, must lie in `[0, num_classes)`.
    pub num_classes: usize,
    /// The activation of every hidden layer.
    pub activation: BallActivation,
    /// The noise level t the field is read at.
    pub t: f32,
    /// σ of the VE-SDE.
    pub sigma: f32,
    /// Added to σ(t) before dividing the output by it.
    pub std_eps: f32,
}

/// Reusable buffers for [`BallGnn::evaluate`] and
/// [`BallPair::evaluate`](super::ball_pair::BallPair::evaluate); one per thread.
#[derive(Debug, Default, Clone)]
pub struct BallScratch {
    /// Per ball, the first layer's input.
    pub(super) input: Vec<f32>,
    /// Per ball, the node features `h⁰` (or, per pair, the pair network's input).
    pub(super) nodes: Vec<f32>,
    /// Per ball, EdgeConv's two products `[(W_a − W_b) h_i + b₁, W_b h_i]`.
    pub(super) split: Vec<f32>,
    /// Per neighbour of one ball, EdgeConv's hidden layer.
    pub(super) pair: Vec<f32>,
    /// Per neighbour of one ball, EdgeConv's messages (or the pair magnitudes, `N × N`).
    pub(super) message: Vec<f32>,
    /// Layer outputs.
    pub(super) a: Vec<f32>,
    /// Layer outputs.
    pub(super) b: Vec<f32>,
}

/// `v` with at least `len` entries, as a slice of exactly `len`.
pub(super) fn grow(v: &mut Vec<f32>, len: usize) -> &mut [f32] {
    if v.len() < len {
        v.resize(len, 0.0);
    }
    &mut v[..len]
}

/// The two dimensions of the matrix `name`.
pub(super) fn matrix_shape(params: &Parameters, name: &str) -> Result<[usize; 2], NetworkError> {
    params
        .shape(name)?
        .try_into()
        .map_err(|_| NetworkError::Invalid(format!("{name} must be a matrix")))
}

/// The `nn.Linear` `name` (`name.weight`, `name.bias`) of shape `outputs × inputs`.
pub(super) fn linear(
    params: &Parameters,
    name: &str,
    outputs: usize,
    inputs: usize,
) -> Result<Dense, NetworkError> {
    let w = params.get(&format!("{name}.weight"), &[outputs, inputs])?;
    let b = params.get(&format!("{name}.bias"), &[outputs])?;
    Ok(Dense::from_torch(w, b, outputs, inputs))
}

/// A layer with one or two outputs (the last layers), `y = x·Wᵀ + b`: one dot product per
/// output, sixteen lanes wide. [`Dense`] computes outputs past its 16-wide panels as one
/// serial chain each, which would be a quarter of these networks' time.
#[derive(Debug, Clone)]
pub(super) struct Narrow {
    inputs: usize,
    /// `W` as PyTorch stores it, `outputs × inputs`: one output's weights contiguous.
    weight: Vec<f32>,
    bias: Vec<f32>,
}

/// Lanes of [`Narrow`]'s accumulator: two 256-bit registers.
const LANES: usize = 16;

impl Narrow {
    /// The `nn.Linear` `name` of shape `outputs × inputs`.
    pub(super) fn load(
        params: &Parameters,
        name: &str,
        outputs: usize,
        inputs: usize,
    ) -> Result<Self, NetworkError> {
        let weight = params.get(&format!("{name}.weight"), &[outputs, inputs])?;
        let bias = params.get(&format!("{name}.bias"), &[outputs])?;
        Ok(Narrow::new(weight.to_vec(), bias.to_vec()))
    }

    /// The layer of `weight` (`bias.len() × inputs`, row-major) and `bias`.
    fn new(weight: Vec<f32>, bias: Vec<f32>) -> Self {
        let inputs = weight.len() / bias.len().max(1);
        assert_eq!(
            weight.len(),
            inputs * bias.len(),
            "weight is outputs × inputs"
        );
        Narrow {
            inputs,
            weight,
            bias,
        }
    }

    /// Number of outputs.
    fn outputs(&self) -> usize {
        self.bias.len()
    }

    /// `y[r] = x[r]·Wᵀ + b` for `rows` rows; each row alone, in a fixed order.
    pub(super) fn forward(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        let (x, y) = (&x[..rows * self.inputs], &mut y[..rows * self.outputs()]);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { narrow_avx2(self, x, y) };
            return;
        }
        narrow_kernel::<false>(self, x, y);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn narrow_avx2(layer: &Narrow, x: &[f32], y: &mut [f32]) {
    narrow_kernel::<true>(layer, x, y);
}

#[inline(always)]
fn narrow_kernel<const FMA: bool>(layer: &Narrow, x: &[f32], y: &mut [f32]) {
    let multiply_add = |a: f32, b: f32, c: f32| if FMA { a.mul_add(b, c) } else { a * b + c };
    let k = layer.inputs;
    for (xr, yr) in x.chunks_exact(k).zip(y.chunks_exact_mut(layer.outputs())) {
        for ((out, w), &b) in yr
            .iter_mut()
            .zip(layer.weight.chunks_exact(k))
            .zip(&layer.bias)
        {
            let mut lanes = [0.0f32; LANES];
            let (xs, ws) = (xr.chunks_exact(LANES), w.chunks_exact(LANES));
            let rest = xs
                .remainder()
                .iter()
                .zip(ws.remainder())
                .fold(b, |s, (&xk, &wk)| multiply_add(xk, wk, s));
            for (xc, wc) in xs.zip(ws) {
                for ((s, &xk), &wk) in lanes.iter_mut().zip(xc).zip(wc) {
                    *s = multiply_add(xk, wk, *s);
                }
            }
            // The lanes summed pairwise, halves first.
            let mut width = LANES;
            while width > 1 {
                width /= 2;
                for l in 0..width {
                    lanes[l] += lanes[l + width];
                }
            }
            *out = lanes[0] + rest;
        }
    }
}

/// EdgeConv's second layer: [`Dense`], or [`Narrow`] for the 2-wide last one.
#[derive(Debug, Clone)]
enum Layer {
    Wide(Dense),
    Narrow(Narrow),
}

impl Layer {
    /// `y = x·Wᵀ` for the PyTorch `weight` (`outputs × inputs`), no bias.
    fn without_bias(weight: &[f32], outputs: usize, inputs: usize) -> Self {
        if outputs < 16 {
            Layer::Narrow(Narrow::new(weight.to_vec(), vec![0.0; outputs]))
        } else {
            Layer::Wide(Dense::from_torch(
                weight,
                &vec![0.0; outputs],
                outputs,
                inputs,
            ))
        }
    }

    fn outputs(&self) -> usize {
        match self {
            Layer::Wide(d) => d.outputs(),
            Layer::Narrow(n) => n.outputs(),
        }
    }

    fn forward(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        match self {
            Layer::Wide(d) => d.forward(x, rows, y),
            Layer::Narrow(n) => n.forward(x, rows, y),
        }
    }
}

/// `f_t = act(Linear([sin(2π t W), cos(2π t W)]))` (`time_embed`), in the f32 operations
/// of the module; its width is `time_embed.1`'s.
pub(super) fn time_features(
    params: &Parameters,
    t: f32,
    act: BallActivation,
) -> Result<Vec<f32>, NetworkError> {
    let name = "time_embed.0.W";
    let &[half] = params.shape(name)? else {
        return Err(NetworkError::Invalid(format!("{name} must be a vector")));
    };
    let w = params.get(name, &[half])?;
    let [embed, _] = matrix_shape(params, "time_embed.1.weight")?;
    if half == 0 || embed == 0 {
        return Err(NetworkError::Invalid("the time features are empty".into()));
    }
    let layer = linear(params, "time_embed.1", embed, 2 * half)?;
    let angle: Vec<f32> = w
        .iter()
        .map(|w| t * w * (2.0 * std::f32::consts::PI))
        .collect();
    let fourier: Vec<f32> = angle
        .iter()
        .map(|a| a.sin())
        .chain(angle.iter().map(|a| a.cos()))
        .collect();
    let mut f_t = vec![0.0; embed];
    layer.forward(&fourier, 1, &mut f_t);
    act.apply(&mut f_t);
    Ok(f_t)
}

/// `σ(t) + ε`, the output's divisor: `σ(t) = sqrt((σ^{2t} − 1) / (2 ln σ))` (sde.py).
pub(super) fn output_divisor(t: f32, sigma: f32, std_eps: f32) -> Result<f32, NetworkError> {
    if !(t.is_finite() && t > 0.0 && sigma.is_finite() && sigma > 1.0 && std_eps.is_finite()) {
        return Err(NetworkError::Invalid(format!(
            "need t > 0, sigma > 1 and a finite std_eps, got t = {t}, sigma = {sigma}, \
             std_eps = {std_eps}"
        )));
    }
    let log_sigma = f64::from(sigma).ln();
    let std = ((2.0 * log_sigma * f64::from(t)).exp_m1() / (2.0 * log_sigma)).sqrt();
    Ok(std as f32 + std_eps)
}

/// Checks the input sizes of an `evaluate` call: `3N` floats per row in, `2N` out.
pub(super) fn check_sizes(
    states: &[f32],
    batch: usize,
    num_balls: usize,
    out: &[f32],
) -> Result<(), NetworkError> {
    if num_balls == 0 {
        return Err(NetworkError::Invalid(
            "a scene has at least one ball".into(),
        ));
    }
    if states.len() < batch * 3 * num_balls || out.len() < batch * 2 * num_balls {
        return Err(NetworkError::Invalid(format!(
            "{batch} rows of {num_balls} balls need {} state and {} output floats, got {} and {}",
            batch * 3 * num_balls,
            batch * 2 * num_balls,
            states.len(),
            out.len()
        )));
    }
    Ok(())
}

/// The class a state entry encodes: `torch.round` (half to even), in `[0, num_classes)`.
fn class_index(value: f32, num_classes: usize) -> Option<usize> {
    let class = value.round_ties_even();
    (class >= 0.0 && class < num_classes as f32).then_some(class as usize)
}

/// One `DenseEdgeConv`: `out_i = max_{j ≠ i} second(act(first([h_i, h_j − h_i])))`.
#[derive(Debug, Clone)]
struct EdgeConv {
    /// `h_i ↦ [(W_a − W_b) h_i + b₁, W_b h_i]`, `2H` outputs (f_t's columns folded).
    split: Dense,
    /// `second` without its bias: the bias is added after the max, which gives the same
    /// bits (rounding is monotone).
    second: Layer,
    /// `second`'s bias.
    second_bias: Vec<f32>,
    /// H, the width of the message MLP's hidden layer.
    hidden: usize,
}

impl EdgeConv {
    /// `prefix.first` (`H × 2F` over the concatenation of `inputs`-wide node features) and
    /// `prefix.second` (`outputs × H`); the last `fixed.len()` node inputs are `fixed`.
    fn load(
        params: &Parameters,
        prefix: &str,
        inputs: usize,
        hidden: usize,
        outputs: usize,
        fixed: &[f32],
    ) -> Result<Self, NetworkError> {
        let w = params.get(&format!("{prefix}.first.weight"), &[hidden, 2 * inputs])?;
        let b = params.get(&format!("{prefix}.first.bias"), &[hidden])?;
        // Rows (W_a − W_b) then W_b, in the f32 arithmetic of the module.
        let mut split_w = Vec::with_capacity(2 * hidden * inputs);
        for row in w.chunks_exact(2 * inputs) {
            let (w_a, w_b) = row.split_at(inputs);
            split_w.extend(w_a.iter().zip(w_b).map(|(a, b)| a - b));
        }
        for row in w.chunks_exact(2 * inputs) {
            split_w.extend_from_slice(&row[inputs..]);
        }
        let mut split_b = b.to_vec();
        split_b.resize(2 * hidden, 0.0);
        let mut split = Dense::from_torch(&split_w, &split_b, 2 * hidden, inputs);
        if !fixed.is_empty() {
            split = split.with_inputs_fixed(inputs - fixed.len(), fixed);
        }
        let second_w = params.get(&format!("{prefix}.second.weight"), &[outputs, hidden])?;
        let second_bias = params.get(&format!("{prefix}.second.bias"), &[outputs])?;
        Ok(EdgeConv {
            split,
            second: Layer::without_bias(second_w, outputs, hidden),
            second_bias: second_bias.to_vec(),
            hidden,
        })
    }

    /// `h` (`n × inputs`, less the fixed ones) into `out` (`n × outputs`), before the
    /// caller's activation; `split`, `pair`, `message` are scratch.
    #[allow(clippy::too_many_arguments)]
    fn forward(
        &self,
        h: &[f32],
        n: usize,
        act: BallActivation,
        out: &mut [f32],
        split: &mut Vec<f32>,
        pair: &mut Vec<f32>,
        message: &mut Vec<f32>,
    ) {
        let (hidden, outputs) = (self.hidden, self.second.outputs());
        let out = &mut out[..n * outputs];
        if n < 2 {
            out.fill(0.0);
            return;
        }
        let split = grow(split, n * 2 * hidden);
        self.split.forward(h, n, split);
        let pair = grow(pair, (n - 1) * hidden);
        let message = grow(message, (n - 1) * outputs);
        for (i, out_i) in out.chunks_exact_mut(outputs).enumerate() {
            // One hidden row per neighbour j ≠ i, in order of j.
            let node_i = &split[i * 2 * hidden..][..hidden];
            let neighbours = (0..n).filter(|&j| j != i);
            for (row, j) in pair.chunks_exact_mut(hidden).zip(neighbours) {
                let node_j = &split[j * 2 * hidden + hidden..][..hidden];
                for ((p, a), b) in row.iter_mut().zip(node_i).zip(node_j) {
                    *p = a + b;
                }
            }
            act.apply(pair);
            self.second.forward(pair, n - 1, message);
            out_i.copy_from_slice(&message[..outputs]);
            for m in message[outputs..].chunks_exact(outputs) {
                for (acc, v) in out_i.iter_mut().zip(m) {
                    *acc = acc.max(*v);
                }
            }
            for (v, b) in out_i.iter_mut().zip(&self.second_bias) {
                *v += b;
            }
        }
    }
}

/// The network, ready to evaluate: `states (B × 3N) → ∇_x log p_t (B × 2N)`, any N ≥ 1.
#[derive(Debug, Clone)]
pub struct BallGnn {
    spec: BallGnnSpec,
    /// H, the hidden width.
    hidden: usize,
    /// MLP_x's two layers (`pos_encoder.0`, `pos_encoder.2`).
    position: [Dense; 2],
    /// `E(c)` per class, `num_classes × class_width`; empty without classes.
    class_table: Vec<f32>,
    /// The width of `E(c)` (0 without classes).
    class_width: usize,
    /// EC₁, EC₂, EC₃ (the last two with f_t folded).
    convs: [EdgeConv; 3],
    /// σ(t) + ε, the output's divisor.
    divisor: f32,
}

impl BallGnn {
    /// The network of `spec` from its PyTorch parameters (`state_dict` names).
    pub fn new(spec: BallGnnSpec, params: &Parameters) -> Result<Self, NetworkError> {
        let divisor = output_divisor(spec.t, spec.sigma, spec.std_eps)?;
        let act = spec.activation;
        let [hidden, _] = matrix_shape(params, "pos_encoder.0.weight")?;
        let position = [
            linear(params, "pos_encoder.0", hidden, 2)?,
            linear(params, "pos_encoder.2", hidden, hidden)?,
        ];
        let (class_table, class_width) = if spec.use_classes {
            if spec.num_classes == 0 {
                return Err(NetworkError::Invalid(
                    "num_classes must be at least 1".into(),
                ));
            }
            let name = "class_encoder.0.weight";
            let [_, width] = matrix_shape(params, name)?;
            let mut embedded = params.get(name, &[spec.num_classes, width])?.to_vec();
            act.apply(&mut embedded);
            let mut table = vec![0.0; spec.num_classes * width];
            linear(params, "class_encoder.2", width, width)?.forward(
                &embedded,
                spec.num_classes,
                &mut table,
            );
            (table, width)
        } else {
            if params.contains("class_encoder.0.weight") {
                return Err(NetworkError::Invalid(
                    "the parameters have a class encoder but use_classes is off".into(),
                ));
            }
            (Vec::new(), 0)
        };
        let f_t = time_features(params, spec.t, act)?;
        let with_time = hidden + f_t.len();
        let convs = [
            EdgeConv::load(params, "conv1", hidden + class_width, hidden, hidden, &[])?,
            EdgeConv::load(params, "conv2", with_time, hidden, hidden, &f_t)?,
            EdgeConv::load(params, "conv3", with_time, hidden, 2, &f_t)?,
        ];
        Ok(BallGnn {
            spec,
            hidden,
            position,
            class_table,
            class_width,
            convs,
            divisor,
        })
    }

    /// The settings.
    pub fn spec(&self) -> &BallGnnSpec {
        &self.spec
    }

    /// Evaluates `batch` rows of `states` (each `3N` floats, `[x, y, class]` per ball) into
    /// `out` (each `2N` floats, the score of each ball's position); the leading
    /// `batch × 3N` and `batch × 2N` entries are used. Each row is computed alone, so its
    /// result does not depend on the batch.
    ///
    /// # Errors
    /// [`NetworkError::Invalid`] for N = 0 or slices too short, [`NetworkError::State`] (with
    /// classes) for a class entry outside `[0, num_classes)` after rounding; `out` is then
    /// untouched.
    pub fn evaluate(
        &self,
        states: &[f32],
        batch: usize,
        num_balls: usize,
        out: &mut [f32],
        scratch: &mut BallScratch,
    ) -> Result<(), NetworkError> {
        check_sizes(states, batch, num_balls, out)?;
        let n = num_balls;
        let states = &states[..batch * 3 * n];
        if self.spec.use_classes
            && let Some(k) = states
                .chunks_exact(3)
                .position(|ball| class_index(ball[2], self.spec.num_classes).is_none())
        {
            return Err(NetworkError::State(format!(
                "ball {} of a state has class {}, outside [0, {}) after rounding",
                k % n,
                states[3 * k + 2],
                self.spec.num_classes
            )));
        }
        for (s, o) in states.chunks_exact(3 * n).zip(out.chunks_exact_mut(2 * n)) {
            self.evaluate_row(s, n, o, scratch);
        }
        Ok(())
    }

    /// One scene: `s` (`3N`) into `out` (`2N`).
    fn evaluate_row(&self, s: &[f32], n: usize, out: &mut [f32], sc: &mut BallScratch) {
        let (h, cw, act) = (self.hidden, self.class_width, self.spec.activation);
        let BallScratch {
            input,
            nodes,
            split,
            pair,
            message,
            a,
            b,
        } = sc;

        // h⁰_i = [MLP_x(x_i), E(c_i)].
        let input = grow(input, 2 * n);
        for (xy, ball) in input.chunks_exact_mut(2).zip(s.chunks_exact(3)) {
            xy.copy_from_slice(&ball[..2]);
        }
        let hidden_x = grow(a, n * h);
        self.position[0].forward(input, n, hidden_x);
        act.apply(hidden_x);
        let width = h + cw;
        let h0 = grow(nodes, n * width);
        if cw == 0 {
            self.position[1].forward(hidden_x, n, h0);
        } else {
            let encoded = grow(b, n * h);
            self.position[1].forward(hidden_x, n, encoded);
            for ((node, x), ball) in h0
                .chunks_exact_mut(width)
                .zip(encoded.chunks_exact(h))
                .zip(s.chunks_exact(3))
            {
                let c = class_index(ball[2], self.spec.num_classes).expect("checked in evaluate");
                node[..h].copy_from_slice(x);
                node[h..].copy_from_slice(&self.class_table[c * cw..][..cw]);
            }
        }

        // h¹ = act(EC₁(h⁰)).
        let [ec1, ec2, ec3] = &self.convs;
        let h1 = grow(a, n * h);
        ec1.forward(h0, n, act, h1, split, pair, message);
        act.apply(h1);
        // h² = act(EC₂([h¹, f_t])).
        let h2 = grow(b, n * h);
        ec2.forward(h1, n, act, h2, split, pair, message);
        act.apply(h2);
        // Φ = EC₃([h², f_t]) / (σ(t) + ε).
        let out = &mut out[..2 * n];
        ec3.forward(h2, n, act, out, split, pair, message);
        out.iter_mut().for_each(|v| *v /= self.divisor);
    }
}

/// Reading the tensors a test dump holds (`name`, shape and f32 values per record; see the
/// agreement tests).
#[cfg(test)]
pub(super) mod dump {
    use std::collections::HashMap;

    /// Every record of the file at `path`: little-endian `u32` name length, the UTF-8 name,
    /// `u32` rank, `u64` dimensions, then the `f32` values.
    pub fn read(path: &std::path::Path) -> HashMap<String, (Vec<usize>, Vec<f32>)> {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        fn take<'a>(rest: &mut &'a [u8], len: usize) -> &'a [u8] {
            let (head, tail) = rest.split_at(len);
            *rest = tail;
            head
        }
        let u32_of = |b: &[u8]| u32::from_le_bytes(b.try_into().unwrap()) as usize;
        let mut rest: &[u8] = &bytes;
        let mut records = HashMap::new();
        while !rest.is_empty() {
            let len = u32_of(take(&mut rest, 4));
            let name = String::from_utf8(take(&mut rest, len).to_vec()).unwrap();
            let rank = u32_of(take(&mut rest, 4));
            let shape: Vec<usize> = (0..rank)
                .map(|_| u64::from_le_bytes(take(&mut rest, 8).try_into().unwrap()) as usize)
                .collect();
            let count: usize = shape.iter().product();
            let data = take(&mut rest, 4 * count)
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            records.insert(name, (shape, data));
        }
        records
    }

    /// The records named `param/<name>`, as parameters named `<name>`.
    pub fn parameters(
        records: &HashMap<String, (Vec<usize>, Vec<f32>)>,
    ) -> super::super::Parameters {
        let mut p = super::super::Parameters::new();
        for (name, (shape, data)) in records {
            if let Some(name) = name.strip_prefix("param/") {
                p.insert(name, shape.clone(), data.clone()).unwrap();
            }
        }
        p
    }

    /// The largest `|native − torch| / max(1, |torch|)` over `got` and `expected`.
    pub fn max_error(got: &[f32], expected: &[f32]) -> f64 {
        assert_eq!(got.len(), expected.len());
        got.iter()
            .zip(expected)
            .map(|(g, e)| (f64::from(*g) - f64::from(*e)).abs() / f64::from(e.abs()).max(1.0))
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic values in `[-scale, scale)`.
    fn values(n: usize, seed: u32, scale: f32) -> Vec<f32> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                ((s >> 8) as f32 / (1 << 23) as f32 - 1.0) * scale
            })
            .collect()
    }

    /// Random parameters of a network with hidden width `h`, embedding `e`, `classes`.
    fn params(h: usize, e: usize, classes: Option<usize>) -> Parameters {
        let mut seed = 11;
        let mut p = Parameters::new();
        let mut insert = |p: &mut Parameters, name: &str, shape: Vec<usize>| {
            seed += 1;
            let count = shape.iter().product();
            let scale = 1.0 / (*shape.last().unwrap() as f32).sqrt();
            p.insert(name, shape, values(count, seed, scale)).unwrap();
        };
        let mut linear = |p: &mut Parameters, name: &str, o: usize, i: usize| {
            insert(p, &format!("{name}.weight"), vec![o, i]);
            insert(p, &format!("{name}.bias"), vec![o]);
        };
        linear(&mut p, "pos_encoder.0", h, 2);
        linear(&mut p, "pos_encoder.2", h, h);
        let node = match classes {
            Some(k) => {
                p.insert("class_encoder.0.weight", vec![k, e], values(k * e, 3, 1.0))
                    .unwrap();
                linear(&mut p, "class_encoder.2", e, e);
                h + e
            }
            None => h,
        };
        p.insert("time_embed.0.W", vec![e / 2], values(e / 2, 5, 30.0))
            .unwrap();
        linear(&mut p, "time_embed.1", e, e);
        linear(&mut p, "conv1.first", h, 2 * node);
        linear(&mut p, "conv1.second", h, h);
        linear(&mut p, "conv2.first", h, 2 * (h + e));
        linear(&mut p, "conv2.second", h, h);
        linear(&mut p, "conv3.first", h, 2 * (h + e));
        linear(&mut p, "conv3.second", 2, h);
        p
    }

    fn spec(use_classes: bool, activation: BallActivation) -> BallGnnSpec {
        BallGnnSpec {
            use_classes,
            num_classes: 3,
            activation,
            t: 0.01,
            sigma: 25.0,
            std_eps: 1e-7,
        }
    }

    /// `[x, y, class]` per ball, positions in [-1, 1), classes 0..3.
    fn scenes(batch: usize, n: usize, seed: u32) -> Vec<f32> {
        let v = values(batch * n * 2, seed, 1.0);
        (0..batch * n)
            .flat_map(|k| [v[2 * k], v[2 * k + 1], (k % 3) as f32])
            .collect()
    }

    /// The module's forward, literally (the concatenation built, f64), for one scene.
    fn reference(p: &Parameters, spec: &BallGnnSpec, s: &[f32]) -> Vec<f64> {
        let get = |name: &str| -> (Vec<usize>, Vec<f64>) {
            let shape = p.shape(name).unwrap().to_vec();
            let data = p.get(name, &shape).unwrap().iter().map(|&v| f64::from(v));
            (shape, data.collect())
        };
        let act = |v: f64| match spec.activation {
            BallActivation::Relu => v.max(0.0),
            BallActivation::Silu => v / (1.0 + (-v).exp()),
        };
        let lin = |name: &str, x: &[f64]| -> Vec<f64> {
            let (shape, w) = get(&format!("{name}.weight"));
            let (_, b) = get(&format!("{name}.bias"));
            (0..shape[0])
                .map(|o| {
                    b[o] + (0..shape[1])
                        .map(|k| w[o * shape[1] + k] * x[k])
                        .sum::<f64>()
                })
                .collect()
        };
        let (_, w) = get("time_embed.0.W");
        let angle: Vec<f64> = w
            .iter()
            .map(|w| f64::from(spec.t) * w * 2.0 * std::f64::consts::PI)
            .collect();
        let fourier: Vec<f64> = angle
            .iter()
            .map(|a| a.sin())
            .chain(angle.iter().map(|a| a.cos()))
            .collect();
        let f_t: Vec<f64> = lin("time_embed.1", &fourier).into_iter().map(act).collect();
        let n = s.len() / 3;
        let mut h: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let x = [f64::from(s[3 * i]), f64::from(s[3 * i + 1])];
                let hidden: Vec<f64> = lin("pos_encoder.0", &x).into_iter().map(act).collect();
                let mut node = lin("pos_encoder.2", &hidden);
                if spec.use_classes {
                    let (shape, emb) = get("class_encoder.0.weight");
                    let c = s[3 * i + 2].round_ties_even() as usize;
                    let e: Vec<f64> = emb[c * shape[1]..][..shape[1]]
                        .iter()
                        .map(|&v| act(v))
                        .collect();
                    node.extend(lin("class_encoder.2", &e));
                }
                node
            })
            .collect();
        let conv = |prefix: &str, h: &[Vec<f64>]| -> Vec<Vec<f64>> {
            (0..n)
                .map(|i| {
                    let mut best: Option<Vec<f64>> = None;
                    for j in (0..n).filter(|&j| j != i) {
                        let cat: Vec<f64> = h[i]
                            .iter()
                            .copied()
                            .chain(h[j].iter().zip(&h[i]).map(|(a, b)| a - b))
                            .collect();
                        let hidden: Vec<f64> = lin(&format!("{prefix}.first"), &cat)
                            .into_iter()
                            .map(act)
                            .collect();
                        let m = lin(&format!("{prefix}.second"), &hidden);
                        best = Some(match best {
                            None => m,
                            Some(b) => b.iter().zip(&m).map(|(a, c)| a.max(*c)).collect(),
                        });
                    }
                    let (shape, _) = get(&format!("{prefix}.second.weight"));
                    best.unwrap_or(vec![0.0; shape[0]])
                })
                .collect()
        };
        let with_time = |h: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            h.into_iter()
                .map(|mut v| {
                    v.iter_mut().for_each(|x| *x = act(*x));
                    v.extend(&f_t);
                    v
                })
                .collect()
        };
        h = with_time(conv("conv1", &h));
        h = with_time(conv("conv2", &h));
        h = conv("conv3", &h);
        let log_sigma = f64::from(spec.sigma).ln();
        let std = ((2.0 * log_sigma * f64::from(spec.t)).exp_m1() / (2.0 * log_sigma)).sqrt();
        h.concat()
            .iter()
            .map(|v| v / (std + f64::from(spec.std_eps)))
            .collect()
    }

    fn run(net: &BallGnn, states: &[f32], batch: usize, n: usize) -> Vec<f32> {
        let mut out = vec![0.0; batch * 2 * n];
        net.evaluate(states, batch, n, &mut out, &mut BallScratch::default())
            .unwrap();
        out
    }

    #[test]
    fn it_matches_the_literal_forward_for_both_activations_and_variants() {
        for (classes, activation) in [
            (true, BallActivation::Relu),
            (false, BallActivation::Relu),
            (true, BallActivation::Silu),
            (false, BallActivation::Silu),
        ] {
            let spec = spec(classes, activation);
            let p = params(16, 8, classes.then_some(3));
            let net = BallGnn::new(spec.clone(), &p).unwrap();
            for n in [1, 2, 5] {
                let states = scenes(3, n, 21);
                let out = run(&net, &states, 3, n);
                for (row, s) in states.chunks_exact(3 * n).enumerate() {
                    let expected = reference(&p, &spec, s);
                    for (g, e) in out[row * 2 * n..][..2 * n].iter().zip(&expected) {
                        assert!(
                            (f64::from(*g) - e).abs() <= 1e-4 * e.abs().max(1.0),
                            "{classes} {activation:?} N = {n}: {g} vs {e}"
                        );
                    }
                }
            }
        }
    }

    /// Parameters, by hand, of a network with H = 2, no classes and f_t = (0, 1):
    /// `MLP_x = relu`, EC₁'s message `relu(h_j − h_i)`, EC₂ the identity, EC₃ adds
    /// `(f_t[1], 0)` inside and `(0.5, −0.25)` after.
    fn hand_params() -> Parameters {
        let mut p = Parameters::new();
        let mut put = |name: &str, shape: Vec<usize>, data: Vec<f32>| {
            p.insert(name, shape, data).unwrap();
        };
        let eye = vec![1.0, 0.0, 0.0, 1.0];
        put("pos_encoder.0.weight", vec![2, 2], eye.clone());
        put("pos_encoder.0.bias", vec![2], vec![0.0; 2]);
        put("pos_encoder.2.weight", vec![2, 2], eye.clone());
        put("pos_encoder.2.bias", vec![2], vec![0.0; 2]);
        // W = 0: [sin 0, cos 0] = (0, 1), through the identity and relu.
        put("time_embed.0.W", vec![1], vec![0.0]);
        put("time_embed.1.weight", vec![2, 2], eye.clone());
        put("time_embed.1.bias", vec![2], vec![0.0; 2]);
        // [h_i, h_j − h_i] (4 wide): only h_j − h_i.
        put(
            "conv1.first.weight",
            vec![2, 4],
            vec![0., 0., 1., 0., 0., 0., 0., 1.],
        );
        put("conv1.first.bias", vec![2], vec![0.0; 2]);
        put("conv1.second.weight", vec![2, 2], eye.clone());
        put("conv1.second.bias", vec![2], vec![0.0; 2]);
        // [h_i, f_t, h_j − h_i, f_t − f_t] (8 wide): h_i.
        let ident_i = vec![
            1., 0., 0., 0., 0., 0., 0., 0., 0., 1., 0., 0., 0., 0., 0., 0.,
        ];
        put("conv2.first.weight", vec![2, 8], ident_i);
        put("conv2.first.bias", vec![2], vec![0.0; 2]);
        put("conv2.second.weight", vec![2, 2], eye.clone());
        put("conv2.second.bias", vec![2], vec![0.0; 2]);
        // h_i + (f_t[1], 0); the weights on f_t − f_t (5) must not count.
        let with_time = vec![
            1., 0., 0., 1., 0., 0., 0., 5., 0., 1., 0., 0., 0., 0., 0., 5.,
        ];
        put("conv3.first.weight", vec![2, 8], with_time);
        put("conv3.first.bias", vec![2], vec![0.0; 2]);
        put("conv3.second.weight", vec![2, 2], eye);
        put("conv3.second.bias", vec![2], vec![0.5, -0.25]);
        p
    }

    #[test]
    fn a_hand_checked_pair_of_balls() {
        let net = BallGnn::new(spec(false, BallActivation::Relu), &hand_params()).unwrap();
        let divisor = output_divisor(0.01, 25.0, 1e-7).unwrap();
        assert!((divisor - 0.1016).abs() < 1e-4, "{divisor}");
        // h⁰ = x; h¹_0 = relu(x_1 − x_0) = (0.4, 0), h¹_1 = (0, 0.6); h² = h¹;
        // h³_i = h²_i + (1, 0) + (0.5, −0.25).
        let states = [0.2, 0.7, 9.0, 0.6, 0.1, -4.0];
        let out = run(&net, &states, 1, 2);
        let expected = [1.9, -0.25, 1.5, 0.35];
        for (g, e) in out.iter().zip(expected) {
            assert!((g * divisor - e).abs() < 1e-6, "{out:?}");
        }
    }

    #[test]
    fn one_ball_has_no_neighbours_and_a_zero_score() {
        for classes in [true, false] {
            let net = BallGnn::new(
                spec(classes, BallActivation::Silu),
                &params(16, 8, classes.then_some(3)),
            )
            .unwrap();
            let out = run(&net, &[0.3, -0.2, 1.0, 0.9, 0.1, 2.0], 2, 1);
            assert_eq!(out, vec![0.0; 4]);
        }
    }

    #[test]
    fn a_row_gives_the_same_bits_alone_and_in_any_batch() {
        let net = BallGnn::new(spec(true, BallActivation::Relu), &params(64, 32, Some(3))).unwrap();
        let (batch, n) = (37, 21);
        let states = scenes(batch, n, 5);
        let all = run(&net, &states, batch, n);
        assert!(all.iter().all(|v| v.is_finite()) && all.iter().any(|v| *v != 0.0));
        let mut scratch = BallScratch::default();
        for row in [0, 4, 17, 36] {
            let mut one = vec![0.0; 2 * n];
            let s = &states[row * 3 * n..][..3 * n];
            net.evaluate(s, 1, n, &mut one, &mut scratch).unwrap();
            assert_eq!(one, all[row * 2 * n..][..2 * n], "row {row}");
        }
        // The same network reads any number of balls.
        let more = run(&net, &scenes(2, 30, 6), 2, 30);
        assert!(more.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn classes_are_rounded_half_to_even_and_checked() {
        let net = BallGnn::new(spec(true, BallActivation::Relu), &params(16, 8, Some(3))).unwrap();
        let base = [0.1, 0.2, 0.0, -0.5, 0.4, 1.0, 0.7, -0.3, 2.0];
        let expected = run(&net, &base, 1, 3);
        // 0.5 → 0, 1.4 → 1, 2.5 → 2 (and −0.4 → 0).
        for (c0, c1, c2) in [(0.5, 1.4, 2.5), (-0.4, 0.6, 1.5)] {
            let s = [0.1, 0.2, c0, -0.5, 0.4, c1, 0.7, -0.3, c2];
            assert_eq!(run(&net, &s, 1, 3), expected, "{c0} {c1} {c2}");
        }
        let mut out = vec![7.0; 12];
        let mut two = base.to_vec();
        for bad in [3.0, -0.6, 2.5001, f32::NAN] {
            two.extend([0.0, 0.0, 1.0, 0.0, 0.0, bad, 0.0, 0.0, 0.0]);
            let err = net
                .evaluate(&two, 2, 3, &mut out, &mut BallScratch::default())
                .unwrap_err();
            assert!(
                matches!(&err, NetworkError::State(m) if m.contains("ball 1 of a state")),
                "{err}"
            );
            assert_eq!(out, vec![7.0; 12], "out is untouched");
            two.truncate(9);
        }
        // Without classes the entries are not read.
        let plain = BallGnn::new(spec(false, BallActivation::Relu), &params(16, 8, None)).unwrap();
        let mut s = base;
        s[5] = 17.0;
        assert_eq!(run(&plain, &s, 1, 3), run(&plain, &base, 1, 3));
    }

    #[test]
    fn missing_or_misshapen_parameters_are_named() {
        let good = params(16, 8, Some(3));
        let with = spec(true, BallActivation::Relu);
        let without = spec(false, BallActivation::Relu);
        assert!(BallGnn::new(with.clone(), &good).is_ok());
        // The class encoder is needed with classes, refused without.
        let err = BallGnn::new(with.clone(), &params(16, 8, None)).unwrap_err();
        assert!(
            matches!(&err, NetworkError::Missing(n) if n == "class_encoder.0.weight"),
            "{err}"
        );
        assert!(BallGnn::new(without.clone(), &good).is_err());
        // num_classes is the embedding's row count.
        let four = BallGnnSpec {
            num_classes: 4,
            ..with.clone()
        };
        let err = BallGnn::new(four, &good).unwrap_err();
        assert!(
            matches!(&err, NetworkError::Shape { name, .. } if name == "class_encoder.0.weight"),
            "{err}"
        );
        for (name, shape) in [
            ("conv2.first.weight", vec![16, 47]),
            ("conv3.second.weight", vec![3, 16]),
            ("pos_encoder.2.bias", vec![15]),
            ("time_embed.1.weight", vec![8, 6]),
        ] {
            let mut p = good.clone();
            let count = shape.iter().product();
            p.insert(name, shape, vec![0.1; count]).unwrap();
            let err = BallGnn::new(with.clone(), &p).unwrap_err();
            assert!(err.to_string().contains(name), "{name}: {err}");
        }
        let mut p = good.clone();
        p.insert("time_embed.0.W", vec![2, 2], vec![0.0; 4])
            .unwrap();
        assert!(BallGnn::new(with.clone(), &p).is_err());
        let bad_t = BallGnnSpec {
            t: 0.0,
            ..with.clone()
        };
        assert!(BallGnn::new(bad_t, &good).is_err());
        // Calls with no balls or short slices are refused.
        let net = BallGnn::new(with, &good).unwrap();
        let mut out = vec![0.0; 4];
        let mut sc = BallScratch::default();
        assert!(net.evaluate(&[], 1, 0, &mut out, &mut sc).is_err());
        assert!(net.evaluate(&[0.0; 5], 1, 2, &mut out, &mut sc).is_err());
        assert!(
            net.evaluate(&[0.0; 6], 1, 2, &mut out[..3], &mut sc)
                .is_err()
        );
    }

    #[test]
    fn narrow_layers_match_a_double_precision_product() {
        for (o, i) in [(2, 64), (1, 37), (2, 5)] {
            let (w, b, x) = (
                values(o * i, 1, 1.0),
                values(o, 2, 1.0),
                values(3 * i, 3, 1.0),
            );
            let mut y = vec![0.0; 3 * o];
            Narrow::new(w.clone(), b.clone()).forward(&x, 3, &mut y);
            for r in 0..3 {
                for k in 0..o {
                    let exact = f64::from(b[k])
                        + (0..i)
                            .map(|j| f64::from(w[k * i + j]) * f64::from(x[r * i + j]))
                            .sum::<f64>();
                    assert!((f64::from(y[r * o + k]) - exact).abs() < 1e-5, "{o}x{i}");
                }
            }
        }
    }

    #[test]
    fn relu_keeps_nan_and_zeroes_negatives() {
        let mut v = [-1.0, 0.0, 2.5, f32::NAN, -0.0];
        relu_in_place(&mut v);
        assert_eq!(&v[..3], &[0.0, 0.0, 2.5]);
        assert!(v[3].is_nan());
    }

    /// Agreement with TorchScript on the shipped target fields: set
    /// `DUALGF_BALL_AGREEMENT` to a folder of dumps `<field>.bin` (parameters, states and
    /// torch's outputs at t = 0.01) and run with `--ignored`.
    #[test]
    #[ignore]
    fn it_agrees_with_torchscript_on_the_shipped_fields() {
        let dir = std::env::var("DUALGF_BALL_AGREEMENT").expect("DUALGF_BALL_AGREEMENT");
        for field in [
            "clustering-target",
            "circling-target",
            "circling-clustering-target",
        ] {
            let records = dump::read(&std::path::Path::new(&dir).join(format!("{field}.bin")));
            let p = dump::parameters(&records);
            let spec = BallGnnSpec {
                use_classes: p.contains("class_encoder.0.weight"),
                ..spec(true, BallActivation::Relu)
            };
            let net = BallGnn::new(spec, &p).unwrap();
            let mut worst = 0.0f64;
            for (name, (shape, states)) in &records {
                let Some(case) = name.strip_prefix("states/") else {
                    continue;
                };
                let (batch, n) = (shape[0], shape[1] / 3);
                let expected = &records[&format!("out/{case}")].1;
                let got = run(&net, states, batch, n);
                let error = dump::max_error(&got, expected);
                println!("{field} {case} (B = {batch}, N = {n}): max error {error:.3e}");
                worst = worst.max(error);
            }
            println!("{field}: max error {worst:.3e}");
            assert!(worst <= 1e-4, "{field}: {worst}");
        }
    }

    /// Time per call at N = 21 (run in release with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn timing() {
        let net = BallGnn::new(spec(true, BallActivation::Relu), &params(64, 32, Some(3))).unwrap();
        let n = 21;
        let mut scratch = BallScratch::default();
        for batch in [1, 256] {
            let states = scenes(batch, n, 9);
            let mut out = vec![0.0; batch * 2 * n];
            let calls = if batch == 1 { 2000 } else { 20 };
            net.evaluate(&states, batch, n, &mut out, &mut scratch)
                .unwrap();
            let start = std::time::Instant::now();
            for _ in 0..calls {
                net.evaluate(&states, batch, n, &mut out, &mut scratch)
                    .unwrap();
            }
            let per = start.elapsed().as_secs_f64() / f64::from(calls);
            println!(
                "ball-gnn B = {batch}, N = {n}: {:.1} µs per call",
                per * 1e6
            );
        }
    }
}

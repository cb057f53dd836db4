//! Dense layers and SiLU for the native score networks, with an AVX2 + FMA kernel chosen
//! at run time and a portable one otherwise.
//!
//! The kernels are written once, generic over whether to fuse multiply and add, and
//! compiled twice: inside a `#[target_feature(enable = "avx2,fma")]` function LLVM turns
//! the fixed-width accumulator loops into 256-bit FMA code; elsewhere they stay portable.
//! Each output row is computed from its input row alone, in a fixed order, so a row's
//! result does not depend on the batch it is in.

/// Outputs per weight panel: two 256-bit registers. The kernels keep four panels' (or four
/// rows') accumulators in registers, eight independent FMA chains, enough to hide their
/// latency; 16 divides every hidden width we ship (64, 128).
const PANEL: usize = 16;

/// A fully connected layer `y = x·Wᵀ + b` on row-major batches.
#[derive(Debug, Clone)]
pub struct Dense {
    inputs: usize,
    outputs: usize,
    /// `W` transposed, `inputs × outputs`, so that one input's weights are contiguous.
    weight_t: Vec<f32>,
    /// The same weights as panels of [`PANEL`] outputs, each `inputs × PANEL` contiguous,
    /// the order the kernels read them in; outputs past the last whole panel are read from
    /// `weight_t`.
    panels: Vec<f32>,
    bias: Vec<f32>,
}

impl Dense {
    /// A layer from PyTorch's `nn.Linear` parameters: `weight` row-major
    /// `outputs × inputs`, `bias` of `outputs` entries.
    ///
    /// # Panics
    /// If the slices do not have those lengths (callers check shapes first).
    pub fn from_torch(weight: &[f32], bias: &[f32], outputs: usize, inputs: usize) -> Self {
        assert_eq!(weight.len(), outputs * inputs, "weight is outputs × inputs");
        assert_eq!(bias.len(), outputs, "bias has one entry per output");
        let mut weight_t = vec![0.0; inputs * outputs];
        for o in 0..outputs {
            for i in 0..inputs {
                weight_t[i * outputs + o] = weight[o * inputs + i];
            }
        }
        Dense::from_transposed(inputs, outputs, weight_t, bias.to_vec())
    }

    fn from_transposed(inputs: usize, outputs: usize, weight_t: Vec<f32>, bias: Vec<f32>) -> Self {
        let whole = outputs / PANEL;
        let mut panels = Vec::with_capacity(whole * PANEL * inputs);
        for p in 0..whole {
            for i in 0..inputs {
                panels.extend_from_slice(&weight_t[i * outputs + p * PANEL..][..PANEL]);
            }
        }
        Dense {
            inputs,
            outputs,
            weight_t,
            panels,
            bias,
        }
    }

    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// This layer with the inputs `start..start + values.len()` fixed to `values`: their
    /// contribution moves into the bias (summed in f64) and the inputs disappear. The
    /// networks use it for the noise-level features, constant at the planner's t.
    pub fn with_inputs_fixed(&self, start: usize, values: &[f32]) -> Dense {
        let end = start + values.len();
        assert!(
            end <= self.inputs,
            "fixed inputs lie inside the layer's inputs"
        );
        let bias = (0..self.outputs)
            .map(|o| {
                let fixed: f64 = values
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| {
                        f64::from(self.weight_t[(start + k) * self.outputs + o]) * f64::from(v)
                    })
                    .sum();
                (f64::from(self.bias[o]) + fixed) as f32
            })
            .collect();
        let mut weight_t = Vec::with_capacity((self.inputs - values.len()) * self.outputs);
        for i in (0..self.inputs).filter(|i| !(start..end).contains(i)) {
            weight_t.extend_from_slice(&self.weight_t[i * self.outputs..(i + 1) * self.outputs]);
        }
        Dense::from_transposed(self.inputs - values.len(), self.outputs, weight_t, bias)
    }

    /// `y[r] = x[r]·Wᵀ + b` for `rows` rows; `x` is `rows × inputs`, `y` `rows × outputs`.
    pub fn forward(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        let (x, y) = (&x[..rows * self.inputs], &mut y[..rows * self.outputs]);
        #[cfg(target_arch = "x86_64")]
        if simd_available() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { dense_avx2(self, x, y) };
            return;
        }
        dense_kernel::<false>(self, x, y);
    }
}

/// `v ← v·sigmoid(v)` (SiLU, PyTorch's `nn.SiLU`), element-wise.
pub fn silu_in_place(v: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if simd_available() {
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        unsafe { silu_avx2(v) };
        return;
    }
    silu_kernel(v);
}

/// `v ← max(v, 0)` (ReLU, PyTorch's `nn.ReLU`), element-wise; a NaN stays NaN.
pub fn relu_in_place(v: &mut [f32]) {
    // A select rather than `f32::max`, which would turn NaN into 0; it vectorises as is.
    for x in v.iter_mut() {
        *x = if *x < 0.0 { 0.0 } else { *x };
    }
}

#[cfg(target_arch = "x86_64")]
fn simd_available() -> bool {
    // The standard library caches the detection; this is two relaxed loads.
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn dense_avx2(layer: &Dense, x: &[f32], y: &mut [f32]) {
    dense_kernel::<true>(layer, x, y);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn silu_avx2(v: &mut [f32]) {
    silu_kernel(v);
}

#[inline(always)]
fn multiply_add<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

#[inline(always)]
fn dense_kernel<const FMA: bool>(layer: &Dense, x: &[f32], y: &mut [f32]) {
    let (n_in, n_out) = (layer.inputs, layer.outputs);
    let mut x_rows = x.chunks_exact(n_in);
    let mut y_rows = y.chunks_exact_mut(n_out);
    // Four rows per weight load where there are four: the weights of a 128-wide layer
    // (64 KiB) do not stay in L1, so reading them once per four rows is what pays.
    loop {
        match (x_rows.next(), x_rows.next(), x_rows.next(), x_rows.next()) {
            (Some(x0), Some(x1), Some(x2), Some(x3)) => {
                let ys: [&mut [f32]; 4] = std::array::from_fn(|_| y_rows.next().expect("row"));
                four_rows::<FMA>(layer, [x0, x1, x2, x3], ys);
            }
            (first, second, third, _) => {
                for xr in [first, second, third].into_iter().flatten() {
                    one_row::<FMA>(layer, xr, y_rows.next().expect("row"));
                }
                return;
            }
        }
    }
}

/// Four rows: per panel of 16 outputs, 4 × 16 accumulators (eight 256-bit registers)
/// over the whole sum.
#[inline(always)]
fn four_rows<const FMA: bool>(layer: &Dense, x: [&[f32]; 4], y: [&mut [f32]; 4]) {
    let [y0, y1, y2, y3] = y;
    let k = layer.inputs;
    for (p, panel) in layer.panels.chunks_exact(k * PANEL).enumerate() {
        let bias: [f32; PANEL] = layer.bias[p * PANEL..][..PANEL].try_into().expect("panel");
        let mut acc = [bias; 4];
        let xs = x[0].iter().zip(x[1]).zip(x[2]).zip(x[3]);
        for (w, (((&a, &b), &c), &d)) in panel.chunks_exact(PANEL).zip(xs) {
            for (acc_r, xk) in acc.iter_mut().zip([a, b, c, d]) {
                for (s, &wl) in acc_r.iter_mut().zip(w) {
                    *s = multiply_add::<FMA>(xk, wl, *s);
                }
            }
        }
        for (yr, acc_r) in [&mut *y0, &mut *y1, &mut *y2, &mut *y3]
            .into_iter()
            .zip(&acc)
        {
            yr[p * PANEL..][..PANEL].copy_from_slice(acc_r);
        }
    }
    for (xr, yr) in x.into_iter().zip([y0, y1, y2, y3]) {
        tail::<FMA>(layer, xr, yr);
    }
}

/// One row: four panels at a time (64 outputs, again eight registers), then single panels.
#[inline(always)]
fn one_row<const FMA: bool>(layer: &Dense, x: &[f32], y: &mut [f32]) {
    let k = layer.inputs;
    let count = layer.outputs / PANEL;
    let panel = |q: usize| &layer.panels[q * k * PANEL..][..k * PANEL];
    let mut p = 0;
    while p + 4 <= count {
        let mut acc: [[f32; PANEL]; 4] = std::array::from_fn(|i| {
            layer.bias[(p + i) * PANEL..][..PANEL]
                .try_into()
                .expect("panel")
        });
        let ws = panel(p)
            .chunks_exact(PANEL)
            .zip(panel(p + 1).chunks_exact(PANEL))
            .zip(panel(p + 2).chunks_exact(PANEL))
            .zip(panel(p + 3).chunks_exact(PANEL));
        for ((((w0, w1), w2), w3), &xk) in ws.zip(x) {
            for (acc_i, w) in acc.iter_mut().zip([w0, w1, w2, w3]) {
                for (s, &wl) in acc_i.iter_mut().zip(w) {
                    *s = multiply_add::<FMA>(xk, wl, *s);
                }
            }
        }
        for (i, acc_i) in acc.iter().enumerate() {
            y[(p + i) * PANEL..][..PANEL].copy_from_slice(acc_i);
        }
        p += 4;
    }
    for q in p..count {
        let mut acc: [f32; PANEL] = layer.bias[q * PANEL..][..PANEL].try_into().expect("panel");
        for (w, &xk) in panel(q).chunks_exact(PANEL).zip(x) {
            for (s, &wl) in acc.iter_mut().zip(w) {
                *s = multiply_add::<FMA>(xk, wl, *s);
            }
        }
        y[q * PANEL..][..PANEL].copy_from_slice(&acc);
    }
    tail::<FMA>(layer, x, y);
}

/// The outputs past the last whole panel (the 2-wide output layers), one dot product each.
#[inline(always)]
fn tail<const FMA: bool>(layer: &Dense, x: &[f32], y: &mut [f32]) {
    let start = layer.panels.len() / layer.inputs.max(1);
    for (o, out) in y.iter_mut().enumerate().skip(start) {
        let column = layer.weight_t.iter().skip(o).step_by(layer.outputs);
        *out = column
            .zip(x)
            .fold(layer.bias[o], |a, (&w, &xk)| multiply_add::<FMA>(xk, w, a));
    }
}

#[inline(always)]
fn silu_kernel(v: &mut [f32]) {
    for x in v.iter_mut() {
        *x /= 1.0 + exp(-*x);
    }
}

/// `eˣ` in f32 without a library call, so that it vectorises: Cephes' `expf` (range
/// reduction by `ln 2` in two parts, a degree-6 polynomial; relative error ≈ 1e-7), with
/// the rounding and `2ⁿ` done by float-bit arithmetic. `x` is clamped to `[-87, 88]`,
/// where `eˣ` is a normal f32.
#[inline(always)]
pub(crate) fn exp(x: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split so that n·LN2_HI is exact for |n| ≤ 127 (Cephes).
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // 1.5·2²³: adding it rounds to an integer, kept in the low mantissa bits.
    const ROUNDER: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let shifted = x * LOG2_E + ROUNDER;
    let n = shifted - ROUNDER;
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4_f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5; // Cephes: 5.0000001201e-1, which is 0.5 in f32
    let poly = p * r * r + r + 1.0;
    let exponent = (shifted.to_bits() as i32).wrapping_sub(ROUNDER.to_bits() as i32);
    let scale = f32::from_bits((exponent.wrapping_add(127) << 23) as u32);
    poly * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(
        layer_w: &[f32],
        b: &[f32],
        x: &[f32],
        rows: usize,
        o: usize,
        i: usize,
    ) -> Vec<f64> {
        let mut y = vec![0.0; rows * o];
        for r in 0..rows {
            for oo in 0..o {
                y[r * o + oo] = f64::from(b[oo])
                    + (0..i)
                        .map(|k| f64::from(layer_w[oo * i + k]) * f64::from(x[r * i + k]))
                        .sum::<f64>();
            }
        }
        y
    }

    fn values(n: usize, seed: u32) -> Vec<f32> {
        // A small LCG: deterministic values in [-1, 1).
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (s >> 8) as f32 / (1 << 23) as f32 - 1.0
            })
            .collect()
    }

    #[test]
    fn dense_matches_a_double_precision_product_for_blocked_and_tail_widths() {
        for (o, i, rows) in [(128, 42, 5), (64, 10, 3), (2, 128, 4), (130, 7, 2)] {
            let (w, b, x) = (values(o * i, 1), values(o, 2), values(rows * i, 3));
            let layer = Dense::from_torch(&w, &b, o, i);
            let mut y = vec![0.0; rows * o];
            layer.forward(&x, rows, &mut y);
            let exact = reference(&w, &b, &x, rows, o, i);
            for (a, e) in y.iter().zip(&exact) {
                assert!((f64::from(*a) - e).abs() < 1e-5, "{o}x{i}: {a} vs {e}");
            }
        }
    }

    #[test]
    fn fixing_inputs_folds_them_into_the_bias() {
        let (o, i) = (64, 12);
        let (w, b, x) = (values(o * i, 4), values(o, 5), values(i, 6));
        let full = Dense::from_torch(&w, &b, o, i);
        let folded = full.with_inputs_fixed(3, &x[3..7]);
        assert_eq!(folded.inputs(), i - 4);
        let rest: Vec<f32> = x[..3].iter().chain(&x[7..]).copied().collect();
        let (mut a, mut c) = (vec![0.0; o], vec![0.0; o]);
        full.forward(&x, 1, &mut a);
        folded.forward(&rest, 1, &mut c);
        for (p, q) in a.iter().zip(&c) {
            assert!((p - q).abs() < 1e-5);
        }
    }

    #[test]
    fn exp_and_silu_are_accurate_and_saturate_cleanly() {
        for k in -1930..=1950 {
            let x = k as f32 * 0.045;
            let rel = (f64::from(exp(x)) - f64::from(x).exp()).abs() / f64::from(x).exp();
            assert!(rel < 3e-7, "exp({x}): relative error {rel}");
        }
        assert!(exp(-1e4) > 0.0 && exp(1e4).is_finite());
        let mut v = vec![-200.0, -3.0, 0.0, 2.5, 200.0];
        silu_in_place(&mut v);
        let expect = [
            0.0,
            -3.0 / (1.0 + 3f64.exp()),
            0.0,
            2.5 / (1.0 + (-2.5f64).exp()),
            200.0,
        ];
        for (a, e) in v.iter().zip(expect) {
            assert!((f64::from(*a) - e).abs() < 1e-6, "{a} vs {e}");
        }
    }
}

//! `BallPairNet` (python/dualgf/fields/ball_pair_network.py, registry name `ball-pair`),
//! the ball support field's network, evaluated natively.
//!
//! The same computation, in the same order of layers, read top to bottom, for a scene of
//! N balls at `x_i`:
//!
//! ```text
//! f_t    = relu(Linear([sin(2π t W), cos(2π t W)]))      constant at the planner's t
//! w_i    = MLP_w([x_i, f_t])                              the ball's own (wall) score
//! d_ij   = sqrt(‖x_i − x_j‖² + 1e-12)
//! φ_ij   = MLP_φ([d_ij, d_ij², 1 / (d_ij + 0.05)], f_t)   a signed push, positive: apart
//! Φ_i    = (w_i + Σ_{j ≠ i} φ_ij (x_i − x_j) / d_ij) / (σ(t) + ε)
//!
//! MLP_w  = Linear ∘ relu ∘ Linear ∘ relu ∘ Linear
//! MLP_φ  = Linear ∘ relu ∘ Linear ∘ relu ∘ (Linear_d(·) + Linear_t(f_t))
//! ```
//!
//! `φ_ij = φ_ji` (`d` is symmetric to the bit), so each pair's MLP runs once. Because t is
//! fixed, `f_t` is computed once and folded into the biases of `MLP_w`'s first layer and
//! of `Linear_d` ([`Dense::with_inputs_fixed`]). Class entries are not read.

use super::ball_gnn::{
    BallActivation, BallScratch, Narrow, check_sizes, grow, linear, matrix_shape, output_divisor,
    time_features,
};
use super::dense::{Dense, relu_in_place};
use super::{NetworkError, Parameters};

/// Added under the square root of a pair distance (`_DISTANCE_EPS`), so that coincident
/// balls have a finite distance and a zero direction.
const DISTANCE_EPS: f32 = 1e-12;
/// Offset `c` of the inverse-distance feature `1 / (d + c)` (`_INVERSE_DISTANCE_OFFSET`).
const INVERSE_DISTANCE_OFFSET: f32 = 0.05;

/// The architecture's settings (the TorchScript module's constants); the widths are read
/// from the parameters' shapes.
#[derive(Debug, Clone, PartialEq)]
pub struct BallPairSpec {
    /// The noise level t the field is read at.
    pub t: f32,
    /// σ of the VE-SDE.
    pub sigma: f32,
    /// Added to σ(t) before dividing the output by it.
    pub std_eps: f32,
}

/// The network, ready to evaluate: `states (B × 3N) → ∇_x log p_t (B × 2N)`, any N ≥ 1.
#[derive(Debug, Clone)]
pub struct BallPair {
    spec: BallPairSpec,
    /// H, the hidden width.
    hidden: usize,
    /// MLP_w's three layers (`wall.0` with f_t folded, `wall.2`, `wall.4`).
    wall: (Dense, Dense, Narrow),
    /// MLP_φ's three layers: `[Linear_d | Linear_t]` with f_t folded (`pair_distance`,
    /// `pair_time`), `pair_mlp.1`, `pair_mlp.3`.
    pair: (Dense, Dense, Narrow),
    /// σ(t) + ε, the output's divisor.
    divisor: f32,
}

/// `x_i − x_j` and `d_ij`, in the f32 operations of the module.
fn apart(x_i: &[f32], x_j: &[f32]) -> (f32, f32, f32) {
    let (dx, dy) = (x_i[0] - x_j[0], x_i[1] - x_j[1]);
    (dx, dy, (dx * dx + dy * dy + DISTANCE_EPS).sqrt())
}

impl BallPair {
    /// The network of `spec` from its PyTorch parameters (`state_dict` names).
    pub fn new(spec: BallPairSpec, params: &Parameters) -> Result<Self, NetworkError> {
        let divisor = output_divisor(spec.t, spec.sigma, spec.std_eps)?;
        let f_t = time_features(params, spec.t, BallActivation::Relu)?;
        let e = f_t.len();
        let [hidden, _] = matrix_shape(params, "wall.0.weight")?;
        let h = hidden;
        let wall = (
            linear(params, "wall.0", h, 2 + e)?.with_inputs_fixed(2, &f_t),
            linear(params, "wall.2", h, h)?,
            Narrow::load(params, "wall.4", 2, h)?,
        );
        // Linear_d(r) + Linear_t(f_t) as one layer over [r, f_t], f_t then fixed.
        let distance = params.get("pair_distance.weight", &[h, 3])?;
        let time = params.get("pair_time.weight", &[h, e])?;
        let weight: Vec<f32> = distance
            .chunks_exact(3)
            .zip(time.chunks_exact(e))
            .flat_map(|(d, t)| d.iter().chain(t).copied())
            .collect();
        let bias = params.get("pair_distance.bias", &[h])?;
        let first = Dense::from_torch(&weight, bias, h, 3 + e).with_inputs_fixed(3, &f_t);
        let pair = (
            first,
            linear(params, "pair_mlp.1", h, h)?,
            Narrow::load(params, "pair_mlp.3", 1, h)?,
        );
        Ok(BallPair {
            spec,
            hidden,
            wall,
            pair,
            divisor,
        })
    }

    /// The settings.
    pub fn spec(&self) -> &BallPairSpec {
        &self.spec
    }

    /// Evaluates `batch` rows of `states` (each `3N` floats, `[x, y, class]` per ball) into
    /// `out` (each `2N` floats, the score of each ball's position); the leading
    /// `batch × 3N` and `batch × 2N` entries are used. Each row is computed alone, so its
    /// result does not depend on the batch.
    ///
    /// # Errors
    /// [`NetworkError::Invalid`] for N = 0 or slices too short.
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
        for (s, o) in states[..batch * 3 * n]
            .chunks_exact(3 * n)
            .zip(out.chunks_exact_mut(2 * n))
        {
            self.evaluate_row(s, n, o, scratch);
        }
        Ok(())
    }

    /// One scene: `s` (`3N`) into `out` (`2N`).
    fn evaluate_row(&self, s: &[f32], n: usize, out: &mut [f32], sc: &mut BallScratch) {
        let h = self.hidden;
        let BallScratch {
            input,
            nodes,
            message,
            a,
            b,
            ..
        } = sc;
        let x = grow(input, 2 * n);
        for (xy, ball) in x.chunks_exact_mut(2).zip(s.chunks_exact(3)) {
            xy.copy_from_slice(&ball[..2]);
        }

        // w_i = MLP_w([x_i, f_t]), into `out`.
        let out = &mut out[..2 * n];
        let (w0, w1, w2) = &self.wall;
        let (ha, hb) = (grow(a, n * h), grow(b, n * h));
        w0.forward(x, n, ha);
        relu_in_place(ha);
        w1.forward(ha, n, hb);
        relu_in_place(hb);
        w2.forward(hb, n, out);

        // φ_ij for j > i, row i of the N × N table; then φ_ji = φ_ij.
        let (p0, p1, p2) = &self.pair;
        let phi = grow(message, n * n);
        for i in 0..n.saturating_sub(1) {
            let rows = n - 1 - i;
            let radial = grow(nodes, 3 * rows);
            for (r, j) in radial.chunks_exact_mut(3).zip(i + 1..n) {
                let (_, _, d) = apart(&x[2 * i..][..2], &x[2 * j..][..2]);
                r.copy_from_slice(&[d, d * d, 1.0 / (d + INVERSE_DISTANCE_OFFSET)]);
            }
            let (ha, hb) = (grow(a, rows * h), grow(b, rows * h));
            p0.forward(radial, rows, ha);
            relu_in_place(ha);
            p1.forward(ha, rows, hb);
            relu_in_place(hb);
            p2.forward(hb, rows, &mut phi[i * n + i + 1..(i + 1) * n]);
        }
        for i in 0..n {
            for j in 0..i {
                phi[i * n + j] = phi[j * n + i];
            }
        }

        // Φ_i = (w_i + Σ_{j ≠ i} φ_ij (x_i − x_j) / d_ij) / (σ(t) + ε).
        for (i, o) in out.chunks_exact_mut(2).enumerate() {
            let x_i = &x[2 * i..][..2];
            let mut push = [0.0f32; 2];
            for j in (0..n).filter(|&j| j != i) {
                let (dx, dy, d) = apart(x_i, &x[2 * j..][..2]);
                let m = phi[i * n + j];
                push[0] += m * dx / d;
                push[1] += m * dy / d;
            }
            for (o, p) in o.iter_mut().zip(push) {
                *o = (*o + p) / self.divisor;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::ball_gnn::dump;
    use super::*;

    fn values(n: usize, seed: u32, scale: f32) -> Vec<f32> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                ((s >> 8) as f32 / (1 << 23) as f32 - 1.0) * scale
            })
            .collect()
    }

    fn params(h: usize, e: usize) -> Parameters {
        let mut seed = 31;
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
        linear(&mut p, "time_embed.1", e, e);
        linear(&mut p, "pair_distance", h, 3);
        linear(&mut p, "pair_mlp.1", h, h);
        linear(&mut p, "pair_mlp.3", 1, h);
        linear(&mut p, "wall.0", h, 2 + e);
        linear(&mut p, "wall.2", h, h);
        linear(&mut p, "wall.4", 2, h);
        p.insert("pair_time.weight", vec![h, e], values(h * e, 3, 0.3))
            .unwrap();
        p.insert("time_embed.0.W", vec![e / 2], values(e / 2, 5, 30.0))
            .unwrap();
        p
    }

    fn spec() -> BallPairSpec {
        BallPairSpec {
            t: 0.01,
            sigma: 25.0,
            std_eps: 1e-7,
        }
    }

    fn scenes(batch: usize, n: usize, seed: u32) -> Vec<f32> {
        let v = values(batch * n * 2, seed, 1.0);
        (0..batch * n)
            .flat_map(|k| [v[2 * k], v[2 * k + 1], (k % 3) as f32])
            .collect()
    }

    fn run(net: &BallPair, states: &[f32], batch: usize, n: usize) -> Vec<f32> {
        let mut out = vec![0.0; batch * 2 * n];
        net.evaluate(states, batch, n, &mut out, &mut BallScratch::default())
            .unwrap();
        out
    }

    /// The module's forward, literally (every ordered pair, f64), for one scene.
    fn reference(p: &Parameters, s: &[f32]) -> Vec<f64> {
        let get = |name: &str| -> (Vec<usize>, Vec<f64>) {
            let shape = p.shape(name).unwrap().to_vec();
            let data = p.get(name, &shape).unwrap().iter().map(|&v| f64::from(v));
            (shape, data.collect())
        };
        let relu = |v: Vec<f64>| -> Vec<f64> { v.into_iter().map(|x| x.max(0.0)).collect() };
        let lin = |name: &str, x: &[f64], bias: bool| -> Vec<f64> {
            let (shape, w) = get(&format!("{name}.weight"));
            (0..shape[0])
                .map(|o| {
                    let b = if bias {
                        get(&format!("{name}.bias")).1[o]
                    } else {
                        0.0
                    };
                    b + (0..shape[1])
                        .map(|k| w[o * shape[1] + k] * x[k])
                        .sum::<f64>()
                })
                .collect()
        };
        let (_, w) = get("time_embed.0.W");
        let angle: Vec<f64> = w
            .iter()
            .map(|w| 0.01 * w * 2.0 * std::f64::consts::PI)
            .collect();
        let fourier: Vec<f64> = angle
            .iter()
            .map(|a| a.sin())
            .chain(angle.iter().map(|a| a.cos()))
            .collect();
        let f_t = relu(lin("time_embed.1", &fourier, true));
        let n = s.len() / 3;
        let x = |i: usize| [f64::from(s[3 * i]), f64::from(s[3 * i + 1])];
        let mut out = Vec::new();
        for i in 0..n {
            let input: Vec<f64> = x(i).into_iter().chain(f_t.iter().copied()).collect();
            let own = lin(
                "wall.4",
                &relu(lin("wall.2", &relu(lin("wall.0", &input, true)), true)),
                true,
            );
            let mut total = [own[0], own[1]];
            for j in (0..n).filter(|&j| j != i) {
                let a = [x(i)[0] - x(j)[0], x(i)[1] - x(j)[1]];
                let d = (a[0] * a[0] + a[1] * a[1] + 1e-12).sqrt();
                let hidden: Vec<f64> = lin("pair_distance", &[d, d * d, 1.0 / (d + 0.05)], true)
                    .iter()
                    .zip(lin("pair_time", &f_t, false))
                    .map(|(a, b)| a + b)
                    .collect();
                let m = lin(
                    "pair_mlp.3",
                    &relu(lin("pair_mlp.1", &relu(hidden), true)),
                    true,
                )[0];
                total[0] += m * a[0] / d;
                total[1] += m * a[1] / d;
            }
            out.extend(total);
        }
        let std = ((2.0 * 25f64.ln() * 0.01).exp_m1() / (2.0 * 25f64.ln())).sqrt();
        out.iter().map(|v| v / (std + 1e-7)).collect()
    }

    #[test]
    fn it_matches_the_literal_forward() {
        let p = params(16, 8);
        let net = BallPair::new(spec(), &p).unwrap();
        for n in [1, 2, 6] {
            let states = scenes(3, n, 17);
            let out = run(&net, &states, 3, n);
            for (row, s) in states.chunks_exact(3 * n).enumerate() {
                for (g, e) in out[row * 2 * n..][..2 * n].iter().zip(reference(&p, s)) {
                    assert!(
                        (f64::from(*g) - e).abs() <= 1e-4 * e.abs().max(1.0),
                        "N = {n}: {g} vs {e}"
                    );
                }
            }
        }
    }

    /// A constant push k and a constant wall score (a, b), by hand: zero weights, biases.
    fn constant_params(k: f32, wall: [f32; 2]) -> Parameters {
        let (h, e) = (4, 2);
        let mut p = Parameters::new();
        let mut put = |name: &str, shape: Vec<usize>, data: Vec<f32>| {
            p.insert(name, shape, data).unwrap();
        };
        put("time_embed.0.W", vec![1], vec![3.0]);
        put("time_embed.1.weight", vec![e, e], vec![1.0; e * e]);
        put("time_embed.1.bias", vec![e], vec![0.0; e]);
        put("pair_distance.weight", vec![h, 3], vec![0.0; h * 3]);
        put("pair_distance.bias", vec![h], vec![1.0; h]);
        put("pair_time.weight", vec![h, e], vec![0.0; h * e]);
        put("pair_mlp.1.weight", vec![h, h], vec![0.0; h * h]);
        put("pair_mlp.1.bias", vec![h], vec![1.0; h]);
        put("pair_mlp.3.weight", vec![1, h], vec![0.0; h]);
        put("pair_mlp.3.bias", vec![1], vec![k]);
        put("wall.0.weight", vec![h, 2 + e], vec![0.0; h * (2 + e)]);
        put("wall.0.bias", vec![h], vec![0.0; h]);
        put("wall.2.weight", vec![h, h], vec![0.0; h * h]);
        put("wall.2.bias", vec![h], vec![0.0; h]);
        put("wall.4.weight", vec![2, h], vec![0.0; 2 * h]);
        put("wall.4.bias", vec![2], wall.to_vec());
        p
    }

    #[test]
    fn a_hand_checked_push_between_balls() {
        let net = BallPair::new(spec(), &constant_params(2.0, [0.5, -1.0])).unwrap();
        let divisor = output_divisor(0.01, 25.0, 1e-7).unwrap();
        // Two balls on the x axis: pushed apart by 2 along ±x; the wall adds (0.5, −1).
        let out = run(&net, &[0.0, 0.0, 0.0, 0.5, 0.0, 1.0], 1, 2);
        for (g, e) in out.iter().zip([-1.5, -1.0, 2.5, -1.0]) {
            assert!((g * divisor - e).abs() < 1e-6, "{out:?}");
        }
        // Three in a right angle: ball 0 is pushed by 2 (−1, 0) + 2 (0, −1).
        let out = run(&net, &[0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.4, 0.0], 1, 3);
        assert!(
            (out[0] * divisor - (0.5 - 2.0)).abs() < 1e-6
                && (out[1] * divisor - (-1.0 - 2.0)).abs() < 1e-6,
            "{out:?}"
        );
        // Coincident balls push each other nowhere.
        let out = run(&net, &[0.2, 0.2, 0.0, 0.2, 0.2, 0.0], 1, 2);
        for (g, e) in out.iter().zip([0.5, -1.0, 0.5, -1.0]) {
            assert!((g * divisor - e).abs() < 1e-6, "{out:?}");
        }
    }

    #[test]
    fn one_ball_has_its_wall_score_only() {
        let net = BallPair::new(spec(), &constant_params(2.0, [0.5, -1.0])).unwrap();
        let divisor = output_divisor(0.01, 25.0, 1e-7).unwrap();
        let out = run(&net, &[0.3, -0.7, 2.0, -0.1, 0.4, 0.0], 2, 1);
        for (g, e) in out.iter().zip([0.5, -1.0, 0.5, -1.0]) {
            assert!((g * divisor - e).abs() < 1e-6, "{out:?}");
        }
        let random = BallPair::new(spec(), &params(16, 8)).unwrap();
        let s = [0.3, -0.7, 2.0];
        for (g, e) in run(&random, &s, 1, 1)
            .iter()
            .zip(reference(&params(16, 8), &s))
        {
            assert!((f64::from(*g) - e).abs() <= 1e-4 * e.abs().max(1.0));
        }
    }

    #[test]
    fn a_row_gives_the_same_bits_alone_and_in_any_batch() {
        let net = BallPair::new(spec(), &params(64, 32)).unwrap();
        let (batch, n) = (37, 21);
        let states = scenes(batch, n, 8);
        let all = run(&net, &states, batch, n);
        assert!(all.iter().all(|v| v.is_finite()) && all.iter().any(|v| *v != 0.0));
        let mut scratch = BallScratch::default();
        for row in [0, 3, 18, 36] {
            let mut one = vec![0.0; 2 * n];
            net.evaluate(
                &states[row * 3 * n..][..3 * n],
                1,
                n,
                &mut one,
                &mut scratch,
            )
            .unwrap();
            assert_eq!(one, all[row * 2 * n..][..2 * n], "row {row}");
        }
        // Classes are not read; any number of balls is.
        let mut other = states.clone();
        other.iter_mut().skip(2).step_by(3).for_each(|c| *c = 17.0);
        assert_eq!(run(&net, &other, batch, n), all);
        assert!(
            run(&net, &scenes(2, 30, 6), 2, 30)
                .iter()
                .all(|v| v.is_finite())
        );
    }

    #[test]
    fn missing_or_misshapen_parameters_are_named() {
        let good = params(16, 8);
        assert!(BallPair::new(spec(), &good).is_ok());
        for (name, shape) in [
            ("pair_time.weight", vec![16, 7]),
            ("pair_distance.weight", vec![16, 2]),
            ("pair_mlp.3.weight", vec![2, 16]),
            ("wall.0.weight", vec![16, 9]),
            ("wall.4.bias", vec![3]),
        ] {
            let mut p = good.clone();
            let count = shape.iter().product();
            p.insert(name, shape, vec![0.1; count]).unwrap();
            let err = BallPair::new(spec(), &p).unwrap_err();
            assert!(err.to_string().contains(name), "{name}: {err}");
        }
        let mut bare = Parameters::new();
        bare.insert("time_embed.0.W", vec![1], vec![0.0]).unwrap();
        let err = BallPair::new(spec(), &bare).unwrap_err();
        assert!(matches!(err, NetworkError::Missing(_)), "{err}");
        let bad = BallPairSpec {
            sigma: 1.0,
            ..spec()
        };
        assert!(BallPair::new(bad, &good).is_err());
        let net = BallPair::new(spec(), &good).unwrap();
        let mut sc = BallScratch::default();
        assert!(
            net.evaluate(&[0.0; 3], 1, 0, &mut [0.0; 2], &mut sc)
                .is_err()
        );
        assert!(
            net.evaluate(&[0.0; 6], 1, 2, &mut [0.0; 3], &mut sc)
                .is_err()
        );
    }

    /// Agreement with TorchScript on the shipped support field: set
    /// `DUALGF_BALL_AGREEMENT` to a folder holding `balls-support.bin` and run with
    /// `--ignored`.
    #[test]
    #[ignore]
    fn it_agrees_with_torchscript_on_the_shipped_field() {
        let dir = std::env::var("DUALGF_BALL_AGREEMENT").expect("DUALGF_BALL_AGREEMENT");
        let records = dump::read(&std::path::Path::new(&dir).join("balls-support.bin"));
        let net = BallPair::new(spec(), &dump::parameters(&records)).unwrap();
        let mut worst = 0.0f64;
        for (name, (shape, states)) in &records {
            let Some(case) = name.strip_prefix("states/") else {
                continue;
            };
            let (batch, n) = (shape[0], shape[1] / 3);
            let got = run(&net, states, batch, n);
            let error = dump::max_error(&got, &records[&format!("out/{case}")].1);
            println!("balls-support {case} (B = {batch}, N = {n}): max error {error:.3e}");
            worst = worst.max(error);
        }
        println!("balls-support: max error {worst:.3e}");
        assert!(worst <= 1e-4, "{worst}");
    }

    /// Time per call at N = 21 (run in release with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn timing() {
        let net = BallPair::new(spec(), &params(64, 32)).unwrap();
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
                "ball-pair B = {batch}, N = {n}: {:.1} µs per call",
                per * 1e6
            );
        }
    }
}

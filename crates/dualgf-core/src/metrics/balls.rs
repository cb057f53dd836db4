//! Metrics of Ball Rearrangement (App. B.1, B.2, D.5).
//!
//! A scene of `N` balls is a flat slice `[x_0, y_0, x_1, y_1, …]` of **normalised** positions
//! (metres / [`POSITION_SCALE`], so the arena is `[−1, 1]²`) and a slice of `N` class labels
//! in `{0, 1, 2}` (red, green, blue). Any `N` works; the paper uses 21 = 3 classes × 7.
//!
//! - pseudo-likelihoods `F_proxy` (App. B.1): [`clustering_likelihood`] (Eq. 15, also as
//!   [`clustering_log_likelihood`]), [`circling_likelihood`] and
//!   [`circling_clustering_likelihood`];
//! - the coverage score CS (App. B.2): [`coverage_score`], on the state distance
//!   [`state_distance`] built from the Chamfer-L1 distance [`chamfer_l1`];
//! - the relaxed success of App. D.5: [`success_from_collisions`].
//!
//! Where the paper is vague or garbled, the formulas follow the authors' reference code
//! (EbOR's pseudo-likelihoods and TarGF's evaluation); each function says where. Everything
//! is computed in `f64`.
//!
//! # Panics
//!
//! The functions that take classes panic when `positions.len() != 2 · classes.len()` or a
//! label is greater than 2; the others say when they panic.

use std::f64::consts::{PI, TAU};

// The six modes `c_k` of Eq. 15 (the simulation's table, shared with its Clustering
// sampler): `ASSIGNMENTS[k][class]` is the index of the centre (at angle `index · 120°`)
// that the class occupies in mode `k`.
use dualgf_sim::balls::CLUSTER_ASSIGNMENTS as ASSIGNMENTS;
/// Number of ball classes (red, green, blue), the simulation's.
pub use dualgf_sim::balls::NUM_CLASSES;

/// Metres per normalised unit: the wall half-width 0.3 m less the ball radius 0.025 m, that
/// is [`BallConfig::position_scale`] of the default configuration.
///
/// A literal, not the config's value: the config computes it in `f32` (widened, it would be
/// 0.275 + 6·10⁻⁹), and `0.3 − 0.025` in `f64` is 0.27499999999999997, while the metrics
/// follow the reference code's `f64` 0.275. A test checks that it rounds to the config's
/// value.
///
/// [`BallConfig::position_scale`]: dualgf_sim::balls::BallConfig::position_scale
pub const POSITION_SCALE: f64 = 0.275;

/// Radius, in metres, of the circle that carries the three cluster centres of Eq. 15: the
/// simulation's [`CLUSTER_RADIUS`](dualgf_sim::balls::CLUSTER_RADIUS), the default
/// `cluster_radius` of its Clustering sampler.
pub const CLUSTER_CENTRE_RADIUS: f64 = dualgf_sim::balls::CLUSTER_RADIUS;

/// Standard deviation, in metres per coordinate, of a ball about its cluster centre (Eq. 15's
/// `0.05 I`, read as the reference code reads it: σ = 0.05 m, not a variance): the
/// simulation's [`CLUSTER_STD`](dualgf_sim::balls::CLUSTER_STD).
pub const CLUSTER_STD: f64 = dualgf_sim::balls::CLUSTER_STD;

/// `log p_GMM(s)` of Eq. 15, the log of [`clustering_likelihood`], without underflow.
///
/// The three class centres lie on a circle of radius [`CLUSTER_CENTRE_RADIUS`] at angles 0°,
/// 120° and 240°; the six modes `c_k` are the six assignments of the classes to them, each
/// with weight `p(C = c_k) = 1/6`. Given the mode, each ball of class `j` is independently
/// `N(C_j^k, σ² I)` with σ = [`CLUSTER_STD`]. As in the reference code the positions are
/// first turned back into metres (× [`POSITION_SCALE`]) and each coordinate contributes
/// `φ((x − c)/σ)` with `φ` the standard-normal pdf, **not divided by σ**:
///
/// `log F = log (1/6) Σ_k exp(Σ_i Σ_d log φ((x_id − C_{class(i),d}^k)/σ))`,
///
/// evaluated by log-sum-exp over the six modes. Zero balls give `log 1 = 0`.
pub fn clustering_log_likelihood(positions_norm: &[f32], classes: &[u8]) -> f64 {
    check_scene(positions_norm, classes);
    let centres: [[f64; 2]; NUM_CLASSES] = std::array::from_fn(|k| {
        let angle = k as f64 * TAU / NUM_CLASSES as f64;
        [
            CLUSTER_CENTRE_RADIUS * angle.cos(),
            CLUSTER_CENTRE_RADIUS * angle.sin(),
        ]
    });
    // squares[class][centre] = Σ over the class's balls of ‖(x − centre)/σ‖².
    let mut squares = [[0.0f64; NUM_CLASSES]; NUM_CLASSES];
    for (p, &class) in points(positions_norm).zip(classes) {
        let x = [p[0] * POSITION_SCALE, p[1] * POSITION_SCALE];
        for (square, centre) in squares[class as usize].iter_mut().zip(&centres) {
            let zx = (x[0] - centre[0]) / CLUSTER_STD;
            let zy = (x[1] - centre[1]) / CLUSTER_STD;
            *square += zx * zx + zy * zy;
        }
    }
    // log Π φ(z) = −½ Σ z² − (2N)·½ log 2π.
    let log_normaliser = -(classes.len() as f64) * TAU.ln();
    let mode_logs = ASSIGNMENTS.map(|assignment| {
        let square: f64 = (0..NUM_CLASSES)
            .map(|class| squares[class][assignment[class]])
            .sum();
        log_normaliser - 0.5 * square
    });
    log_sum_exp(&mode_logs) - (ASSIGNMENTS.len() as f64).ln()
}

/// The Clustering pseudo-likelihood `F_proxy = p_GMM(s)` of Eq. 15 (App. B.1).
///
/// `exp` of [`clustering_log_likelihood`], which says how it is computed. For 21 balls the
/// value is far below 1 even at a mode (each coordinate contributes at most
/// `φ(0) ≈ 0.399`), and underflows to 0 for a scene far from every mode: compare scenes
/// with the log.
pub fn clustering_likelihood(positions_norm: &[f32], classes: &[u8]) -> f64 {
    clustering_log_likelihood(positions_norm, classes).exp()
}

/// The Circling pseudo-likelihood `F_proxy = exp(−(σ_θ + σ_r))` (App. B.1).
///
/// As in the reference code: the positions are centred on their mean (the centre of
/// gravity) and divided by their largest absolute coordinate; `σ_r` is the standard
/// deviation of the balls' distances to the centre, and `σ_θ` that of the `N` gaps between
/// the sorted angles `atan2(y, x)`, the wrap-around gap `θ_0 + 2π − θ_{N−1}` included. Both
/// are population deviations (numpy's default, `ddof = 0`). The paper's definition of `σ_r`
/// omits the division; it matters, since the value then does not depend on the circle's
/// size.
///
/// `N` equally spaced balls on a circle score 1. When all the balls coincide there is
/// nothing to divide by and the positions are left as centred.
///
/// # Panics
///
/// When `positions_norm` is empty or has an odd length.
pub fn circling_likelihood(positions_norm: &[f32]) -> f64 {
    let centred = centred_normalised(positions_norm);
    let angles = angles(&centred);
    (-(angle_gap_std(&angles) + radius_std(&centred))).exp()
}

/// The Circling + Clustering pseudo-likelihood (App. B.1), in the reference code's form:
/// `F_proxy = exp(−(σ_θ + σ_r)) · exp(σ_inter − σ_intra)`.
///
/// The first factor is [`circling_likelihood`]. With the positions centred on the centroid
/// of all balls and divided by their largest absolute coordinate (as there), and `θ_i` the
/// angle of ball `i` about that centroid:
///
/// - `σ_intra = Σ_j std_{i ∈ j} ‖u_i − ū_j‖`, where `u_i = (cos θ_i, sin θ_i)` and `ū_j` is
///   the mean of class `j`'s unit vectors (not renormalised). This is the paper's
///   `σ_R + σ_G + σ_B`, whose definition ("the standard deviation of the angle between two
///   adjacent red balls") is garbled;
/// - `σ_inter` is the population standard deviation of the `2 · 3` numbers that make up the
///   three class centroids (of the centred, normalised positions), pooled; the paper's `σ_C`.
///
/// The paper's equation has `−σ_C` and its text `+σ_C`; the reference uses `+`, as here.
/// A class with no ball is left out of both sums.
///
/// **Caveat (of the reference formula).** `σ_intra` is the spread of the distances to the
/// class mean, not their size: a class spread evenly around the whole circle has all its
/// distances ≈ 1 and `σ_intra ≈ 0`. So an evenly interleaved colouring (R, G, B, R, G, B, …
/// of 21 balls) scores `exp(0) = 1` times the circling factor, above the contiguous arcs
/// that the task asks for (≈ 0.90 for 21 balls). Random colourings mostly score lower
/// (median ≈ 0.73), but about 1 % of them score higher than the contiguous one.
///
/// # Panics
///
/// When `classes` is empty, besides the cases of the module.
pub fn circling_clustering_likelihood(positions_norm: &[f32], classes: &[u8]) -> f64 {
    check_scene(positions_norm, classes);
    let centred = centred_normalised(positions_norm);
    let angles = angles(&centred);
    let circling = (-(angle_gap_std(&angles) + radius_std(&centred))).exp();
    let mut sigma_intra = 0.0;
    let mut centroid_coordinates = Vec::with_capacity(2 * NUM_CLASSES);
    for class in 0..NUM_CLASSES as u8 {
        let members: Vec<usize> = (0..classes.len())
            .filter(|&i| classes[i] == class)
            .collect();
        if members.is_empty() {
            continue;
        }
        let units: Vec<[f64; 2]> = members
            .iter()
            .map(|&i| [angles[i].cos(), angles[i].sin()])
            .collect();
        sigma_intra += distance_to_mean_std(&units);
        let centroid = mean_point(members.iter().map(|&i| centred[i]));
        centroid_coordinates.extend(centroid);
    }
    let sigma_inter = std(&centroid_coordinates);
    circling * (sigma_inter - sigma_intra).exp()
}

/// The Chamfer-L1 distance of two point sets (flat `[x, y, …]` slices, any units):
/// the mean over `a` of the L1 distance to the nearest point of `b`, plus the mean over `b`
/// of the L1 distance to the nearest point of `a`.
///
/// As in the reference (`sklearn` `NearestNeighbors` with metric `l1`). Symmetric, 0 for
/// identical sets.
///
/// # Panics
///
/// When a slice is empty or has an odd length.
pub fn chamfer_l1(a: &[f32], b: &[f32]) -> f64 {
    assert!(
        a.len().is_multiple_of(2) && b.len().is_multiple_of(2),
        "point slices need an even length, got {} and {}",
        a.len(),
        b.len()
    );
    assert!(
        !a.is_empty() && !b.is_empty(),
        "Chamfer needs two non-empty sets"
    );
    let a: Vec<[f64; 2]> = points(a).collect();
    let b: Vec<[f64; 2]> = points(b).collect();
    chamfer(&a, &b)
}

/// The distance `d(s, s′)` of two scenes of the same balls, used by the coverage score
/// (App. B.2), on normalised positions.
///
/// With `per_class`, the sum over the classes of the Chamfer-L1 distance between the two
/// scenes' balls of that class ("summing the CDs between each pile of balls by category");
/// a class with no ball adds nothing. Without, one Chamfer-L1 distance over all balls. The
/// reference uses the per-class form for the tasks with "Cluster" in their name
/// (Clustering, Circling + Clustering) and the global one for Circling.
///
/// # Panics
///
/// When either scene does not match `classes`, or there are no balls.
pub fn state_distance(a: &[f32], b: &[f32], classes: &[u8], per_class: bool) -> f64 {
    check_scene(a, classes);
    check_scene(b, classes);
    assert!(!classes.is_empty(), "a scene needs at least one ball");
    let a: Vec<[f64; 2]> = points(a).collect();
    let b: Vec<[f64; 2]> = points(b).collect();
    if !per_class {
        return chamfer(&a, &b);
    }
    (0..NUM_CLASSES as u8)
        .map(|class| {
            let pick = |s: &[[f64; 2]]| -> Vec<[f64; 2]> {
                s.iter()
                    .zip(classes)
                    .filter(|(_, c)| **c == class)
                    .map(|(p, _)| *p)
                    .collect()
            };
            let (pa, pb) = (pick(&a), pick(&b));
            if pa.is_empty() {
                0.0
            } else {
                chamfer(&pa, &pb)
            }
        })
        .sum()
}

/// The coverage score CS (App. B.2), the Minimal Matching Distance of Achlioptas et al.:
/// `CS = (1/|S_gt|) Σ_{s_gt ∈ S_gt} min_{s_T ∈ S_T} d(s_gt, s_T)`, lower is better.
///
/// `final_states` holds the terminal states `S_T` of a method and `reference` the fixed
/// target examples `S_gt`, each a flat concatenation of scenes of `2 · classes.len()`
/// normalised coordinates, all with the same `classes`; `d` is [`state_distance`] with
/// `per_class`. App. B writes a sum over `S_gt`; the reference code takes the **mean**, and
/// so does this function (the sum is `|S_gt|` times it).
///
/// # Panics
///
/// When there are no balls, a slice is not a whole number of scenes, or either set is
/// empty.
pub fn coverage_score(
    final_states: &[f32],
    reference: &[f32],
    classes: &[u8],
    per_class: bool,
) -> f64 {
    let scene = 2 * classes.len();
    assert!(scene > 0, "a scene needs at least one ball");
    assert!(
        final_states.len().is_multiple_of(scene) && reference.len().is_multiple_of(scene),
        "state slices must hold whole scenes of {scene} values, got {} and {}",
        final_states.len(),
        reference.len()
    );
    assert!(
        !final_states.is_empty() && !reference.is_empty(),
        "coverage needs at least one final state and one reference state"
    );
    let total: f64 = reference
        .chunks_exact(scene)
        .map(|gt| {
            final_states
                .chunks_exact(scene)
                .map(|s| state_distance(gt, s, classes, per_class))
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    total / (reference.len() / scene) as f64
}

/// The relaxed success of App. D.5: an episode succeeds when it has **fewer** than
/// `threshold` collisions.
///
/// The paper sets the threshold to the number of objects (21 for Ball Rearrangement), since
/// with that many objects a collision-free episode is rare; the SR is the fraction of
/// `true`. `per_episode_collisions` are the collision counts summed over each episode's
/// steps (for balls, colliding pairs per step, as the simulation counts them).
pub fn success_from_collisions(per_episode_collisions: &[u64], threshold: u64) -> Vec<bool> {
    per_episode_collisions
        .iter()
        .map(|&c| c < threshold)
        .collect()
}

/// Checks that `positions` holds one `(x, y)` per class label and that the labels are valid.
fn check_scene(positions: &[f32], classes: &[u8]) {
    assert_eq!(
        positions.len(),
        2 * classes.len(),
        "positions must hold 2 values per ball ({} balls)",
        classes.len()
    );
    if let Some(bad) = classes.iter().find(|c| **c as usize >= NUM_CLASSES) {
        panic!("class labels must be below {NUM_CLASSES}, got {bad}");
    }
}

/// The points of a flat `[x, y, …]` slice, in `f64`.
fn points(flat: &[f32]) -> impl Iterator<Item = [f64; 2]> + '_ {
    flat.chunks_exact(2).map(|p| [p[0] as f64, p[1] as f64])
}

/// The mean of some points.
fn mean_point(points: impl Iterator<Item = [f64; 2]>) -> [f64; 2] {
    let (mut sum, mut n) = ([0.0, 0.0], 0usize);
    for p in points {
        sum[0] += p[0];
        sum[1] += p[1];
        n += 1;
    }
    [sum[0] / n as f64, sum[1] / n as f64]
}

/// Population standard deviation (`ddof = 0`); 0 for no values.
fn std(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt()
}

/// `log Σ exp(l)` without overflow or underflow.
fn log_sum_exp(logs: &[f64]) -> f64 {
    let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + logs.iter().map(|l| (l - max).exp()).sum::<f64>().ln()
}

/// The positions centred on their mean and divided by their largest absolute coordinate
/// (left undivided when that is 0, i.e. all balls coincide).
fn centred_normalised(positions: &[f32]) -> Vec<[f64; 2]> {
    assert!(
        !positions.is_empty() && positions.len().is_multiple_of(2),
        "positions must hold (x, y) of at least one ball, got {} values",
        positions.len()
    );
    let mean = mean_point(points(positions));
    let centred: Vec<[f64; 2]> = points(positions)
        .map(|p| [p[0] - mean[0], p[1] - mean[1]])
        .collect();
    let scale = centred
        .iter()
        .flat_map(|p| [p[0].abs(), p[1].abs()])
        .fold(0.0, f64::max);
    if scale > 0.0 {
        centred
            .into_iter()
            .map(|p| [p[0] / scale, p[1] / scale])
            .collect()
    } else {
        centred
    }
}

/// `atan2(y, x)` of each point, in `(−π, π]`.
fn angles(points: &[[f64; 2]]) -> Vec<f64> {
    points.iter().map(|p| p[1].atan2(p[0])).collect()
}

/// `σ_r`: the standard deviation of the points' distances to the origin.
fn radius_std(points: &[[f64; 2]]) -> f64 {
    let radii: Vec<f64> = points.iter().map(|p| p[0].hypot(p[1])).collect();
    std(&radii)
}

/// `σ_θ`: the standard deviation of the gaps between the sorted angles, the wrap-around gap
/// `θ_0 + 2π − θ_{N−1}` included (so the `N` gaps add up to 2π).
fn angle_gap_std(angles: &[f64]) -> f64 {
    let mut sorted = angles.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut gaps = Vec::with_capacity(sorted.len());
    if let (Some(first), Some(last)) = (sorted.first(), sorted.last()) {
        gaps.push(first + 2.0 * PI - last);
    }
    gaps.extend(sorted.windows(2).map(|w| w[1] - w[0]));
    std(&gaps)
}

/// The standard deviation of the points' distances to their mean.
fn distance_to_mean_std(points: &[[f64; 2]]) -> f64 {
    let mean = mean_point(points.iter().copied());
    let distances: Vec<f64> = points
        .iter()
        .map(|p| (p[0] - mean[0]).hypot(p[1] - mean[1]))
        .collect();
    std(&distances)
}

/// Chamfer-L1 of two non-empty point sets.
fn chamfer(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    mean_nearest_l1(a, b) + mean_nearest_l1(b, a)
}

/// The mean over `from` of the L1 distance to the nearest point of `to`.
fn mean_nearest_l1(from: &[[f64; 2]], to: &[[f64; 2]]) -> f64 {
    let total: f64 = from
        .iter()
        .map(|p| {
            to.iter()
                .map(|q| (p[0] - q[0]).abs() + (p[1] - q[1]).abs())
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    total / from.len() as f64
}

/// The pseudo-likelihood of `task` (App. B.1) of each normalised ball state in `states`
/// (rows of `3N` values `[x, y, class]` per ball, as `dualgf_sim::balls::encoding` lays
/// them out). Circling ignores the classes.
pub fn task_likelihoods(task: dualgf_sim::balls::BallTask, states: &[f32], dim: usize) -> Vec<f64> {
    use dualgf_sim::balls::BallTask;
    states
        .chunks_exact(dim)
        .map(|row| {
            let (flat, classes) = split_states(row, dim);
            match task {
                BallTask::Circling => circling_likelihood(&flat),
                BallTask::Clustering => clustering_likelihood(&flat, &classes),
                BallTask::CirclingClustering => circling_clustering_likelihood(&flat, &classes),
            }
        })
        .collect()
}

/// Positions (normalised, flat) and class labels of ball states laid out as
/// `dualgf_sim::balls::encoding` does (`[x, y, class]` per ball), `dim` values a state.
fn split_states(states: &[f32], dim: usize) -> (Vec<f32>, Vec<u8>) {
    use dualgf_sim::balls::encoding::BALL_WIDTH;
    let mut positions = Vec::with_capacity(states.len() / BALL_WIDTH * 2);
    let mut classes = Vec::new();
    for (k, row) in states.chunks_exact(dim).enumerate() {
        for ball in row.chunks_exact(BALL_WIDTH) {
            positions.extend_from_slice(&ball[..2]);
            if k == 0 {
                classes.push(ball[2].round().clamp(0.0, 2.0) as u8);
            }
        }
    }
    (positions, classes)
}

/// The coverage score (App. B.2) of `task` between terminal ball states `final_states` and
/// the fixed target examples `reference` (both rows of `dim` values; the balls' classes
/// are read from the first reference state). Chamfer distances are summed per class for
/// Clustering and Circling+Clustering, one Chamfer over all balls for Circling (as the
/// reference code does).
pub fn task_coverage(
    task: dualgf_sim::balls::BallTask,
    final_states: &[f32],
    reference: &[f32],
    dim: usize,
) -> f64 {
    let (finals, _) = split_states(final_states, dim);
    let (refs, classes) = split_states(reference, dim);
    let per_class = task != dualgf_sim::balls::BallTask::Circling;
    coverage_score(&finals, &refs, &classes, per_class)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;
    use rand::seq::SliceRandom;

    /// `n` equally spaced points on a circle, flat and normalised.
    fn circle(n: usize, centre: [f32; 2], radius: f32, phase: f32) -> Vec<f32> {
        (0..n)
            .flat_map(|k| {
                let a = phase + k as f32 * std::f32::consts::TAU / n as f32;
                [centre[0] + radius * a.cos(), centre[1] + radius * a.sin()]
            })
            .collect()
    }

    /// 21 balls, class-major: 7 of class 0, then 7 of class 1, then 7 of class 2.
    fn class_major(n_per_class: usize) -> Vec<u8> {
        (0..3 * n_per_class)
            .map(|i| (i / n_per_class) as u8)
            .collect()
    }

    /// The normalised position of the Eq. 15 centre at `index · 120°`.
    fn centre_norm(index: usize) -> [f32; 2] {
        let a = index as f64 * TAU / 3.0;
        [
            (CLUSTER_CENTRE_RADIUS * a.cos() / POSITION_SCALE) as f32,
            (CLUSTER_CENTRE_RADIUS * a.sin() / POSITION_SCALE) as f32,
        ]
    }

    fn phi(z: f64) -> f64 {
        (-0.5 * z * z).exp() / TAU.sqrt()
    }

    #[test]
    fn a_perfect_circle_has_circling_likelihood_one() {
        for (n, centre, radius, phase) in [
            (21, [0.1, -0.2], 0.7, 0.3),
            (21, [0.0, 0.0], 0.61, 0.0),
            (30, [-0.3, 0.2], 0.5, 1.0),
        ] {
            let pl = circling_likelihood(&circle(n, centre, radius, phase));
            assert!((pl - 1.0).abs() < 1e-6, "n = {n}: {pl}");
        }
    }

    #[test]
    fn random_positions_are_less_circular_than_a_circle() {
        let mut rng = dualgf_sim::seeding::stream(7, 0xba11, 0);
        for _ in 0..20 {
            let p: Vec<f32> = (0..42).map(|_| rng.random_range(-1.0..1.0)).collect();
            let pl = circling_likelihood(&p);
            assert!(pl < 0.9, "{pl}");
        }
    }

    #[test]
    fn circling_likelihood_matches_a_hand_computation() {
        // A square with one corner pulled in: centred, the points are (1, 0), (0, 1),
        // (−1, 0), (0, −0.5) shifted by the mean (0, 0.125).
        let p = [1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -0.5];
        let mean = [0.0, 0.125];
        let centred: Vec<[f64; 2]> = p
            .chunks(2)
            .map(|q| [q[0] as f64 - mean[0], q[1] as f64 - mean[1]])
            .collect();
        let scale = 1.0; // largest |coordinate|: the x of (±1, −0.125)
        let radii: Vec<f64> = centred
            .iter()
            .map(|q| (q[0] / scale).hypot(q[1] / scale))
            .collect();
        let mut angles: Vec<f64> = centred.iter().map(|q| q[1].atan2(q[0])).collect();
        angles.sort_by(f64::total_cmp);
        let gaps = [
            angles[1] - angles[0],
            angles[2] - angles[1],
            angles[3] - angles[2],
            angles[0] + TAU - angles[3],
        ];
        let expected = (-(std(&gaps) + std(&radii))).exp();
        assert!((circling_likelihood(&p) - expected).abs() < 1e-12);
        // σ of [a, b] is |a − b|/2: check the helper on a hand case.
        assert!((std(&[1.0, 3.0]) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn clustering_matches_the_direct_formula_for_one_ball_per_class() {
        let p = [0.5f32, 0.1, -0.2, 0.4, -0.3, -0.6];
        let classes = [0u8, 1, 2];
        let centres: Vec<[f64; 2]> = (0..3)
            .map(|k| {
                let a = k as f64 * 2.0 * PI / 3.0;
                [0.18 * a.cos(), 0.18 * a.sin()]
            })
            .collect();
        let mut direct = 0.0;
        for assignment in ASSIGNMENTS {
            let mut product = 1.0;
            for ball in 0..3 {
                let c = centres[assignment[ball]];
                let x = p[2 * ball] as f64 * 0.275;
                let y = p[2 * ball + 1] as f64 * 0.275;
                product *= phi((x - c[0]) / 0.05) * phi((y - c[1]) / 0.05);
            }
            direct += product / 6.0;
        }
        let got = clustering_likelihood(&p, &classes);
        assert!(
            direct > 0.0 && (got / direct - 1.0).abs() < 1e-12,
            "{got} vs {direct}"
        );
        let log = clustering_log_likelihood(&p, &classes);
        assert!((log - direct.ln()).abs() < 1e-12);
    }

    #[test]
    fn balls_at_a_modes_centres_maximise_the_clustering_likelihood() {
        let classes = class_major(7);
        // Mode [2, 0, 1]: class 0 at 240°, class 1 at 0°, class 2 at 120°.
        let at_mode: Vec<f32> = classes
            .iter()
            .flat_map(|&c| centre_norm([2, 0, 1][c as usize]))
            .collect();
        let best = clustering_log_likelihood(&at_mode, &classes);
        // Six modes far apart: the value is log(φ(0)^42 / 6) up to the other modes' share.
        let expected = 42.0 * phi(0.0).ln() - 6f64.ln();
        assert!((best - expected).abs() < 1e-9, "{best} vs {expected}");
        for shift in [[0.01f32, 0.0], [0.0, -0.05], [0.1, 0.1]] {
            let shifted: Vec<f32> = at_mode
                .chunks(2)
                .flat_map(|q| [q[0] + shift[0], q[1] + shift[1]])
                .collect();
            assert!(
                clustering_log_likelihood(&shifted, &classes) < best,
                "{shift:?}"
            );
        }
        // Moving a single ball off its centre lowers it too.
        let mut one_off = at_mode.clone();
        one_off[0] += 0.02;
        assert!(clustering_log_likelihood(&one_off, &classes) < best);
        // Every mode is as likely as any other.
        for assignment in ASSIGNMENTS {
            let p: Vec<f32> = classes
                .iter()
                .flat_map(|&c| centre_norm(assignment[c as usize]))
                .collect();
            assert!((clustering_log_likelihood(&p, &classes) - best).abs() < 1e-9);
        }
    }

    #[test]
    fn the_constants_are_the_default_ball_configs() {
        let c = dualgf_sim::balls::BallConfig::default();
        assert_eq!(POSITION_SCALE as f32, c.position_scale());
        assert_eq!(CLUSTER_CENTRE_RADIUS as f32, c.cluster_radius);
        assert_eq!(CLUSTER_STD as f32, c.cluster_std);
        assert_eq!(NUM_CLASSES, c.num_classes);
    }

    #[test]
    fn the_log_likelihood_does_not_underflow() {
        let classes = class_major(7);
        let far = vec![-1.0f32; 42];
        let log = clustering_log_likelihood(&far, &classes);
        assert!(log.is_finite() && log < -750.0, "{log}");
        assert_eq!(clustering_likelihood(&far, &classes), 0.0);
        assert_eq!(clustering_log_likelihood(&[], &[]), 0.0);
    }

    #[test]
    fn contiguous_colours_on_a_circle_beat_shuffled_ones() {
        // Phase 0: a ball sits at angle 0, so the largest |coordinate| is the radius, as in
        // the hand computation below.
        let p = circle(21, [0.05, -0.1], 0.65, 0.0);
        let contiguous = class_major(7);
        // A fixed random permutation of the 21 labels (≈ 0.766 by the reference formula).
        let shuffled: Vec<u8> = vec![
            2, 1, 1, 2, 0, 2, 2, 1, 1, 0, 0, 1, 0, 1, 2, 0, 2, 0, 1, 0, 2,
        ];
        let good = circling_clustering_likelihood(&p, &contiguous);
        let bad = circling_clustering_likelihood(&p, &shuffled);
        assert!(good > bad, "{good} vs {bad}");
        assert!((bad - 0.7656985431724416).abs() < 1e-5, "{bad}");
        // Random colourings: nearly all score below the contiguous one (≈ 1 % above).
        let mut rng = dualgf_sim::seeding::stream(11, 0xc01, 0);
        let mut above = 0;
        for _ in 0..200 {
            let mut labels = contiguous.clone();
            labels.shuffle(&mut rng);
            above += usize::from(circling_clustering_likelihood(&p, &labels) > good);
        }
        assert!(
            above <= 10,
            "{above} of 200 random colourings beat the contiguous one"
        );
        // The contiguous colouring of a perfect circle, by hand: the circling factor is 1,
        // so F = exp(σ_inter − σ_intra) with both as in the reference.
        assert!((good - 0.9009592902586339).abs() < 1e-5, "{good}");
        // The reference formula's quirk: an evenly interleaved colouring scores exp(0) = 1.
        let interleaved: Vec<u8> = (0..21).map(|i| (i % 3) as u8).collect();
        let quirk = circling_clustering_likelihood(&p, &interleaved);
        assert!((quirk - 1.0).abs() < 1e-5, "{quirk}");
    }

    #[test]
    fn chamfer_of_identical_and_shifted_sets() {
        let a = [0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0];
        assert_eq!(chamfer_l1(&a, &a), 0.0);
        // Shift by (0.1, −0.05): every nearest neighbour is the shifted twin, at L1 0.15,
        // in both directions.
        let b: Vec<f32> = a
            .chunks(2)
            .flat_map(|q| [q[0] + 0.1, q[1] - 0.05])
            .collect();
        assert!((chamfer_l1(&a, &b) - 2.0 * 0.15).abs() < 1e-6);
        assert!((chamfer_l1(&b, &a) - chamfer_l1(&a, &b)).abs() < 1e-12);
        // Unequal sets: a → {(0, 0)}: mean 0 + 1 + 1 = 2/3; back: 0.
        assert!((chamfer_l1(&a, &[0.0, 0.0]) - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn per_class_distance_sums_the_class_chamfers() {
        let classes = [0u8, 0, 1, 1];
        let a = [0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        // Swap class 0's pair with class 1's: the set of all points is unchanged.
        let b = [0.0f32, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0];
        assert_eq!(state_distance(&a, &b, &classes, false), 0.0);
        // Per class: each class's points are 1 away in L1 (nearest), both ways: 2 per class.
        assert!((state_distance(&a, &b, &classes, true) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn coverage_takes_the_min_over_final_states_and_the_mean_over_references() {
        let classes = [0u8, 1];
        let gt = [
            0.0f32, 0.0, 0.5, 0.5, /* second */ -0.5, -0.5, 0.2, 0.2,
        ];
        let shift = |s: &[f32], d: f32| -> Vec<f32> { s.iter().map(|v| v + d).collect() };
        // Final states: the first reference shifted by 0.1 and 0.3 in x and y, and the
        // second one exactly.
        let mut finals = shift(&gt[..4], 0.1);
        finals.extend(shift(&gt[..4], 0.3));
        finals.extend_from_slice(&gt[4..]);
        // d(gt_0, ·): the nearest final state is the 0.1 shift, per class 2 × 0.2 = 0.4, so
        // 0.8 over the two classes; d(gt_1, ·) = 0.
        let cs = coverage_score(&finals, &gt, &classes, true);
        assert!((cs - 0.4).abs() < 1e-6, "{cs}");
        // Only the far final state: min is its distance.
        let far = shift(&gt[..4], 0.3);
        let cs_far = coverage_score(&far, &gt[..4], &classes, true);
        assert!((cs_far - 2.4).abs() < 1e-5, "{cs_far}");
    }

    #[test]
    fn success_counts_fewer_than_the_threshold() {
        assert_eq!(
            success_from_collisions(&[0, 20, 21, 100], 21),
            vec![true, true, false, false]
        );
        assert!(success_from_collisions(&[], 21).is_empty());
    }

    #[test]
    #[should_panic(expected = "class labels")]
    fn bad_labels_are_refused() {
        clustering_likelihood(&[0.0, 0.0], &[3]);
    }

    #[test]
    #[should_panic(expected = "2 values per ball")]
    fn mismatched_lengths_are_refused() {
        circling_clustering_likelihood(&[0.0, 0.0, 1.0], &[0]);
    }
}

//! The normalised state vector of App. A.2.
//!
//! Per ball `i`: `[x_i, y_i | c_i]`, positions divided by
//! [`BallConfig::position_scale`] (0.275 m) and the class as a real number (0, 1, 2). The
//! layout is `*ball0:2,class0:1,*ball1:2,class1:1,...` (`*`: agent segments), which the
//! Python score networks rely on.

use super::{BallConfig, BallScene};
use crate::{Segment, StateLayout};

/// Entries per ball in the state vector: position (agent) and class (condition).
pub const BALL_WIDTH: usize = 3;

/// The layout of states with `n` balls.
pub fn layout(n: usize) -> StateLayout {
    let segments = (0..n)
        .flat_map(|i| {
            [
                Segment::agent(format!("ball{i}"), 2),
                Segment::condition(format!("class{i}"), 1),
            ]
        })
        .collect();
    StateLayout::new(segments, n).expect("the ball layout is valid")
}

/// Writes the state of balls at `positions` (metres) with `classes` into `out`
/// (`3·n` values).
pub fn encode(config: &BallConfig, positions: &[[f32; 2]], classes: &[u8], out: &mut [f32]) {
    let scale = config.position_scale();
    for ((p, &c), chunk) in positions
        .iter()
        .zip(classes)
        .zip(out.chunks_exact_mut(BALL_WIDTH))
    {
        // Physics may press a ball a hair into a wall: clamp so states stay in [-1, 1].
        chunk[0] = (p[0] / scale).clamp(-1.0, 1.0);
        chunk[1] = (p[1] / scale).clamp(-1.0, 1.0);
        chunk[2] = f32::from(c);
    }
}

/// Decodes a state into its scene (positions in metres; classes rounded to the nearest
/// label and clamped to `0..num_classes`).
pub fn decode(config: &BallConfig, state: &[f32]) -> BallScene {
    let scale = config.position_scale();
    let top = (config.num_classes - 1) as f32;
    let (positions, classes) = state
        .chunks_exact(BALL_WIDTH)
        .map(|c| {
            let class = c[2].round().clamp(0.0, top);
            // NaN clamps to NaN; `as` maps it to 0.
            ([c[0] * scale, c[1] * scale], class as u8)
        })
        .unzip();
    BallScene { positions, classes }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_signature_is_the_fixed_one() {
        let l = layout(21);
        assert_eq!((l.dim(), l.agent_dim(), l.objects), (63, 42, 21));
        assert!(
            l.signature()
                .starts_with("*ball0:2,class0:1,*ball1:2,class1:1,*ball2:2")
        );
        assert!(l.signature().ends_with("*ball20:2,class20:1"));
        assert_eq!(&l.agent_columns()[..4], &[0, 1, 3, 4]);
        assert_eq!(layout(30).dim(), 90);
    }

    #[test]
    fn encode_decode_round_trip() {
        let c = BallConfig::default();
        let positions = vec![[0.1, -0.2], [0.275, 0.0], [-0.3, 0.05]];
        let classes = vec![0, 2, 1];
        let mut s = vec![0.0; 9];
        encode(&c, &positions, &classes, &mut s);
        assert_eq!(s[2..6], [0.0, 1.0, 0.0, 2.0]);
        assert_eq!(s[6], -1.0, "clamped");
        let back = decode(&c, &s);
        assert_eq!(back.classes, classes);
        assert!((back.positions[0][1] + 0.2).abs() < 1e-6);
        assert_eq!(decode(&c, &[0.0, 0.0, 7.3]).classes, vec![2]);
    }
}

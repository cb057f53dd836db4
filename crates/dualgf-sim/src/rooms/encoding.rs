//! The normalised state vector of a room (App. A.3 with the angle as one number).
//!
//! The room first, as a condition: `room:3` = `[half_width / b, half_depth / b, b / B]`,
//! with `b` the larger half extent (TarGF's `b_max`) and `B` = [`HALF_EXTENT_SCALE`]
//! (so the state decodes back to metres; the networks read the aspect from the first two,
//! as TarGF's `tanh(bx / by)` does). Then per object slot `i` of [`MAX_OBJECTS`]:
//!
//! - `*object{i}:3` (agent): `[x / b, y / b, ψ / π]`, the heading in `(−1, 1]`;
//! - `shape{i}:3` (condition): `[2 w / b − 1, 2 d / b − 1, label]` (TarGF's size encoding
//!   and its class index);
//! - `?present{i}:1`: 1 for an object, 0 for a padding slot (whose other entries are 0).
//!
//! One angle per object, as the paper's 6 numbers (A.3), so that the agent part and the
//! action `(vx, vy, ω)` have the same width and the planner's controller applies as it is;
//! the score networks read the angle through its sine and cosine, so denoising score
//! matching on the angle learns the score of the wrapped perturbed density (the loss's
//! minimiser is the mean of `−z/σ` given periodic inputs). TarGF keeps `(sin ψ, cos ψ)` in
//! the state and projects the gradient on the circle's tangent instead.

use std::f32::consts::PI;

use super::generator::OBJECT_COUNTS;
use super::scene::wrap_angle;
use super::{Label, Room, RoomObject};
use crate::{Segment, StateLayout};

/// Object slots of a state: the most objects a room holds.
pub const MAX_OBJECTS: usize = OBJECT_COUNTS.1;
/// Entries of the room segment.
pub const ROOM_WIDTH: usize = 3;
/// Entries per object slot: pose (agent), shape and label (condition), presence.
pub const SLOT_WIDTH: usize = 7;
/// The scale of the room's larger half extent in the state, metres: the generator's
/// largest (5.5 m / 2), so the entry lies in `(0, 1]` for generated rooms.
pub const HALF_EXTENT_SCALE: f32 = 2.75;

/// The layout of every room state: [`MAX_OBJECTS`] slots, padded.
pub fn layout() -> StateLayout {
    let mut segments = vec![Segment::condition("room", ROOM_WIDTH)];
    for i in 0..MAX_OBJECTS {
        segments.push(Segment::agent(format!("object{i}"), 3));
        segments.push(Segment::condition(format!("shape{i}"), 3));
        segments.push(Segment::presence(format!("present{i}")));
    }
    StateLayout::new(segments, MAX_OBJECTS).expect("the room layout is valid")
}

/// The state dimension.
pub const fn dim() -> usize {
    ROOM_WIDTH + MAX_OBJECTS * SLOT_WIDTH
}

/// Writes the state of `room` (at most [`MAX_OBJECTS`] objects) into `out` ([`dim`]
/// values).
///
/// # Panics
///
/// When `room` holds more than [`MAX_OBJECTS`] objects ([`Room::check`] callers check).
pub fn encode(room: &Room, out: &mut [f32]) {
    assert!(
        room.objects.len() <= MAX_OBJECTS,
        "at most {MAX_OBJECTS} objects"
    );
    assert_eq!(out.len(), dim(), "a room state has {} entries", dim());
    out.fill(0.0);
    let b = room.half_width.max(room.half_depth);
    out[..ROOM_WIDTH].copy_from_slice(&[
        room.half_width / b,
        room.half_depth / b,
        b / HALF_EXTENT_SCALE,
    ]);
    for (o, slot) in room
        .objects
        .iter()
        .zip(out[ROOM_WIDTH..].chunks_exact_mut(SLOT_WIDTH))
    {
        slot.copy_from_slice(&[
            o.x / b,
            o.y / b,
            wrap_angle(o.yaw) / PI,
            2.0 * o.width / b - 1.0,
            2.0 * o.depth / b - 1.0,
            o.label.index() as f32,
            1.0,
        ]);
    }
}

/// Decodes a state into its room: slots whose presence is below 0.5 are padding; a label
/// rounds to the nearest class (clamped to the classes).
pub fn decode(state: &[f32]) -> Room {
    let b = state[2] * HALF_EXTENT_SCALE;
    let objects = state[ROOM_WIDTH..]
        .chunks_exact(SLOT_WIDTH)
        .filter(|s| s[6] >= 0.5)
        .map(|s| {
            let label = s[5].round().clamp(0.0, (Label::ALL.len() - 1) as f32) as usize;
            RoomObject {
                label: Label::ALL[label],
                x: s[0] * b,
                y: s[1] * b,
                yaw: s[2] * PI,
                width: (s[3] + 1.0) * b / 2.0,
                depth: (s[4] + 1.0) * b / 2.0,
            }
        })
        .collect();
    Room {
        half_width: state[0] * b,
        half_depth: state[1] * b,
        objects,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rooms::generator::generate_room;
    use crate::seeding::stream;

    #[test]
    fn the_layout_has_padded_slots_with_presence() {
        let l = layout();
        assert_eq!(
            (l.dim(), l.agent_dim(), l.objects),
            (dim(), 3 * MAX_OBJECTS, 8)
        );
        assert!(
            l.signature()
                .starts_with("room:3,*object0:3,shape0:3,?present0:1,*object1:3")
        );
    }

    #[test]
    fn a_room_encodes_and_decodes_back() {
        for seed in 0..20 {
            let room = generate_room(&mut stream(seed, 5, 0)).unwrap();
            let mut state = vec![0.0; dim()];
            encode(&room, &mut state);
            let n = room.objects.len();
            let present: Vec<f32> = state[ROOM_WIDTH..]
                .chunks_exact(SLOT_WIDTH)
                .map(|s| s[6])
                .collect();
            assert!(
                present[..n].iter().all(|&p| p == 1.0) && present[n..].iter().all(|&p| p == 0.0)
            );
            assert!(state.iter().all(|v| v.abs() <= 9.0));
            let back = decode(&state);
            assert_eq!(back.objects.len(), n);
            assert!((back.half_width - room.half_width).abs() < 1e-5);
            for (a, o) in back.objects.iter().zip(&room.objects) {
                assert_eq!(a.label, o.label);
                assert!((a.x - o.x).abs() < 1e-5 && (a.width - o.width).abs() < 1e-5);
                assert!(wrap_angle(a.yaw - o.yaw).abs() < 1e-5);
            }
        }
    }
}

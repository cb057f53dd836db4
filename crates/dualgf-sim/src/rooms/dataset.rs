//! The fixed set of generated bedrooms: 839 rooms split by room into 756 for training and
//! 83 for testing (the reference code's counts and its 10 % test share, App. A.3), each
//! seen in 8 augmentations (2 flips × 4 quarter turns).

use rayon::prelude::*;

use super::generator::generate_room;
use super::scene::wrap_angle;
use super::{Room, RoomObject};
use crate::seeding::stream;
use crate::{SimError, SimResult};

/// Rooms in the set (the reference code's 3D-FRONT bedrooms of 3–8 objects).
pub const ROOMS: usize = 839;
/// Rooms held out for testing (`split_dataset`, ratio 0.1).
pub const TEST_ROOMS: usize = 83;
/// The most rooms one set may hold (a bound on memory and time: about 2 kB and 20 µs a
/// room).
pub const MAX_ROOMS: usize = 100_000;
/// The seed of the shipped set.
pub const DEFAULT_SEED: u64 = 0;
/// Salts of the set's streams: one per room, one for the split.
const ROOM_SALT: u64 = 0x524f_4f4d; // "ROOM"
const SPLIT_SALT: u64 = 0x5350_4c54; // "SPLT"

/// The part of the set a room belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// Rooms whose layouts are target examples.
    Train,
    /// Rooms held out: initial states and the coverage score's references.
    Test,
}

/// One of the 8 views of a room: mirrored across the x axis (`y → −y`) or not, then turned
/// by `quarter_turns × 90°` clockwise (`(x, y) → (y, −x)` each, swapping the room's half
/// extents), as TarGF's `flip_room` and `augment_room`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Augmentation {
    /// Mirror first.
    pub flip: bool,
    /// Quarter turns, 0–3.
    pub quarter_turns: u8,
}

/// The 8 augmentations, identity first.
pub const AUGMENTATIONS: [Augmentation; 8] = {
    let mut all = [Augmentation {
        flip: false,
        quarter_turns: 0,
    }; 8];
    let mut k = 0;
    while k < 8 {
        all[k] = Augmentation {
            flip: k >= 4,
            quarter_turns: (k % 4) as u8,
        };
        k += 1;
    }
    all
};

impl Augmentation {
    /// `room` in this view. The mirror maps a heading `ψ` to `π − ψ`, which mirrors the
    /// object's front (`(−sin ψ, cos ψ)` → its image), so furniture still faces the room;
    /// each turn subtracts `π/2`.
    pub fn apply(self, room: &Room) -> Room {
        let mut out = room.clone();
        if self.flip {
            for o in &mut out.objects {
                o.y = -o.y;
                o.yaw = wrap_angle(std::f32::consts::PI - o.yaw);
            }
        }
        for _ in 0..self.quarter_turns {
            std::mem::swap(&mut out.half_width, &mut out.half_depth);
            for o in &mut out.objects {
                (o.x, o.y) = (o.y, -o.x);
                o.yaw = wrap_angle(o.yaw - std::f32::consts::FRAC_PI_2);
            }
        }
        out
    }
}

/// The generated bedrooms and their split.
#[derive(Debug, Clone, PartialEq)]
pub struct RoomSet {
    /// The seed the set was generated from.
    pub seed: u64,
    /// Every room, in generation order (room `i` from its own stream of `seed`).
    pub rooms: Vec<Room>,
    /// Which part each room belongs to.
    pub splits: Vec<Split>,
}

impl RoomSet {
    /// The set of `count` rooms from `seed`, `test` of them held out (chosen by a seeded
    /// permutation). [`RoomSet::shipped`] is the one the family uses.
    pub fn generate(seed: u64, count: usize, test: usize) -> SimResult<RoomSet> {
        if count == 0 || count > MAX_ROOMS {
            return Err(SimError::out_of_range(
                "rooms",
                &format!("1..={MAX_ROOMS}"),
                count,
            ));
        }
        if test >= count {
            return Err(SimError::out_of_range(
                "test rooms",
                &format!("fewer than the {count} rooms"),
                test,
            ));
        }
        let watch = crate::interrupt::Watch::start();
        let rooms = (0..count as u64)
            .into_par_iter()
            .map(|i| {
                watch.check()?;
                generate_room(&mut stream(seed, ROOM_SALT, i)).ok_or_else(|| {
                    SimError::InvalidScene(format!("room {i} of seed {seed} did not come out"))
                })
            })
            .collect::<SimResult<Vec<_>>>()?;
        let mut order: Vec<usize> = (0..count).collect();
        rand::seq::SliceRandom::shuffle(&mut order[..], &mut stream(seed, SPLIT_SALT, 0));
        let mut splits = vec![Split::Train; count];
        for &i in &order[..test] {
            splits[i] = Split::Test;
        }
        Ok(RoomSet {
            seed,
            rooms,
            splits,
        })
    }

    /// The shipped set: [`ROOMS`] rooms, [`TEST_ROOMS`] held out, seed [`DEFAULT_SEED`].
    pub fn shipped() -> SimResult<RoomSet> {
        RoomSet::generate(DEFAULT_SEED, ROOMS, TEST_ROOMS)
    }

    /// The shipped set, generated once per process (20 ms) and shared.
    pub fn shared() -> &'static RoomSet {
        static SHIPPED: std::sync::OnceLock<RoomSet> = std::sync::OnceLock::new();
        // Every room of seed 0 comes out (a test checks it): this cannot fail.
        SHIPPED.get_or_init(|| RoomSet::shipped().expect("the shipped room set generates"))
    }

    /// The indices of the rooms of `split`, in order.
    pub fn indices(&self, split: Split) -> Vec<usize> {
        (0..self.rooms.len())
            .filter(|&i| self.splits[i] == split)
            .collect()
    }

    /// Every augmentation of every room of `split`: room-major, [`AUGMENTATIONS`] order.
    pub fn augmented(&self, split: Split) -> Vec<Room> {
        let rooms: Vec<Room> = self
            .indices(split)
            .into_iter()
            .map(|i| self.rooms[i].clone())
            .collect();
        views(&rooms)
    }
}

/// Every room of `rooms` in its 8 views ([`AUGMENTATIONS`]), room-major: view `k` of room
/// `i` at `8 i + k`.
pub fn views(rooms: &[Room]) -> Vec<Room> {
    rooms
        .iter()
        .flat_map(|room| AUGMENTATIONS.map(|a| a.apply(room)))
        .collect()
}

/// The objects of `room` as `(label, x, y, yaw, width, depth)` rows (for tests and tables).
pub fn object_rows(room: &Room) -> Vec<(usize, f32, f32, f32, f32, f32)> {
    room.objects
        .iter()
        .map(|o: &RoomObject| (o.label.index(), o.x, o.y, o.yaw, o.width, o.depth))
        .collect()
}

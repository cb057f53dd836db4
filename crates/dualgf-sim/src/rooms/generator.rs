//! The procedural bedroom (`shared/notes/rooms.md` §3): a rectangle, a bed against a wall
//! with its clearances, nightstands beside its head, a wardrobe on another wall, and
//! optional furniture until the room holds the drawn number of objects.
//!
//! Sizes and rules are grounded in published furniture statistics (ATISS' bedroom counts,
//! ProcTHOR's placement rules, bed-size standards, clearance guides; the notes name each);
//! *ours* marks a value none of them gives, with the reason beside it. TarGF's
//! preprocessing shrinks beds and shelves by 0.8 (`resize_dict`), and so does this.
//! Everything a room draws comes from the one generator it is given, so a room is a pure
//! function of its seed.

use std::f32::consts::{FRAC_PI_2, PI};

use rand::RngExt;

use super::scene::wrap_angle;
use super::{Label, Room, RoomObject};
use crate::seeding::Rng;

/// The room's full width along x, metres, uniform (§3 rule 1).
pub const ROOM_WIDTH: (f32, f32) = (2.8, 5.0);
/// The room's full depth along y, metres, uniform (§3 rule 1).
pub const ROOM_DEPTH: (f32, f32) = (3.0, 5.5);
/// Shares of rooms by object count, TarGF's `RoomCONSTANTS.py` histogram of 3D-FRONT
/// bedrooms restricted to 3–8 objects (§1).
pub const COUNT_SHARES: [(usize, f32); 6] = [
    (3, 0.275),
    (4, 0.337),
    (5, 0.201),
    (6, 0.106),
    (7, 0.056),
    (8, 0.026),
];
/// The fewest and the most objects in a room.
pub const OBJECT_COUNTS: (usize, usize) = (3, 8);
/// TarGF's `resize_dict`: beds and shelves are shrunk by this factor.
pub const BED_AND_SHELF_SCALE: f32 = 0.8;
/// Gap between wall furniture and its wall, metres, uniform: ProcTHOR's
/// `PADDING_AGAINST_WALL` (0.05) as the largest.
pub const WALL_GAP: (f32, f32) = (0.0, 0.05);
/// How far a bed's centre strays from the middle of its wall, metres (§3 rule 2).
pub const BED_OFF_CENTRE: f32 = 0.3;
/// Probability that a bed stands in a corner instead (§3 rule 2).
pub const BED_IN_CORNER: f32 = 0.3;
/// Free floor beside one long side of the bed, metres (clearance guides, §3 rule 2).
pub const BED_SIDE_CLEARANCE: f32 = 0.6;
/// Free floor at the bed's foot, metres, uniform (§3 rule 2).
pub const BED_FOOT_CLEARANCE: (f32, f32) = (0.6, 0.9);
/// Nightstands per bed with their probabilities (2 / 1 / 0 with .55 / .25 / .20: ATISS'
/// 1.36 nightstands per bed; the split is inferred, §3 rule 3).
pub const NIGHTSTANDS: [(usize, f32); 3] = [(2, 0.55), (1, 0.25), (0, 0.20)];
/// Gap between a nightstand and the bed, metres, uniform (§3 rule 3).
pub const NIGHTSTAND_GAP: (f32, f32) = (0.0, 0.1);
/// Probability of a wardrobe (§3 rule 4).
pub const WARDROBE: f32 = 0.8;
/// Probability that the wardrobe stands in a corner. Ours: the notes say "corner
/// preferred" without a number.
pub const WARDROBE_IN_CORNER: f32 = 0.7;
/// Free floor in front of a wardrobe, metres (ProcTHOR's `MARGIN`, §3 rule 4).
pub const WARDROBE_FRONT_CLEARANCE: f32 = 0.5;
/// How far a chair or stool turns from facing its desk or table, radians (±15°, §3 rule 6).
pub const CHAIR_TURN: f32 = 15.0 * PI / 180.0;
/// The most of the floor all objects may cover, and one object (TarGF's `check_bad`
/// filters, §1).
pub const FOOTPRINT_MAX: (f32, f32) = (0.4, 0.5);
/// An object's longest side may be at most this share of the room's longest side
/// (`check_bad`, §1).
pub const LONGEST_SIDE_MAX: f32 = 0.5;
/// Placements tried per object before it is given up, and rooms tried per seed before the
/// generator reports failure. A room of the first draw is accepted 1 time in a few; these
/// bounds are far above what any seed of the shipped set needs.
pub const ATTEMPTS: (usize, usize) = (50, 10_000);

/// `width × depth` ranges of a kind of furniture, metres.
#[derive(Debug, Clone, Copy)]
struct Sizes {
    width: (f32, f32),
    depth: (f32, f32),
}

/// Double bed 1.5–1.9 × 2.0–2.3 m, single 0.9–1.2 × 2.0–2.1 m (§3 rule 2; width along the
/// head wall, depth to the foot), with the probabilities 86 / 10 / 4 % of ATISS' counts
/// (kids' beds counted with singles' sizes shrunk: ours, the notes give no kids' size).
const BEDS: [(f32, Sizes); 3] = [
    (
        0.86,
        Sizes {
            width: (1.5, 1.9),
            depth: (2.0, 2.3),
        },
    ),
    (
        0.10,
        Sizes {
            width: (0.9, 1.2),
            depth: (2.0, 2.1),
        },
    ),
    (
        0.04,
        Sizes {
            width: (0.8, 1.0),
            depth: (1.6, 1.9),
        },
    ),
];
const NIGHTSTAND: Sizes = Sizes {
    width: (0.40, 0.60),
    depth: (0.35, 0.50),
};
const WARDROBE_SIZES: Sizes = Sizes {
    width: (1.0, 2.4),
    depth: (0.55, 0.65),
};
const DESK: Sizes = Sizes {
    width: (1.0, 1.6),
    depth: (0.5, 0.7),
};
const CHAIR: Sizes = Sizes {
    width: (0.45, 0.6),
    depth: (0.45, 0.6),
};
/// Ours (the notes give no sizes for these): common catalogue ranges.
const TV_STAND: Sizes = Sizes {
    width: (1.0, 1.8),
    depth: (0.35, 0.5),
};
const DRESSING_TABLE: Sizes = Sizes {
    width: (0.8, 1.2),
    depth: (0.4, 0.5),
};
const STOOL: Sizes = Sizes {
    width: (0.35, 0.45),
    depth: (0.35, 0.45),
};
const CABINET: Sizes = Sizes {
    width: (0.6, 1.2),
    depth: (0.4, 0.6),
};
const SHELF: Sizes = Sizes {
    width: (0.6, 1.2),
    depth: (0.3, 0.4),
};
const ARMCHAIR: Sizes = Sizes {
    width: (0.7, 0.9),
    depth: (0.7, 0.9),
};

/// The optional furniture and its probability per bedroom (ATISS' count over its 3 889
/// bedrooms, §3 rule 5): drawn in proportion to these until the room is full.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Optional {
    TvStand,
    DeskAndChair,
    DressingTableAndStool,
    Cabinet,
    Shelf,
    Armchair,
}

const OPTIONAL: [(Optional, f32); 6] = [
    (Optional::TvStand, 0.15),
    (Optional::DeskAndChair, 0.08),
    (Optional::DressingTableAndStool, 0.10),
    (Optional::Cabinet, 0.10),
    (Optional::Shelf, 0.08),
    (Optional::Armchair, 0.02),
];

/// One of `(value, probability)` pairs, in proportion to the probabilities.
fn pick<T: Copy>(rng: &mut Rng, choices: &[(T, f32)]) -> T {
    let total: f32 = choices.iter().map(|c| c.1).sum();
    let mut u = rng.random_range(0.0..total);
    for &(value, p) in choices {
        if u < p {
            return value;
        }
        u -= p;
    }
    choices[choices.len() - 1].0
}

fn uniform(rng: &mut Rng, (lo, hi): (f32, f32)) -> f32 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// A wall of the room: 0 the one at `y = −half_depth`, then counter-clockwise. Furniture
/// against wall `k` faces the room at yaw `k·π/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Wall(u8);

impl Wall {
    fn yaw(self) -> f32 {
        f32::from(self.0) * FRAC_PI_2
    }

    fn opposite(self) -> Wall {
        Wall((self.0 + 2) % 4)
    }

    /// Half the wall's length, and the distance from the centre to it.
    fn extents(self, room: &Room) -> (f32, f32) {
        if self.0.is_multiple_of(2) {
            (room.half_width, room.half_depth)
        } else {
            (room.half_depth, room.half_width)
        }
    }
}

/// A `width × depth` box against `wall`, its centre `along` metres from the wall's middle
/// (in the direction of the wall's local x axis), `gap` metres off it, facing the room.
fn against(
    room: &Room,
    wall: Wall,
    label: Label,
    width: f32,
    depth: f32,
    along: f32,
    gap: f32,
) -> RoomObject {
    let yaw = wall.yaw();
    let (s, c) = yaw.sin_cos();
    let (tangent, inward) = ((c, s), (-s, c));
    let (_, distance) = wall.extents(room);
    let off = gap + depth / 2.0 - distance;
    RoomObject {
        label,
        x: tangent.0 * along + inward.0 * off,
        y: tangent.1 * along + inward.1 * off,
        yaw: wrap_angle(yaw),
        width,
        depth,
    }
}

/// Where a box of `width` may stand along `wall`: `|along| ≤` this.
fn along_range(room: &Room, wall: Wall, width: f32) -> f32 {
    wall.extents(room).0 - width / 2.0
}

/// The room being furnished: its objects, and floor that must stay free.
struct Layout {
    room: Room,
    keep_free: Vec<RoomObject>,
}

impl Layout {
    /// Whether `object` stands inside the walls, clear of every object and free zone.
    fn fits(&self, object: &RoomObject) -> bool {
        self.room.contains(object)
            && !self
                .room
                .objects
                .iter()
                .chain(&self.keep_free)
                .any(|o| o.overlaps(object))
    }

    /// Adds `objects` (and `free` zones) if they all fit, each clear of the others.
    fn try_add(&mut self, objects: &[RoomObject], free: &[RoomObject]) -> bool {
        let clear = objects.iter().enumerate().all(|(i, o)| {
            self.fits(o)
                && objects[..i].iter().all(|p| !p.overlaps(o))
                && free.iter().all(|z| !z.overlaps(o))
        }) && free
            .iter()
            .all(|z| self.room.contains(z) && !self.room.objects.iter().any(|o| o.overlaps(z)));
        if clear {
            self.room.objects.extend_from_slice(objects);
            self.keep_free.extend_from_slice(free);
        }
        clear
    }
}

fn size(rng: &mut Rng, sizes: Sizes, scale: f32) -> (f32, f32) {
    (
        scale * uniform(rng, sizes.width),
        scale * uniform(rng, sizes.depth),
    )
}

/// Places the bed, its clearances and its nightstands; returns the bed's wall and its
/// position along it, or `None` when they do not fit.
fn place_bed(rng: &mut Rng, layout: &mut Layout, nightstands: usize) -> Option<(Wall, f32)> {
    let wall = Wall(rng.random_range(0..4));
    let kind = pick(rng, &BEDS.map(|(p, s)| (s, p)));
    let (width, depth) = size(rng, kind, BED_AND_SHELF_SCALE);
    let range = along_range(&layout.room, wall, width);
    if range < 0.0 {
        return None;
    }
    let corner = rng.random_range(0.0..1.0) < BED_IN_CORNER;
    // +1: the clear long side is towards +along (the room's side away from a corner).
    let side = if rng.random_range(0.0..1.0) < 0.5 {
        1.0
    } else {
        -1.0
    };
    let along = if corner {
        -side * (range - uniform(rng, WALL_GAP)).max(0.0)
    } else {
        uniform(rng, (-BED_OFF_CENTRE, BED_OFF_CENTRE)).clamp(-range, range)
    };
    let gap = uniform(rng, WALL_GAP);
    let bed = against(&layout.room, wall, Label::Bed, width, depth, along, gap);
    let foot = against(
        &layout.room,
        wall,
        Label::Bed,
        width,
        uniform(rng, BED_FOOT_CLEARANCE),
        along,
        gap + depth,
    );
    // The side clearance runs from past the nightstands to the foot.
    let head = NIGHTSTAND.depth.1 + WALL_GAP.1;
    let beside = against(
        &layout.room,
        wall,
        Label::Bed,
        BED_SIDE_CLEARANCE,
        (depth + gap - head).max(0.1),
        along + side * (width + BED_SIDE_CLEARANCE) / 2.0,
        head,
    );
    let mut objects = vec![bed];
    // A bed in a corner has one free side for a nightstand.
    let sides: &[f32] = if corner { &[1.0] } else { &[1.0, -1.0] };
    for &s in sides.iter().take(nightstands) {
        let (w, d) = size(rng, NIGHTSTAND, 1.0);
        let offset = width / 2.0 + uniform(rng, NIGHTSTAND_GAP) + w / 2.0;
        let stand_gap = uniform(rng, WALL_GAP);
        let stand = against(
            &layout.room,
            wall,
            Label::BottomCabinet,
            w,
            d,
            along + s * side * offset,
            stand_gap,
        );
        objects.push(stand);
    }
    layout
        .try_add(&objects, &[foot, beside])
        .then_some((wall, along))
}

/// A `width × depth` box against a wall other than `not`, in a corner with probability `corner`, with
/// `front` metres kept free before it (0: none).
fn place_on_wall(
    rng: &mut Rng,
    layout: &mut Layout,
    label: Label,
    (width, depth): (f32, f32),
    not: Wall,
    corner: f32,
    front: f32,
) -> Option<RoomObject> {
    for _ in 0..ATTEMPTS.0 {
        let wall = loop {
            let w = Wall(rng.random_range(0..4));
            if w != not {
                break w;
            }
        };
        let range = along_range(&layout.room, wall, width);
        if range < 0.0 {
            continue;
        }
        let along = if rng.random_range(0.0..1.0) < corner {
            let end = if rng.random_range(0.0..1.0) < 0.5 {
                1.0
            } else {
                -1.0
            };
            end * (range - uniform(rng, WALL_GAP)).max(0.0)
        } else {
            uniform(rng, (-range, range))
        };
        let gap = uniform(rng, WALL_GAP);
        let object = against(&layout.room, wall, label, width, depth, along, gap);
        let free: Vec<RoomObject> = (front > 0.0)
            .then(|| against(&layout.room, wall, label, width, front, along, gap + depth))
            .into_iter()
            .collect();
        if layout.try_add(&[object], &free) {
            return Some(object);
        }
    }
    None
}

/// A seat (`label`, `sizes`) pulled up to the front of `table`, facing it.
fn seat_for(rng: &mut Rng, table: &RoomObject, label: Label, sizes: Sizes) -> RoomObject {
    let (width, depth) = size(rng, sizes, 1.0);
    let (s, c) = table.yaw.sin_cos();
    let reach = table.depth / 2.0 + depth / 2.0 + uniform(rng, (0.02, 0.15));
    RoomObject {
        label,
        x: table.x - s * reach,
        y: table.y + c * reach,
        yaw: wrap_angle(table.yaw + PI + uniform(rng, (-CHAIR_TURN, CHAIR_TURN))),
        width,
        depth,
    }
}

/// Adds one optional piece (two for a desk or a dressing table with its seat, when
/// `room_for` allows); returns how many objects it added.
fn place_optional(
    rng: &mut Rng,
    layout: &mut Layout,
    piece: Optional,
    bed_wall: Wall,
    bed_along: f32,
    room_for: usize,
) -> usize {
    let any_wall = |rng: &mut Rng, layout: &mut Layout, label, sizes, scale| {
        let s = size(rng, sizes, scale);
        place_on_wall(rng, layout, label, s, bed_wall, 0.0, 0.0).is_some() as usize
    };
    match piece {
        Optional::TvStand => {
            // Opposite the bed, facing its foot: the opposite wall's axis runs the other way.
            let s = size(rng, TV_STAND, 1.0);
            let wall = bed_wall.opposite();
            let range = along_range(&layout.room, wall, s.0);
            if range < 0.0 {
                return 0;
            }
            for _ in 0..ATTEMPTS.0 {
                let along = (-bed_along + uniform(rng, (-0.3, 0.3))).clamp(-range, range);
                let o = against(
                    &layout.room,
                    wall,
                    Label::BottomCabinet,
                    s.0,
                    s.1,
                    along,
                    uniform(rng, WALL_GAP),
                );
                if layout.try_add(&[o], &[]) {
                    return 1;
                }
            }
            0
        }
        Optional::DeskAndChair | Optional::DressingTableAndStool => {
            let (table_sizes, seat, seat_sizes) = if piece == Optional::DeskAndChair {
                (DESK, Label::Chair, CHAIR)
            } else {
                (DRESSING_TABLE, Label::Stool, STOOL)
            };
            for _ in 0..ATTEMPTS.0 {
                let s = size(rng, table_sizes, 1.0);
                let wall = Wall(rng.random_range(0..4));
                let range = along_range(&layout.room, wall, s.0);
                if wall == bed_wall || range < 0.0 {
                    continue;
                }
                let along = uniform(rng, (-range, range));
                let table = against(
                    &layout.room,
                    wall,
                    Label::Table,
                    s.0,
                    s.1,
                    along,
                    uniform(rng, WALL_GAP),
                );
                let mut pair = vec![table];
                if room_for >= 2 {
                    pair.push(seat_for(rng, &table, seat, seat_sizes));
                }
                if layout.try_add(&pair, &[]) {
                    return pair.len();
                }
            }
            0
        }
        Optional::Cabinet => any_wall(rng, layout, Label::BottomCabinet, CABINET, 1.0),
        Optional::Shelf => any_wall(rng, layout, Label::Shelf, SHELF, BED_AND_SHELF_SCALE),
        Optional::Armchair => {
            // Anywhere on the floor, turned towards a wall's normal, ±15°.
            for _ in 0..ATTEMPTS.0 {
                let (width, depth) = size(rng, ARMCHAIR, 1.0);
                let (hw, hd) = (layout.room.half_width, layout.room.half_depth);
                let o = RoomObject {
                    label: Label::SofaChair,
                    x: uniform(rng, (-hw, hw)),
                    y: uniform(rng, (-hd, hd)),
                    yaw: wrap_angle(
                        Wall(rng.random_range(0..4)).yaw()
                            + uniform(rng, (-CHAIR_TURN, CHAIR_TURN)),
                    ),
                    width,
                    depth,
                };
                if layout.try_add(&[o], &[]) {
                    return 1;
                }
            }
            0
        }
    }
}

/// Whether the room passes TarGF's `check_bad` filters: the objects cover at most 40 % of
/// the floor, none more than 50 %, and no object's longest side is over half the room's.
fn passes_filters(room: &Room) -> bool {
    let area = room.area();
    let longest = 2.0 * room.half_width.max(room.half_depth);
    let total: f32 = room.objects.iter().map(RoomObject::area).sum();
    total <= FOOTPRINT_MAX.0 * area
        && room.objects.iter().all(|o| {
            o.area() <= FOOTPRINT_MAX.1 * area && o.width.max(o.depth) <= LONGEST_SIDE_MAX * longest
        })
}

/// One try at a room of `count` objects; `None` when it does not come out.
fn try_room(rng: &mut Rng, count: usize) -> Option<Room> {
    let room = Room {
        half_width: uniform(rng, ROOM_WIDTH) / 2.0,
        half_depth: uniform(rng, ROOM_DEPTH) / 2.0,
        objects: Vec::with_capacity(count),
    };
    let mut layout = Layout {
        room,
        keep_free: Vec::new(),
    };
    let wardrobe = rng.random_range(0.0..1.0) < WARDROBE;
    // The drawn count is kept: nightstands, then the wardrobe, give way when it is small.
    let nightstands = pick(rng, &NIGHTSTANDS).min(count - 1);
    let wardrobe = wardrobe && 1 + nightstands < count;
    let (bed_wall, bed_along) = place_bed(rng, &mut layout, nightstands)?;
    if wardrobe {
        let s = size(rng, WARDROBE_SIZES, 1.0);
        let front = WARDROBE_FRONT_CLEARANCE;
        place_on_wall(
            rng,
            &mut layout,
            Label::BottomCabinet,
            s,
            bed_wall,
            WARDROBE_IN_CORNER,
            front,
        )?;
    }
    let mut tries = 0;
    while layout.room.objects.len() < count {
        tries += 1;
        if tries > ATTEMPTS.0 {
            return None;
        }
        let piece = pick(rng, &OPTIONAL);
        let room_for = count - layout.room.objects.len();
        place_optional(rng, &mut layout, piece, bed_wall, bed_along, room_for);
    }
    passes_filters(&layout.room).then_some(layout.room)
}

/// A bedroom drawn from `rng`: its object count from [`COUNT_SHARES`], then furnished by the
/// rules above, retried until it fits and passes the filters (at most [`ATTEMPTS`]`.1`
/// tries; `None` past them, which no seed of the shipped set reaches).
pub fn generate_room(rng: &mut Rng) -> Option<Room> {
    let count = pick(rng, &COUNT_SHARES);
    (0..ATTEMPTS.1).find_map(|_| try_room(rng, count))
}

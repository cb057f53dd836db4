//! The generated bedroom set: seeded, valid, shaped as the reference data is.

use std::collections::BTreeMap;

use dualgf_sim::rooms::dataset::{ROOMS, TEST_ROOMS};
use dualgf_sim::rooms::generator::{COUNT_SHARES, FOOTPRINT_MAX, OBJECT_COUNTS, generate_room};
use dualgf_sim::rooms::{AUGMENTATIONS, Label, Room, RoomObject, RoomSet, Split};
use dualgf_sim::seeding::stream;

fn shipped() -> RoomSet {
    RoomSet::shipped().unwrap()
}

#[test]
fn the_set_has_the_reference_counts_and_is_reproducible() {
    let set = shipped();
    assert_eq!(set.rooms.len(), ROOMS);
    assert_eq!(set.indices(Split::Test).len(), TEST_ROOMS);
    assert_eq!(set.indices(Split::Train).len(), ROOMS - TEST_ROOMS);
    assert_eq!(set, shipped(), "the same seed gives the same set");
    let other = RoomSet::generate(1, 20, 2).unwrap();
    assert_ne!(other.rooms[..20], set.rooms[..20]);
}

#[test]
fn every_room_and_every_augmentation_is_valid_and_passes_the_filters() {
    let set = shipped();
    for (i, room) in set.rooms.iter().enumerate() {
        let n = room.objects.len();
        assert!(
            (OBJECT_COUNTS.0..=OBJECT_COUNTS.1).contains(&n),
            "room {i}: {n}"
        );
        assert_eq!(
            room.objects
                .iter()
                .filter(|o| o.label == Label::Bed)
                .count(),
            1,
            "room {i} has one bed"
        );
        let covered: f32 = room.objects.iter().map(RoomObject::area).sum();
        assert!(covered <= FOOTPRINT_MAX.0 * room.area());
        for a in AUGMENTATIONS {
            a.apply(room)
                .check()
                .unwrap_or_else(|e| panic!("room {i} {a:?}: {e}"));
        }
    }
}

#[test]
fn object_counts_follow_the_reference_histogram() {
    let set = shipped();
    let mut counts = BTreeMap::new();
    for room in &set.rooms {
        *counts.entry(room.objects.len()).or_insert(0usize) += 1;
    }
    for (k, share) in COUNT_SHARES {
        let got = counts.get(&k).copied().unwrap_or(0) as f32 / ROOMS as f32;
        // Binomial std over 839 rooms is at most 0.017; 4 std.
        assert!(
            (got - share).abs() < 0.07,
            "{k} objects: {got} against {share}"
        );
    }
}

#[test]
fn wall_furniture_faces_the_room() {
    // A bed's front (its local +y) points away from the wall it stands against.
    for room in shipped().rooms.iter().take(200) {
        let bed = room.objects.iter().find(|o| o.label == Label::Bed).unwrap();
        let front = (-bed.yaw.sin(), bed.yaw.cos());
        let towards_centre = -(bed.x * front.0 + bed.y * front.1);
        assert!(towards_centre >= -1e-4, "{bed:?} faces its wall");
    }
}

#[test]
fn the_augmentations_are_the_eight_views_and_turn_back() {
    let room = generate_room(&mut stream(7, 1, 0)).unwrap();
    let views: Vec<Room> = AUGMENTATIONS.iter().map(|a| a.apply(&room)).collect();
    assert_eq!(views[0], room);
    for (i, a) in views.iter().enumerate() {
        for b in &views[i + 1..] {
            assert_ne!(a, b, "two augmentations give the same view");
        }
    }
    // Four quarter turns, or two mirrors, come back to the room (to rounding).
    let turn = AUGMENTATIONS[1];
    let back = (0..4).fold(room.clone(), |r, _| turn.apply(&r));
    let mirror = AUGMENTATIONS[4];
    let twice = mirror.apply(&mirror.apply(&room));
    for r in [back, twice] {
        assert!((r.half_width - room.half_width).abs() < 1e-6);
        for (o, p) in r.objects.iter().zip(&room.objects) {
            assert!(
                (o.x - p.x).abs() < 1e-5 && (o.y - p.y).abs() < 1e-5,
                "{o:?} {p:?}"
            );
            let dyaw = (o.yaw - p.yaw).rem_euclid(std::f32::consts::TAU);
            assert!(!(1e-5..=std::f32::consts::TAU - 1e-5).contains(&dyaw));
        }
    }
}

#[test]
fn a_room_with_overlapping_or_outside_objects_is_refused() {
    let mut room = generate_room(&mut stream(3, 1, 0)).unwrap();
    room.check().unwrap();
    let first = room.objects[0];
    room.objects.push(first);
    let err = room.check().unwrap_err().to_string();
    assert!(err.contains("overlap"), "{err}");
    room.objects.pop();
    room.objects[0].x += 2.0 * room.half_width;
    assert!(
        room.check()
            .unwrap_err()
            .to_string()
            .contains("past the walls")
    );
    room.objects[0].x = f32::NAN;
    assert!(room.check().unwrap_err().to_string().contains("finite"));
}

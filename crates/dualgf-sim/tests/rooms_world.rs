//! The room world: boxes that translate and turn, zero friction, walls, contacts, the
//! Brownian shuffle and overlap removal.

use dualgf_sim::rooms::generator::generate_room;
use dualgf_sim::rooms::world::penetration;
use dualgf_sim::rooms::{Label, Room, RoomConfig, RoomObject, RoomWorld};
use dualgf_sim::seeding::stream;

fn object(x: f32, y: f32, yaw: f32) -> RoomObject {
    RoomObject {
        label: Label::BottomCabinet,
        x,
        y,
        yaw,
        width: 0.6,
        depth: 0.4,
    }
}

fn room(objects: Vec<RoomObject>) -> Room {
    Room {
        half_width: 2.0,
        half_depth: 1.5,
        objects,
    }
}

#[test]
fn a_free_object_moves_and_turns_exactly_as_commanded() {
    let c = RoomConfig::default();
    let mut world = RoomWorld::new(
        &c,
        &room(vec![object(0.0, 0.0, 0.0), object(1.0, 1.0, 0.0)]),
    );
    for k in 1..=5 {
        assert_eq!(world.step(&[1.0, -0.5, 0.8, 0.0, 0.0, 0.0]), 0);
        let o = world.room().objects[0];
        let t = c.dt * k as f32;
        assert!(
            (o.x - t).abs() < 1e-5 && (o.y + 0.5 * t).abs() < 1e-5,
            "{o:?}"
        );
        assert!((o.yaw - 0.8 * t).abs() < 1e-5, "{o:?}");
        assert_eq!(
            world.room().objects[1],
            object(1.0, 1.0, 0.0),
            "at rest it stays"
        );
    }
}

#[test]
fn the_positional_and_angular_parts_are_scaled_apart() {
    let c = RoomConfig::default();
    let mut world = RoomWorld::new(
        &c,
        &room(vec![object(0.0, 0.0, 0.0), object(1.0, 1.0, 0.0)]),
    );
    // Positions scaled by 4 / 8 (the largest linear component), angles by 4 / 16.
    world.step(&[8.0, 2.0, 16.0, -4.0, 0.0, 1.0]);
    let (a, b) = (world.room().objects[0], world.room().objects[1]);
    assert!(
        (a.x - 4.0 * c.dt).abs() < 1e-4 && (a.y - 1.0 * c.dt).abs() < 1e-4,
        "{a:?}"
    );
    assert!((b.x - (1.0 - 2.0 * c.dt)).abs() < 1e-4, "{b:?}");
    assert!((a.yaw - 4.0 * c.dt).abs() < 1e-4 && (b.yaw - 0.25 * c.dt).abs() < 1e-4);
}

#[test]
fn walls_hold_objects_in_without_friction_and_are_not_counted() {
    let c = RoomConfig::default();
    // Driven into the +x wall at an angle: it stops there and slides on along y unslowed.
    let mut world = RoomWorld::new(
        &c,
        &room(vec![object(1.0, -1.0, 0.0), object(-1.5, 1.0, 0.0)]),
    );
    let mut ys = vec![];
    for _ in 0..40 {
        assert_eq!(world.step(&[2.0, 0.5, 0.0, 0.0, 0.0, 0.0]), 0);
        ys.push(world.room().objects[0].y);
    }
    let o = world.room().objects[0];
    assert!(o.x + o.width / 2.0 <= 2.0 + 1e-3, "{o:?}");
    assert!(o.x + o.width / 2.0 > 2.0 - 0.1, "{o:?}");
    let last = ys[ys.len() - 1] - ys[ys.len() - 2];
    assert!(
        (last - 0.5 * c.dt).abs() < 1e-3,
        "friction slowed it: {last}"
    );
}

#[test]
fn two_objects_pushed_together_count_one_pair_and_stay_apart() {
    let c = RoomConfig::default();
    let mut world = RoomWorld::new(
        &c,
        &room(vec![
            object(-0.6, 0.0, 0.0),
            object(0.6, 0.0, 0.3),
            object(0.0, 1.0, 0.0),
        ]),
    );
    let push = [1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let counts: Vec<u32> = (0..40).map(|_| world.step(&push)).collect();
    let first = counts.iter().position(|&n| n > 0).expect("they meet");
    assert!(counts[first..].iter().all(|&n| n <= 1), "{counts:?}");
    assert_eq!(world.touched_pairs()[1..], [false, false]);
    let objects = &world.room().objects;
    assert!(penetration(&objects[0], &objects[1]) < 0.01, "{objects:?}");
}

#[test]
fn a_brownian_shuffle_then_overlap_removal_gives_a_valid_reproducible_room() {
    let c = RoomConfig::default();
    let target = generate_room(&mut stream(11, 1, 0)).unwrap();
    let shuffle = || {
        let mut world = RoomWorld::new(&c, &target);
        // A.3: 1000 steps of N(0, 5²) m/s and N(0, 2²) rad/s.
        world.brownian(&mut stream(11, 2, 0), 1000, 5.0, 2.0);
        let removed = world.remove_overlaps().unwrap();
        (world.room().clone(), removed)
    };
    let (shuffled, _) = shuffle();
    assert_eq!(
        shuffled,
        shuffle().0,
        "the same seed gives the same shuffle"
    );
    let moved: f32 = shuffled
        .objects
        .iter()
        .zip(&target.objects)
        .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y))
        .sum::<f32>()
        / target.objects.len() as f32;
    assert!(
        moved > 0.3,
        "the shuffle moved objects {moved} m on average"
    );
    // Feasible by the check every reset makes (no overlap, nothing in a wall).
    shuffled.check().unwrap();
    for (i, a) in shuffled.objects.iter().enumerate() {
        for b in &shuffled.objects[i + 1..] {
            assert!(penetration(a, b) <= 2e-4, "{a:?} and {b:?} overlap");
        }
    }
}

#[test]
fn a_lasting_contact_is_one_contact_event_and_a_touching_pair_at_every_step() {
    let c = RoomConfig::default();
    // Two cabinets 5 cm apart along x; the left one is pushed into the right one and held
    // there (the right one, pushed back, stays in contact).
    let mut world = RoomWorld::new(
        &c,
        &room(vec![object(-0.325, 0.0, 0.0), object(0.325, 0.0, 0.0)]),
    );
    let (mut touching, mut events) = (vec![], vec![]);
    for _ in 0..6 {
        touching.push(world.step(&[1.0, 0.0, 0.0, -1.0, 0.0, 0.0]));
        events.push(world.contact_events());
    }
    assert_eq!(touching, [1; 6], "pressed together at every step");
    assert_eq!(
        events,
        [1, 0, 0, 0, 0, 0],
        "one event: the pair was apart before"
    );
    // Apart again, then back: a second event.
    for _ in 0..10 {
        world.step(&[-1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    }
    assert_eq!(world.step(&[-1.0, 0.0, 0.0, 1.0, 0.0, 0.0]), 0);
    let mut again = 0;
    for _ in 0..20 {
        world.step(&[1.0, 0.0, 0.0, -1.0, 0.0, 0.0]);
        again += world.contact_events();
    }
    assert_eq!(again, 1, "touching again after a gap is a new event");
}

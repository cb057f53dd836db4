//! Room Rearrangement as a family: examples of every kind, scene arrays, and a batch of
//! rooms of different object counts stepped together.

use std::sync::Arc;

use dualgf_sim::rooms::encoding::{MAX_OBJECTS, ROOM_WIDTH, SLOT_WIDTH, dim};
use dualgf_sim::rooms::{RoomConfig, RoomTask, Rooms};
use dualgf_sim::{Environment, ExampleKind, Family, FamilyEnv, SupportProcedure, VecEnv};

fn config() -> RoomConfig {
    RoomConfig::default()
}

fn presence(state: &[f32]) -> Vec<f32> {
    state[ROOM_WIDTH..]
        .chunks_exact(SLOT_WIDTH)
        .map(|s| s[6])
        .collect()
}

#[test]
fn examples_of_every_kind_are_seeded_and_feasible() {
    let c = config();
    let support = ExampleKind::Support {
        group: 1,
        procedure: SupportProcedure::Uniform,
    };
    for kind in [ExampleKind::Initial, ExampleKind::Target, support] {
        let a = Rooms::examples(&c, RoomTask::Room, kind, 30, 4).unwrap();
        let b = Rooms::examples(&c, RoomTask::Room, kind, 30, 4).unwrap();
        assert_eq!(a.states, b.states, "{kind:?} is not reproducible");
        assert_eq!(a.count(), 30, "{kind:?}");
        for row in a.states.chunks_exact(dim()) {
            Rooms::decode(&c, row).check().unwrap_or_else(|e| {
                // Overlap removal leaves at most its tolerance; the check's is 0.1 mm too.
                panic!("{kind:?}: {e}")
            });
            let p = presence(row);
            let n = p.iter().filter(|&&x| x == 1.0).count();
            assert!((3..=8).contains(&n) && p[..n].iter().all(|&x| x == 1.0));
        }
    }
    let other = Rooms::examples(&c, RoomTask::Room, support, 30, 5).unwrap();
    assert_ne!(
        other.states,
        Rooms::examples(&c, RoomTask::Room, support, 30, 4)
            .unwrap()
            .states
    );
}

#[test]
fn initial_states_are_where_seeded_environments_start() {
    let c = config();
    let initial = Rooms::examples(&c, RoomTask::Room, ExampleKind::Initial, 3, 40).unwrap();
    for i in 0..3u64 {
        let env = Rooms::new_env(Arc::new(c.clone()), RoomTask::Room, 40 + i).unwrap();
        let mut s = vec![0.0; dim()];
        env.observe(&mut s);
        assert_eq!(s, initial.row(i as usize));
    }
}

#[test]
fn scenes_cross_as_arrays_and_bad_ones_are_named() {
    let c = Arc::new(config());
    let rooms: Vec<_> = (0..4)
        .map(|s| {
            Rooms::new_env(c.clone(), RoomTask::Room, s)
                .unwrap()
                .scene()
        })
        .collect();
    let arrays = Rooms::scenes_to_arrays(&rooms);
    assert_eq!(
        arrays.arrays.iter().map(|a| a.name).collect::<Vec<_>>(),
        Rooms::SCENE_ARRAYS
    );
    assert_eq!(Rooms::scenes_from_arrays(&arrays, 4).unwrap(), rooms);
    let mut bad = arrays.clone();
    if let dualgf_sim::ArrayValues::I64(v) = &mut bad.arrays[2].values {
        v[0] = 12;
    }
    let err = Rooms::scenes_from_arrays(&bad, 4).unwrap_err().to_string();
    assert!(err.contains("label 12"), "{err}");
    // A room with an object past the walls is refused by the environment.
    let mut env = Rooms::new_env(c, RoomTask::Room, 0).unwrap();
    let mut outside = rooms[0].clone();
    outside.objects[0].x = 10.0;
    assert!(env.reset_to_scene(outside, None).is_err());
}

#[test]
fn a_batch_of_mixed_counts_steps_and_padding_never_moves() {
    let c = Arc::new(config());
    // Seeds 8 apart start from different test rooms (a seed's start is seed mod 664).
    let envs: Vec<_> = (0..16)
        .map(|s| Rooms::new_env(c.clone(), RoomTask::Room, 8 * s).unwrap())
        .collect();
    let counts: Vec<usize> = envs.iter().map(|e| e.scene().objects.len()).collect();
    assert!(
        counts.iter().any(|&n| n != counts[0]),
        "the batch mixes counts: {counts:?}"
    );
    let mut batch = VecEnv::new(envs).unwrap();
    let mut collisions = 0;
    for t in 0..30 {
        let actions: Vec<f32> = (0..16 * 3 * MAX_OBJECTS)
            .map(|k| ((k * 7 + t) as f32 * 0.37).sin() * 2.0)
            .collect();
        let out = batch.step(&actions).unwrap();
        collisions += out.collisions.iter().sum::<u32>();
        for (row, &n) in out.states.chunks_exact(dim()).zip(&counts) {
            let slots = &row[ROOM_WIDTH..];
            for slot in slots.chunks_exact(SLOT_WIDTH).skip(n) {
                assert!(slot.iter().all(|&v| v == 0.0), "a padding slot moved");
            }
        }
    }
    assert!(
        collisions > 0,
        "random pushes in furnished rooms collide sometimes"
    );
}

#[test]
fn every_shuffled_start_passes_the_check_a_reset_makes() {
    // Overlap removal stops by the check's own rules, so a start taken back through
    // `reset_to_scene` (a user's copy of it, a validation shuffle) is accepted. These three
    // starts failed it when removal measured penetration by another query.
    let config = Arc::new(config());
    for seed in [369, 595, 596] {
        let mut env = Rooms::new_env(config.clone(), RoomTask::Room, seed).unwrap();
        let room = env.scene();
        room.check().unwrap();
        env.reset_to_scene(room, Some(0)).unwrap();
    }
}

#[test]
fn training_seeds_start_from_training_rooms_and_evaluation_seeds_from_test_rooms() {
    use dualgf_sim::rooms::env::TRAINING_SEEDS_FROM;
    use dualgf_sim::rooms::{RoomSet, Split};
    let set = RoomSet::shared();
    // A room is told apart by its objects' sizes (a shuffle moves, never resizes).
    let sizes = |room: &dualgf_sim::rooms::Room| -> Vec<(u32, u32)> {
        let mut s: Vec<_> = room
            .objects
            .iter()
            .map(|o| (o.width.to_bits(), o.depth.to_bits()))
            .collect();
        s.sort();
        s
    };
    let of = |split| -> Vec<Vec<(u32, u32)>> {
        set.indices(split)
            .into_iter()
            .map(|i| sizes(&set.rooms[i]))
            .collect()
    };
    let (train, test) = (of(Split::Train), of(Split::Test));
    let config = Arc::new(config());
    for (seed, from_train) in [(0, false), (663, false), (1_000_000, false)]
        .into_iter()
        .chain([
            (TRAINING_SEEDS_FROM, true),
            (TRAINING_SEEDS_FROM + 6047, true),
        ])
    {
        let env = Rooms::new_env(config.clone(), RoomTask::Room, seed).unwrap();
        let room = sizes(&env.scene());
        assert_eq!(train.contains(&room), from_train, "seed {seed}");
        assert_eq!(test.contains(&room), !from_train, "seed {seed}");
    }
}

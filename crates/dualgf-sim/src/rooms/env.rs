//! The episode logic of Room Rearrangement.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};

use super::encoding::{self, MAX_OBJECTS};
use super::{Room, RoomConfig, RoomSet, RoomWorld, Split};
use crate::seeding::{self, Rng};
use crate::{Environment, FamilyEnv, SimError, SimResult, StateLayout, Transition};

/// One room environment (App. A.3).
///
/// A reset takes one of the test rooms in one of its 8 views (by the seed, [`start_room`];
/// seeds from [`TRAINING_SEEDS_FROM`] on take a training room), shuffles it by Brownian
/// motion and removes overlaps by simulation ([`shuffled_start`]); a step sets every object's velocity from its `(vx, vy, ω)` in
/// the padded action (padding slots' entries are ignored) and runs the physics sub-steps,
/// counting the object pairs that touched. The task has no reward of its own (the paper
/// scores rooms by coverage and collisions); episodes are truncated at the horizon.
pub struct RoomEnv {
    config: Arc<RoomConfig>,
    layout: StateLayout,
    rng: Rng,
    world: RoomWorld,
    elapsed: usize,
}

/// The test starts of `set`: every test room in each of its 8 views, room-major (83 × 8 =
/// 664 for the shipped set).
pub fn test_starts(set: &RoomSet) -> usize {
    set.indices(Split::Test).len() * super::AUGMENTATIONS.len()
}

/// Start `start` of `split` in `set` (mod the split's rooms × 8 views; room `start / 8`,
/// view `start % 8`), shuffled by [`RoomConfig::shuffle_substeps`] Brownian sub-steps drawn
/// from `rng`, then with overlaps removed.
pub fn shuffled_start(
    config: &RoomConfig,
    set: &RoomSet,
    split: Split,
    start: usize,
    rng: &mut Rng,
) -> SimResult<Room> {
    let rooms = set.indices(split);
    let views = super::AUGMENTATIONS.len();
    let k = start % (rooms.len() * views);
    let room = super::AUGMENTATIONS[k % views].apply(&set.rooms[rooms[k / views]]);
    shuffle(config, &room, rng)
}

/// Seeds from this one on start episodes from the training rooms instead of the test rooms:
/// the learned baselines' training episodes (`dualgf.learned.training.TRAINING_SEED`, 10⁹)
/// must not see the test rooms, which the fields never see either.
pub const TRAINING_SEEDS_FROM: u64 = 1_000_000_000;

/// The room a reset starts from: seeded `s < TRAINING_SEEDS_FROM`, test start `s mod 664`
/// (so seeds `s .. s + 663` start from every test room in every view once, the evaluation's
/// 83 × 8 starts); seeded from [`TRAINING_SEEDS_FROM`] on, training start `s mod 6048`;
/// unseeded, a test start drawn from the environment's stream.
pub(crate) fn start_room(config: &RoomConfig, seed: Option<u64>, rng: &mut Rng) -> SimResult<Room> {
    let set = RoomSet::shared();
    let (split, start) = match seed {
        Some(s) if s >= TRAINING_SEEDS_FROM => (Split::Train, s),
        Some(s) => (Split::Test, s),
        None => (Split::Test, rng.random_range(0..test_starts(set)) as u64),
    };
    let starts = set.indices(split).len() * super::AUGMENTATIONS.len();
    shuffled_start(config, set, split, (start % starts as u64) as usize, rng)
}

/// `room` shuffled by Brownian motion from `rng`, then with overlaps removed.
pub fn shuffle(config: &RoomConfig, room: &Room, rng: &mut Rng) -> SimResult<Room> {
    let mut world = RoomWorld::new(config, room);
    world.brownian(
        rng,
        config.shuffle_substeps,
        config.shuffle_linear_std,
        config.shuffle_angular_std,
    );
    world.remove_overlaps()?;
    Ok(world.room().clone())
}

/// Each of `rooms` shuffled as a test start is ([`shuffle`]), room `i` from its own stream
/// of `seed` (so a room's shuffle does not depend on the others or on the thread count);
/// every room is checked first. Rooms that are not in the shipped set (a validation set
/// generated from another seed, a user's own) start episodes this way.
pub fn shuffle_rooms(config: &RoomConfig, rooms: &[Room], seed: u64) -> SimResult<Vec<Room>> {
    use rayon::prelude::*;
    super::scene::check_rooms(rooms)?;
    let watch = crate::interrupt::Watch::start();
    rooms
        .par_iter()
        .enumerate()
        .map(|(i, room)| {
            watch.check()?;
            shuffle(
                config,
                room,
                &mut seeding::stream(seed, seeding::salt::SHUFFLE, i as u64),
            )
        })
        .collect()
}

impl RoomEnv {
    /// A new environment, reset with `seed`.
    pub fn new(config: Arc<RoomConfig>, seed: u64) -> SimResult<Self> {
        let mut rng = Rng::seed_from_u64(seed);
        let room = start_room(&config, Some(seed), &mut rng)?;
        Ok(RoomEnv {
            world: RoomWorld::new(&config, &room),
            layout: encoding::layout(),
            config,
            rng,
            elapsed: 0,
        })
    }

    /// The physics world.
    pub fn world(&self) -> &RoomWorld {
        &self.world
    }

    fn start(&mut self, room: &Room) {
        self.world = RoomWorld::new(&self.config, room);
        self.elapsed = 0;
    }
}

impl FamilyEnv for RoomEnv {
    type Scene = Room;

    /// The current room, every object where it is now.
    fn scene(&self) -> Room {
        self.world.room().clone()
    }

    /// Starts an episode in a given room (checked first, never changed: overlapping objects
    /// are refused, not separated). It may hold at most [`MAX_OBJECTS`] objects.
    fn reset_to_scene(&mut self, room: Room, seed: Option<u64>) -> SimResult<()> {
        if room.objects.is_empty() || room.objects.len() > MAX_OBJECTS {
            return Err(SimError::InvalidScene(format!(
                "a room holds 1 to {MAX_OBJECTS} objects, got {}",
                room.objects.len()
            )));
        }
        room.check()?;
        seeding::reseed(&mut self.rng, seed);
        self.start(&room);
        Ok(())
    }
}

impl Environment for RoomEnv {
    fn layout(&self) -> &StateLayout {
        &self.layout
    }

    fn action_dim(&self) -> usize {
        3 * MAX_OBJECTS
    }

    fn reset(&mut self, seed: Option<u64>) -> SimResult<()> {
        seeding::reseed(&mut self.rng, seed);
        let room = start_room(&self.config, seed, &mut self.rng)?;
        self.start(&room);
        Ok(())
    }

    fn observe(&self, out: &mut [f32]) {
        encoding::encode(self.world.room(), out);
    }

    fn step(&mut self, action: &[f32]) -> Transition {
        let n = self.world.room().objects.len();
        let collisions = self.world.step(&action[..3 * n]);
        self.elapsed += 1;
        Transition {
            reward: 0.0,
            collisions,
            contact_events: self.world.contact_events(),
            terminated: false,
            truncated: self.elapsed >= self.config.horizon,
        }
    }

    fn elapsed(&self) -> usize {
        self.elapsed
    }
}

//! Initial states, target examples and support examples of Room Rearrangement (A.3), each
//! draw from its own seeded stream, so that example `i` of a seed does not depend on how
//! many are drawn.

use rand::SeedableRng;
use rayon::prelude::*;

use super::encoding::{self, dim};
use super::env::{shuffle, start_room};
use super::{Room, RoomConfig, RoomSet, RoomWorld, Split};
use crate::seeding::{self, stream};
use crate::{ExampleSet, SimResult};

/// Salts of the streams: support chains (initial states use the environments' own seeds).
const SUPPORT_SALT: u64 = 0x5355_5050; // "SUPP"
/// Brownian sub-steps between two snapshots of a support chain (A.3: 800).
pub const SNAPSHOT_SUBSTEPS: usize = 800;
/// Snapshots per support chain: one chain per view of a training room, so 8 chains and
/// 96 snapshots per room, near A.3's 100 per room.
pub const SNAPSHOTS_PER_CHAIN: usize = 12;

fn states(rooms: &[Room]) -> ExampleSet {
    let mut states = vec![0.0; rooms.len() * dim()];
    for (room, out) in rooms.iter().zip(states.chunks_exact_mut(dim())) {
        encoding::encode(room, out);
    }
    ExampleSet {
        layout: encoding::layout(),
        states,
    }
}

/// `count` initial states: state `i` is where an environment reset with `seed + i` starts
/// (a test room in one of its views, or a training room from `TRAINING_SEEDS_FROM` on,
/// shuffled by Brownian motion, overlaps removed).
pub fn initial_states(config: &RoomConfig, count: usize, seed: u64) -> SimResult<ExampleSet> {
    let watch = crate::interrupt::Watch::start();
    let rooms = (0..count as u64)
        .into_par_iter()
        .map(|i| {
            watch.check()?;
            let seed = seed.wrapping_add(i);
            let mut rng = seeding::Rng::seed_from_u64(seed);
            start_room(config, Some(seed), &mut rng)
        })
        .collect::<SimResult<Vec<_>>>()?;
    Ok(states(&rooms))
}

/// `count` target examples: the training rooms in their 8 views, in order, repeated when
/// `count` exceeds them (6 048); `seed` starts the cycle at a seeded offset.
pub fn target_examples(count: usize, seed: u64) -> ExampleSet {
    let views = RoomSet::shared().augmented(Split::Train);
    let start = (seeding::derive_seed(seed, 0x5441_5247, 0) % views.len() as u64) as usize;
    let rooms: Vec<Room> = (0..count)
        .map(|i| views[(start + i) % views.len()].clone())
        .collect();
    states(&rooms)
}

/// `count` support examples (A.3): chains of Brownian motion from the training rooms' views,
/// a snapshot every [`SNAPSHOT_SUBSTEPS`] sub-steps made feasible by overlap removal (on a
/// copy: the chain goes on from where the shuffle left it). Chain `c` starts from view
/// `c mod 6048` and draws from its own stream; a snapshot whose overlaps cannot be removed
/// is skipped and the chain moves on (four tries per snapshot), so every example is
/// feasible and a set may come out shorter than `count` (never yet seen).
pub fn support_examples(config: &RoomConfig, count: usize, seed: u64) -> SimResult<ExampleSet> {
    let views = RoomSet::shared().augmented(Split::Train);
    let chains = count.div_ceil(SNAPSHOTS_PER_CHAIN);
    let watch = crate::interrupt::Watch::start();
    let rooms: Vec<Room> = (0..chains)
        .into_par_iter()
        .map(|c| -> SimResult<Vec<Room>> {
            let mut rng = stream(seed, SUPPORT_SALT, c as u64);
            let mut world = RoomWorld::new(config, &views[c % views.len()]);
            let want = SNAPSHOTS_PER_CHAIN.min(count - c * SNAPSHOTS_PER_CHAIN);
            let mut snapshots = Vec::with_capacity(want);
            // At most 4 tries per snapshot: an infeasible one is skipped.
            for _ in 0..4 * want {
                if snapshots.len() == want {
                    break;
                }
                watch.check()?;
                world.brownian(
                    &mut rng,
                    SNAPSHOT_SUBSTEPS,
                    config.shuffle_linear_std,
                    config.shuffle_angular_std,
                );
                if let Ok(room) = shuffle_free(config, world.room()) {
                    snapshots.push(room);
                }
            }
            Ok(snapshots)
        })
        .collect::<SimResult<Vec<_>>>()?
        .into_iter()
        .flatten()
        .take(count)
        .collect();
    Ok(states(&rooms))
}

/// `room` with overlaps removed, not shuffled further.
fn shuffle_free(config: &RoomConfig, room: &Room) -> SimResult<Room> {
    let still = RoomConfig {
        shuffle_substeps: 0,
        ..config.clone()
    };
    shuffle(&still, room, &mut stream(0, 0, 0))
}

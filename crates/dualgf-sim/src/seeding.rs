//! Seed derivation: one user seed gives independent, reproducible streams.
//!
//! Streams are indexed (by environment, by layout, by example), so results do not depend
//! on how many threads drew them or in which order.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random number generator used everywhere in dualgf (portable and reproducible).
pub type Rng = ChaCha8Rng;

/// SplitMix64 finaliser: a bijective mix of 64 bits.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of stream `index` under the user seed `seed` (for a family named by `salt`).
pub fn derive_seed(seed: u64, salt: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed ^ splitmix64(salt)).wrapping_add(index))
}

/// A generator for stream `index` of family `salt` under `seed`.
pub fn stream(seed: u64, salt: u64, index: u64) -> Rng {
    Rng::seed_from_u64(derive_seed(seed, salt, index))
}

/// Re-seeds `rng` with `seed` when one is given; with `None` it goes on with its stream
/// (the `seed` argument of the environments' resets).
pub fn reseed(rng: &mut Rng, seed: Option<u64>) {
    if let Some(seed) = seed {
        *rng = Rng::seed_from_u64(seed);
    }
}

/// Salts that keep the sampler families apart (changing one changes that family's draws).
pub mod salt {
    /// Target examples.
    pub const TARGET: u64 = 0x7461_7267;
    /// Support examples.
    pub const SUPPORT: u64 = 0x7375_7070;
    /// Initial states.
    pub const INITIAL: u64 = 0x696e_6974;
    /// The one fixed layout of `navigation-static`.
    pub const STATIC_LAYOUT: u64 = 0x7374_6174;
    /// Shuffles of given rooms (`rooms::env::shuffle_rooms`).
    pub const SHUFFLE: u64 = 0x7368_7566;
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(7, salt::TARGET, 3).random();
        let b: u64 = stream(7, salt::TARGET, 3).random();
        let c: u64 = stream(7, salt::TARGET, 4).random();
        let d: u64 = stream(7, salt::SUPPORT, 3).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }
}

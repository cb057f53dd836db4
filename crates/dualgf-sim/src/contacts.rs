//! The one collision-counting rule of every family (§5.2 ACN: pairs `c_ij`).
//!
//! Two bodies *touch* in a physics sub-step when the gap between their shapes, after that
//! sub-step, is at most a tolerance (exact parry distance, so discs, balls and boxes are
//! treated alike). A pair counts once per environment step if it touched in any of the
//! step's sub-steps: EbOR averages a per-pair contact indicator over its four sub-steps and
//! binarises it (`> 0`), which is the same thing (reference-environments.md §5).
//!
//! A *contact event* is a pair that touches in a step and did not in the one before (the
//! first step's contacts are all events): a lasting contact counts once, where the count of
//! touching pairs counts it at every step. App. D.5's "collisions" can be read either way;
//! [`ContactCounter::count`] and [`ContactCounter::events`] give both.
//!
//! Which pairs are watched is the family's choice: the agent against every obstacle and
//! wall in Navigation, every ball pair (walls excluded) in Ball Rearrangement.

use rapier2d::prelude::{ColliderHandle, PhysicsWorld, RigidBodyHandle};

use crate::parry::query;

/// Every pair `(i, j)`, `i < j` in lexicographic order, of the first colliders of `bodies`.
pub fn body_pairs(
    world: &PhysicsWorld,
    bodies: &[RigidBodyHandle],
) -> Vec<(ColliderHandle, ColliderHandle)> {
    let colliders: Vec<ColliderHandle> = bodies
        .iter()
        .map(|&b| world.bodies[b].colliders()[0])
        .collect();
    colliders
        .iter()
        .enumerate()
        .flat_map(|(i, &a)| colliders[i + 1..].iter().map(move |&b| (a, b)))
        .collect()
}

/// Counts, per environment step, the watched collider pairs that touched.
#[derive(Debug, Clone)]
pub struct ContactCounter {
    pairs: Vec<(ColliderHandle, ColliderHandle)>,
    /// Sum of the two shapes' bounding radii per pair: a cheap test that skips the exact
    /// distance query for pairs whose centres are far apart.
    reach: Vec<f32>,
    touched: Vec<bool>,
    /// The pairs that touched during the previous environment step.
    previous: Vec<bool>,
    tolerance: f32,
}

impl ContactCounter {
    /// Watches `pairs` of colliders of `world`; a gap ≤ `tolerance` (metres) is a contact.
    pub fn new(
        world: &PhysicsWorld,
        pairs: Vec<(ColliderHandle, ColliderHandle)>,
        tolerance: f32,
    ) -> Self {
        let radius = |h: ColliderHandle| world.colliders[h].shape().compute_local_bounding_sphere();
        let reach = pairs
            .iter()
            .map(|&(a, b)| {
                let (sa, sb) = (radius(a), radius(b));
                sa.radius + sb.radius + sa.center.length() + sb.center.length()
            })
            .collect();
        ContactCounter {
            touched: vec![false; pairs.len()],
            previous: vec![false; pairs.len()],
            pairs,
            reach,
            tolerance,
        }
    }

    /// Forgets the contacts of the previous environment step.
    pub fn begin_step(&mut self) {
        std::mem::swap(&mut self.previous, &mut self.touched);
        self.touched.fill(false);
    }

    /// Marks the watched pairs that touch in `world`'s current positions (call after each
    /// sub-step).
    pub fn record(&mut self, world: &PhysicsWorld) {
        for ((&(a, b), reach), touched) in self.pairs.iter().zip(&self.reach).zip(&mut self.touched)
        {
            if *touched {
                continue;
            }
            let (ca, cb) = (&world.colliders[a], &world.colliders[b]);
            let (pa, pb) = (ca.position(), cb.position());
            if (pa.translation - pb.translation).length() > reach + self.tolerance {
                continue;
            }
            *touched = query::distance(pa, ca.shape(), pb, cb.shape())
                .map(|d| d.distance <= self.tolerance)
                .unwrap_or(false);
        }
    }

    /// Whether watched pair `i` touched during this environment step.
    pub fn touched(&self) -> &[bool] {
        &self.touched
    }

    /// Number of watched pairs that touched during this environment step.
    pub fn count(&self) -> u32 {
        self.touched.iter().filter(|t| **t).count() as u32
    }

    /// Contact events of this environment step: watched pairs that touched during it and
    /// not during the previous one.
    pub fn events(&self) -> u32 {
        self.touched
            .iter()
            .zip(&self.previous)
            .filter(|(now, before)| **now && !**before)
            .count() as u32
    }
}

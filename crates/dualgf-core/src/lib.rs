//! # dualgf-core
//!
//! The DualGF planner loop ([`dualgf`], [`rollout`]), DualGF+ ([`dualgf_plus`]), the planning baselines
//! ([`baselines`]: PRM, potential field, TarGF(ORCA)'s collision avoidance) and the
//! evaluation metrics ([`metrics`]: Navigation and Tracking's TRS/SR/ACN, Ball
//! Rearrangement's pseudo-likelihoods and coverage score).
//! Batched over environments; knows nothing of Python: the score networks come in through
//! the [`FieldPair`] trait.

#![warn(missing_docs)]

pub mod baselines;
pub mod dualgf;
pub mod dualgf_plus;
pub mod error;
pub mod field;
pub mod metrics;
pub mod networks;
pub mod policies;
pub mod rollout;
pub mod targf_orca;

pub use dualgf::{DualGfConfig, DualGfState, LambdaRule, Settle, StepNorm};
pub use dualgf_plus::{Barrier, DualGfPlusConfig, DualGfPlusState, Escape};
pub use error::PlanError;
pub use field::{FieldPair, FnFields};
pub use rollout::{
    DualGf, DualGfPlus, EnvPolicy, FieldPlanner, RolloutRecord, StepTimes, run_dualgf,
    run_dualgf_plus, run_field_planner, run_policies,
};
pub use targf_orca::run_targf_orca;

//! Evaluation metrics of the DualGF paper.
//!
//! - [`episodes`]: TRS, SR, TR and ACN of Navigation and Tracking (§5.2, App. D.10).

pub mod episodes;

pub use episodes::{EpisodeMetrics, Summary};

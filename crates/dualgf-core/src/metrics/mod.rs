//! Evaluation metrics of the DualGF paper.
//!
//! - [`episodes`]: TRS, SR, TR and ACN of Navigation and Tracking (§5.2, App. D.10);
//! - [`balls`]: Ball Rearrangement's pseudo-likelihoods (App. B.1), coverage score
//!   (App. B.2) and relaxed success rate (App. D.5), as pure functions on position slices.

pub mod balls;
pub mod episodes;

pub use balls::{
    chamfer_l1, circling_clustering_likelihood, circling_likelihood, clustering_likelihood,
    clustering_log_likelihood, coverage_score, state_distance, success_from_collisions,
    task_coverage, task_likelihoods,
};
pub use episodes::{EpisodeMetrics, Summary};

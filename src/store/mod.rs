//! The results store (being written by the store/pool work).
//!
//! Interface fixed for the other modules (fit/report read through it):
//! - [`ResultRow`]: one stored result with its parameters and provenance;
//! - `Store::open(path).await`, `Store::results(campaign).await`,
//!   `Store::save_fit(campaign, name, json, row_keys).await` (see the store work).

use serde::{Deserialize, Serialize};

/// One stored result of one point: what the fits read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Campaign name.
    pub campaign: String,
    /// The point's canonical key (hex hash of its parameters, replica and model version).
    pub point_key: String,
    /// Replica number of the point.
    pub replica: u32,
    /// Full parameters the simulation ran with (seed included).
    pub params: sim_core::Params,
    /// What the simulation reported (outcome, observables with standard errors).
    pub result: sim_core::RunResult,
    /// Git revision of the binary that produced it.
    pub git_revision: String,
    /// Wall-clock seconds the point took (all attempts).
    pub wall_seconds: f64,
}

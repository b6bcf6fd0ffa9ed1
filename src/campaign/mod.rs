//! Campaign files: a TOML description of a set of simulations, checked key by
//! key and expanded into [`Point`]s, each with a canonical key and a seed.
//!
//! This module is pure: it reads the file it is given and writes nothing.
//!
//! # Format (version 1)
//!
//! ```toml
//! version = 1                 # required: the format version
//! name = "paper"              # required: letters, digits, `_ - . +`
//! description = "Chèvremont et al. 2019, Figs. 1 and 4–9"   # optional, free text
//!
//! # Execution settings (optional)
//! max_attempts = 3            # runs killed by infrastructure are retried up to this many times (default 3)
//! checkpoint_minutes = 5      # wall-clock minutes between checkpoints (default 5)
//! replicas = 1                # seeds per point, numbered 0, 1, … (default 1; a block may override)
//! warm_start = false          # true: start each point from its neighbour's final state on the iv axis
//!                             # (next lower I_v; "from_higher_iv" the other way); a block may override
//!
//! [cluster]                   # optional: Slurm executor and shared checkpoints (flags override)
//! checkpoint_dir = "/shared/ckpt"   # every host must reach it
//! partition = "compute"
//! time_minutes = 120          # sbatch --time of one array task
//! cpus_per_task = 4           # points run at once in one task
//! max_concurrent = 20         # the % throttle of --array
//! pack_minutes = 100          # points packed into one task up to this budget
//!
//! # Simulation parameters for every point: any key of `sim_core::Params`
//! # except `seed` (seeds derive from the point key and the replica).
//! [base]
//! n = 5000
//! lx = 30
//! lz = 30
//! target_rel_err = 0.02
//! max_strain = 30
//!
//! # One or more blocks. Each has a name, optional overrides of simulation
//! # parameters (plain `key = value` lines right after `[[block]]`) and its axes.
//! [[block]]
//! name = "main"
//! max_strain = 50             # override for this block only
//! [block.grid]                # full product, first axis outermost
//! iv = { logspace = [-4, 1, 11] }             # 10^-4 … 10^1 in 11 values
//! mu_m = [0.0, 0.1, 0.2, 0.3, 0.36, 0.4, 0.5, 0.57, 0.8, 1.0]
//!
//! [[block]]
//! name = "stiffness"
//! mu_m = 0.4
//! [block.grid]
//! phi = [0.45, 0.52, 0.56]
//! e_over_eta_gd = { logspace = [4, 8, 5] }
//!
//! [[block]]
//! name = "paired"
//! replicas = 3                # three seeds of each point of this block
//! [block.zip]                 # zipped lists: equal lengths, taken element by element
//! iv = [1e-3, 1e-2, 1e-1]
//! max_strain = [60, 40, 20]
//! [block.grid]                # may be combined with zip and points: product of all
//! mu_m = [0.0, 0.4]
//!
//! [[block]]
//! name = "extra"
//! points = [                  # explicit points
//!     { iv = 1e-3, mu_m = 0.25 },
//!     { phi = 0.5, mu_m = 0.25, roughness = 0.01 },
//! ]
//! ```
//!
//! ## Axes
//! An axis is a simulation parameter with a number (one value), a list
//! `[a, b, …]`, `{ logspace = [from_exponent, to_exponent, count] }` (10^from …
//! 10^to, `count` values evenly spaced in the exponent) or `{ linspace = [from,
//! to, count] }`. Generated values are rounded to 12 significant digits so that
//! they read as written and do not depend on the platform's `powf`; for integer
//! parameters (`n`) they are rounded to integers.
//!
//! A parameter that takes text, `boundary` (`"plates"`, the default, or
//! `"lees_edwards"`, imposed volume or pressure) or `neighbours` (`"cutoff"`, the
//! default, or `"delaunay"`), is an override in `[base]` or a block, never an
//! axis: one block per value. `boundary = "plates"` and `neighbours = "cutoff"`
//! are the defaults spelt out and give the same point keys as leaving them out.
//!
//! A block's points are the product of its factors in the order they are
//! written: every `grid` axis is one factor, the `zip` table is one factor (its
//! lists taken element by element), the `points` list is one factor. A block
//! without any is a single point. Replicas are the outermost loop of a block,
//! so replica 0 of every point comes first. Blocks follow in file order.
//!
//! ## Warm starts
//! With `warm_start` (imposed pressure only; an imposed-volume point in such a
//! block is an error), the points of a block with the same replica and the same
//! parameters apart from `iv` and the stopping rules (`max_strain`,
//! `min_average_strain`, `target_rel_err`, `transient_window`, `transient_tol`)
//! form a chain ordered by `iv`; each point's [`Point::warm_from`] is its
//! neighbour on the chosen side, fixed here so that a file always gives the
//! same chains. The option does not enter the point key.
//!
//! ## Precedence
//! `sim_core::Params::default()` < `[base]` < block overrides < axis values. A
//! key cannot be unset: `iv`, `phi` and `e_over_pp` (which are absent by
//! default) belong in the blocks that use them. Every point needs exactly one
//! of `iv` (imposed pressure) and `phi` (imposed volume).
//!
//! ## Checks
//! Every key is checked: unknown keys, wrong types, values out of range (each
//! expanded point goes through [`sim_core::Params::validate`]), empty axes and
//! tables, zip lists of unequal length, an axis given twice in a block, both or
//! neither of `iv` and `phi`, duplicate points (identical canonical parameters
//! and replica, anywhere in the campaign). Each error names the file, the line
//! and column of the offending key, the key, its value and what is allowed:
//!
//! ```text
//! campaigns/x.toml:12:1: key `mu_m` = -1: must be in [0, 10] (block `main`, point iv = 0.01, mu_m = -1)
//! ```
//!
//! ## Identity
//! A point's [`Point::key`] is the hex SHA-256 of [`canonical_text`] of its
//! parameters, its replica and `sim_core::MODEL_VERSION` (see [`point_key`]);
//! its seed is derived from that key ([`seed_from_key`]). Keys do not depend on
//! key order, number spelling, `threads`, or the block a point is in.

// A `CampaignError` carries the whole message (file, key, value, rule, context):
// it is built at most once per load and reported to the user, so its size does
// not matter and boxing it would only make it harder to match on.
#![allow(clippy::result_large_err)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod error;
pub mod estimate;
mod expand;
mod key;
mod raw;

pub use error::CampaignError;
pub use key::{canonical_text, point_key, seed_from_key, NOT_IN_KEY};

/// The campaign format version this code reads.
pub const FORMAT_VERSION: u32 = 1;

/// A campaign file, checked and expanded.
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    pub name: String,
    /// The file it was read from (as given).
    pub path: PathBuf,
    /// Format version (always [`FORMAT_VERSION`] once loaded).
    pub version: u32,
    pub settings: Settings,
    /// Every run, in file order, then replica, then axis product order.
    pub points: Vec<Point>,
}

/// Campaign-level execution settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Attempts per point before an infrastructure failure is final. Default 3.
    pub max_attempts: u32,
    /// Wall-clock minutes between checkpoints of a running point. Default 5.
    pub checkpoint_minutes: f64,
    /// The optional `[cluster]` table (Slurm executor, shared checkpoints).
    pub cluster: Cluster,
}

impl Default for Settings {
    fn default() -> Self {
        Settings { max_attempts: 3, checkpoint_minutes: 5.0, cluster: Cluster::default() }
    }
}

/// `[cluster]`: where and how points run beyond one machine. Every key is
/// optional and overridden by the matching `sweep launch` flag.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cluster {
    /// Directory of the checkpoints, shared by every host (relative paths are
    /// relative to the campaign file).
    pub checkpoint_dir: Option<PathBuf>,
    /// Slurm partition (`sbatch --partition`).
    pub partition: Option<String>,
    /// Time limit of one array task in minutes (`sbatch --time`).
    pub time_minutes: Option<f64>,
    /// CPUs per array task (`--cpus-per-task`); the task runs that many points at once.
    pub cpus_per_task: Option<u32>,
    /// Array tasks running at once (the `%` throttle of `--array`).
    pub max_concurrent: Option<u32>,
    /// Minutes of points packed into one task (default: 90 % of `time_minutes`).
    pub pack_minutes: Option<f64>,
}

/// One simulation of a campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Hex SHA-256 identity ([`point_key`] of `params` and `replica`).
    pub key: String,
    /// Replica number, from 0.
    pub replica: u32,
    /// Name of the block it comes from.
    pub block: String,
    /// Full parameters, `seed` filled in from the key.
    pub params: sim_core::Params,
    /// The axis values that define this point within its block, for display.
    pub coords: BTreeMap<String, f64>,
    /// With `warm_start`: the key of the point whose final state this one starts
    /// from (fixed at expansion); `None` for a cold start.
    pub warm_from: Option<String>,
}

/// Which neighbour on the `iv` axis a point of a `warm_start` block starts from.
///
/// The default (`warm_start = true`) is the next lower I_v: the servo dilates a
/// packing up to 4× faster than it compresses one (its error is clamped to
/// [−4, 1], docs/model.md §7), and a Lees–Edwards campaign (N = 300, μ_m = 0.4,
/// I_v = 1 … 0.03) measured 0.84× the cold transient strain going up in I_v
/// against 1.18× going down (docs/validation/warm_start.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WarmFrom {
    /// The next higher I_v: chains run from the most dilute point down, the
    /// servo compressing at each link.
    HigherIv,
    /// The next lower I_v (`warm_start = true`): chains run from the densest
    /// point up, the servo dilating at each link.
    #[default]
    LowerIv,
}

impl Point {
    /// Short text for displays: `main iv=0.01 mu_m=0.4 #0`.
    pub fn label(&self) -> String {
        let mut s = self.block.clone();
        for (k, v) in &self.coords {
            s.push_str(&format!(" {k}={}", key::display_f64(*v)));
        }
        s.push_str(&format!(" #{}", self.replica));
        s
    }
}

/// Reads, checks and expands the campaign file at `path`.
pub fn load(path: &Path) -> Result<Campaign, CampaignError> {
    let text = std::fs::read_to_string(path).map_err(|source| CampaignError::Io { path: path.to_owned(), source })?;
    parse(&text, path)
}

/// Checks and expands campaign text; `path` is only used in messages and in
/// [`Campaign::path`].
pub fn parse(text: &str, path: &Path) -> Result<Campaign, CampaignError> {
    let mut c = expand::Reader::new(text, path).read()?;
    c.path = path.to_owned();
    Ok(c)
}

/// Checks the text of a TOML job file of `sweep run` like a campaign's
/// `[base]`: errors name the file, line, column and key, with "did you mean".
pub fn check_job(text: &str, path: &Path) -> Result<(), CampaignError> {
    expand::Reader::new(text, path).check_job()
}

/// A `Params::validate` error of a TOML job file, at the line of its key.
pub fn job_error(text: &str, path: &Path, e: sim_core::ParamError) -> CampaignError {
    expand::Reader::new(text, path).job_error(e)
}

#[cfg(test)]
mod tests;

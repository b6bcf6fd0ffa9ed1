//! The job file of `sweep run` (its command line: [`crate::cli::run`]).
//!
//! A job file is TOML (or JSON when its name ends in `.json`) whose keys are
//! those of `sim_core::Params` (see `sim-core/src/params.rs`), e.g.
//! `boundary = "lees_edwards"` for the fully periodic cell; `--set key=value` overrides them. A `[raw]` table
//! of SI values (`viscosity`, `shear_rate`, `density`, `radius`,
//! `youngs_modulus`, optional `pressure`) may replace the dimensionless groups
//! `iv`, `stokes`, `e_over_eta_gd` (`sim_core::RawInputs`).

use crate::campaign::CampaignError;
use sim_core::Params;
use std::path::Path;

/// Why a job file could not be read into parameters, or a result not written.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The file cannot be read.
    #[error("cannot read job file {path}")]
    Read { path: String, source: std::io::Error },
    /// A file cannot be written.
    #[error("cannot write {path}")]
    Write { path: String, source: std::io::Error },
    /// A TOML job with its position (file:line:column, key, allowed range).
    #[error(transparent)]
    Campaign(#[from] CampaignError),
    /// Anything else, with the file or the option named.
    #[error("{0}")]
    Invalid(String),
}

type Result<T> = std::result::Result<T, JobError>;

fn invalid(path: &Path, e: impl std::fmt::Display) -> JobError {
    JobError::Invalid(format!("{}: {}", path.display(), e))
}

/// Reads a job file (TOML, or JSON when named `*.json`) and the `--set`
/// overrides into validated `Params`. Errors name the file and the key.
pub fn load_job(path: &Path, set: &[String]) -> Result<Params> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| JobError::Read { path: path.display().to_string(), source })?;
    let raw_err = |e: &dyn std::fmt::Display| invalid(path, format!("table `raw`: {e}"));
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let (mut v, raw) = if is_json {
        let mut v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| invalid(path, e))?;
        let Some(obj) = v.as_object_mut() else {
            return Err(invalid(path, "a JSON job file must be an object of parameters"));
        };
        let raw = match obj.remove("raw") {
            Some(r) => Some(serde_json::from_value::<sim_core::RawInputs>(r).map_err(|e| raw_err(&e))?),
            None => None,
        };
        (v, raw)
    } else {
        crate::campaign::check_job(&text, path)?;
        let mut table: toml::Table =
            text.parse().map_err(|e: toml::de::Error| invalid(path, e))?;
        let raw = match table.remove("raw") {
            Some(r) => Some(r.try_into::<sim_core::RawInputs>().map_err(|e| raw_err(&e))?),
            None => None,
        };
        (serde_json::to_value(table).map_err(|e| invalid(path, e))?, raw)
    };
    for s in set {
        let (k, val) =
            s.split_once('=').ok_or_else(|| JobError::Invalid(format!("--set {s}: expected KEY=VALUE")))?;
        let parsed: toml::Value = format!("x = {val}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("x").cloned())
            .unwrap_or_else(|| toml::Value::String(val.to_string()));
        if let toml::Value::Float(x) = parsed {
            if !x.is_finite() {
                return Err(JobError::Invalid(format!(
                    "--set {}: {} is not allowed: give a finite number",
                    crate::text::shorten(s),
                    if x.is_nan() { "NaN".into() } else { x.to_string() }
                )));
            }
        }
        v[k.trim()] = serde_json::to_value(parsed).map_err(|e| JobError::Invalid(format!("--set {s}: {e}")))?;
    }
    let mut p: Params = serde_json::from_value(v).map_err(|e| invalid(path, e))?;
    if let Some(raw) = raw {
        raw.apply(&mut p).map_err(|e| invalid(path, e))?;
    }
    if let Err(e) = p.validate() {
        if !is_json {
            return Err(crate::campaign::job_error(&text, path, e).into());
        }
        return Err(invalid(path, e));
    }
    Ok(p)
}

/// Writes `bytes` to `path` atomically (the worker's writer: temporary file,
/// fsync, rename, fsync of the directory), naming the file on error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::pool::worker::write_atomic(path, bytes)
        .map_err(|source| JobError::Write { path: path.display().to_string(), source })
}

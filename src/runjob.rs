//! The job file of `sweep run` (its command line: [`crate::cli::run`]).
//!
//! A job file is TOML (or JSON when its name ends in `.json`) whose keys are
//! those of `sim_core::Params` (see `sim-core/src/params.rs`), e.g.
//! `boundary = "lees_edwards"` for the fully periodic cell; `--set key=value` overrides them. A `[raw]` table
//! of SI values (`viscosity`, `shear_rate`, `density`, `radius`,
//! `youngs_modulus`, optional `pressure`) may replace the dimensionless groups
//! `iv`, `stokes`, `e_over_eta_gd` (`sim_core::RawInputs`).

use anyhow::{bail, Context, Result};
use sim_core::Params;
use std::path::Path;

/// Reads a job file (TOML, or JSON when named `*.json`) and the `--set`
/// overrides into validated `Params`. Errors name the file and the key.
pub fn load_job(path: &Path, set: &[String]) -> Result<Params> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read job file {}", path.display()))?;
    let raw_err = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: table `raw`: {}", path.display(), e);
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let (mut v, raw) = if is_json {
        let mut v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?;
        let Some(obj) = v.as_object_mut() else {
            bail!("{}: a JSON job file must be an object of parameters", path.display());
        };
        let raw = match obj.remove("raw") {
            Some(r) => Some(serde_json::from_value::<sim_core::RawInputs>(r).map_err(|e| raw_err(&e))?),
            None => None,
        };
        (v, raw)
    } else {
        crate::campaign::check_job(&text, path)?;
        let mut table: toml::Table =
            text.parse().map_err(|e: toml::de::Error| anyhow::anyhow!("{}: {}", path.display(), e))?;
        let raw = match table.remove("raw") {
            Some(r) => Some(r.try_into::<sim_core::RawInputs>().map_err(|e| raw_err(&e))?),
            None => None,
        };
        (serde_json::to_value(table)?, raw)
    };
    for s in set {
        let (k, val) = s.split_once('=').with_context(|| format!("--set {s}: expected KEY=VALUE"))?;
        let parsed: toml::Value = format!("x = {val}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("x").cloned())
            .unwrap_or_else(|| toml::Value::String(val.to_string()));
        if let toml::Value::Float(x) = parsed {
            if !x.is_finite() {
                bail!(
                    "--set {}: {} is not allowed: give a finite number",
                    crate::text::shorten(s),
                    if x.is_nan() { "NaN".into() } else { x.to_string() }
                );
            }
        }
        v[k.trim()] = serde_json::to_value(parsed)?;
    }
    let mut p: Params = serde_json::from_value(v).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?;
    if let Some(raw) = raw {
        raw.apply(&mut p).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?;
    }
    if let Err(e) = p.validate() {
        if !is_json {
            return Err(crate::campaign::job_error(&text, path, e).into());
        }
        return Err(anyhow::anyhow!("{}: {}", path.display(), e));
    }
    Ok(p)
}

/// Writes `bytes` to `path` atomically (the worker's writer: temporary file,
/// fsync, rename, fsync of the directory), naming the file on error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::pool::worker::write_atomic(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

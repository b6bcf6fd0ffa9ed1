//! The job file of `sweep run` (its command line: [`crate::cli::run`]).
//!
//! A job file is TOML (or JSON when its name ends in `.json`) whose keys are
//! those of `sim_core::Params` (see `sim-core/src/params.rs`), e.g.
//! `boundary = "lees_edwards"` for the fully periodic cell; `--set key=value` overrides them. A `[raw]` table
//! of SI values (`viscosity`, `shear_rate`, `density`, `radius`,
//! `youngs_modulus`, optional `pressure`) may replace the dimensionless groups
//! `iv`, `stokes`, `e_over_eta_gd` (`sim_core::RawInputs`).

use sim_core::Params;
use std::path::{Path, PathBuf};

/// Why a job file or a `--set` was refused; messages name the file or the `--set`, the key and
/// the allowed values.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error("cannot read job file {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    /// The file does not parse, or a value does not fit its key (`{file}: {why}`).
    #[error("{}: {why}", path.display())]
    Invalid { path: PathBuf, why: String },
    #[error("{}: table `raw`: {why}", path.display())]
    Raw { path: PathBuf, why: String },
    /// A TOML job file's error at its line and column (boxed: it is large).
    #[error(transparent)]
    Campaign(Box<crate::campaign::CampaignError>),
    /// One `--set ARG` refused (`--set {arg}: {why}`).
    #[error("--set {arg}: {why}")]
    Set { arg: String, why: String },
    #[error("cannot write {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
}

impl From<crate::campaign::CampaignError> for JobError {
    fn from(e: crate::campaign::CampaignError) -> JobError {
        JobError::Campaign(Box::new(e))
    }
}

fn set_err(arg: impl Into<String>, why: impl Into<String>) -> JobError {
    JobError::Set { arg: arg.into(), why: why.into() }
}

/// Reads a job file (TOML, or JSON when named `*.json`) and the `--set`
/// overrides into validated `Params`. Errors name the file and the key.
pub fn load_job(path: &Path, set: &[String]) -> Result<Params, JobError> {
    let text = std::fs::read_to_string(path).map_err(|source| JobError::Read { path: path.to_path_buf(), source })?;
    let raw_err = |e: &dyn std::fmt::Display| JobError::Raw { path: path.to_path_buf(), why: e.to_string() };
    let invalid = |e: &dyn std::fmt::Display| JobError::Invalid { path: path.to_path_buf(), why: e.to_string() };
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let (mut v, raw) = if is_json {
        let mut v: serde_json::Value = serde_json::from_str::<NoDuplicates>(&text).map_err(|e| invalid(&e))?.0;
        let Some(obj) = v.as_object_mut() else {
            return Err(invalid(&"a JSON job file must be an object of parameters"));
        };
        let raw = match obj.remove("raw") {
            Some(r) => Some(serde_json::from_value::<sim_core::RawInputs>(r).map_err(|e| raw_err(&e))?),
            None => None,
        };
        (v, raw)
    } else {
        crate::campaign::check_job(&text, path)?;
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| invalid(&e))?;
        let raw = match table.remove("raw") {
            Some(r) => Some(r.try_into::<sim_core::RawInputs>().map_err(|e| raw_err(&e))?),
            None => None,
        };
        (serde_json::to_value(table).map_err(|e| invalid(&e))?, raw)
    };
    let mut set_keys: Vec<String> = Vec::new();
    for s in set {
        let (k, val) = parse_set(s)?;
        v[k.as_str()] = val;
        set_keys.push(k);
    }
    let mut p: Params = serde_json::from_value(v).map_err(|e| invalid(&e))?;
    if let Some(raw) = raw {
        raw.apply(&mut p).map_err(|e| invalid(&e))?;
    }
    if let Err(e) = p.validate() {
        if set_keys.contains(&e.key) {
            return Err(set_err(&e.key, format!("{} = {} is not allowed: {}", e.key, e.value, e.allowed)));
        }
        if !is_json {
            return Err(crate::campaign::job_error(&text, path, e).into());
        }
        return Err(invalid(&e));
    }
    Ok(p)
}

/// One `--set KEY=VALUE`: the key and its value (TOML syntax; a bare word is a
/// string). Errors name the key and never the job file: one key per `--set`
/// (a line break is refused, not read as a second key), `seed` is refused as
/// in a job file, and the value must fit the key's type.
fn parse_set(s: &str) -> Result<(String, serde_json::Value), JobError> {
    let shown = crate::text::shorten(s);
    if s.contains(['\n', '\r']) {
        return Err(set_err(shown, "one KEY=VALUE per --set (this one holds a line break): repeat --set for each key"));
    }
    let (k, val) = s.split_once('=').ok_or_else(|| set_err(shown.clone(), "expected KEY=VALUE"))?;
    let k = k.trim();
    match k {
        "" => return Err(set_err(shown, "expected KEY=VALUE (the key is empty)")),
        "seed" => {
            return Err(set_err(
                "seed",
                "not allowed: seeds derive from each point's key and replica (in a campaign; `sweep run` \
                 uses the default seed)",
            ))
        }
        "raw" => return Err(set_err("raw", "the `[raw]` table of SI inputs belongs in the job file")),
        _ => {}
    }
    let parsed: toml::Value = format!("x = {val}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("x").cloned())
        .unwrap_or_else(|| toml::Value::String(val.trim().to_string()));
    if let toml::Value::Float(x) = parsed {
        if !x.is_finite() {
            let x = if x.is_nan() { "NaN".into() } else { x.to_string() };
            return Err(set_err(shown, format!("{x} is not allowed: give a finite number")));
        }
    }
    let value = serde_json::to_value(parsed).map_err(|e| set_err(shown, e.to_string()))?;
    // The key alone, over the defaults: an unknown key or a value of the wrong type names the key.
    if let Err(e) = serde_json::from_value::<Params>(serde_json::json!({ k: value.clone() })) {
        return Err(set_err(k, e.to_string()));
    }
    Ok((k.to_string(), value))
}

/// A JSON value whose objects have no key twice (serde_json keeps the last silently).
struct NoDuplicates(serde_json::Value);

impl<'de> serde::Deserialize<'de> for NoDuplicates {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = NoDuplicates;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON value")
            }
            fn visit_bool<E>(self, b: bool) -> Result<NoDuplicates, E> {
                Ok(NoDuplicates(b.into()))
            }
            fn visit_i64<E>(self, x: i64) -> Result<NoDuplicates, E> {
                Ok(NoDuplicates(x.into()))
            }
            fn visit_u64<E>(self, x: u64) -> Result<NoDuplicates, E> {
                Ok(NoDuplicates(x.into()))
            }
            fn visit_f64<E>(self, x: f64) -> Result<NoDuplicates, E> {
                Ok(NoDuplicates(serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, Into::into)))
            }
            fn visit_str<E>(self, s: &str) -> Result<NoDuplicates, E> {
                Ok(NoDuplicates(s.into()))
            }
            fn visit_unit<E>(self) -> Result<NoDuplicates, E> {
                Ok(NoDuplicates(serde_json::Value::Null))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<NoDuplicates, A::Error> {
                let mut out = Vec::new();
                while let Some(NoDuplicates(x)) = a.next_element()? {
                    out.push(x);
                }
                Ok(NoDuplicates(out.into()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<NoDuplicates, A::Error> {
                let mut out = serde_json::Map::new();
                while let Some((k, NoDuplicates(x))) = a.next_entry::<String, NoDuplicates>()? {
                    if out.contains_key(&k) {
                        return Err(serde::de::Error::custom(format!("the key `{k}` appears twice")));
                    }
                    out.insert(k, x);
                }
                Ok(NoDuplicates(out.into()))
            }
        }
        d.deserialize_any(V)
    }
}

/// Writes `bytes` to `path` atomically (the worker's writer: temporary file,
/// fsync, rename, fsync of the directory), naming the file on error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), JobError> {
    crate::pool::worker::write_atomic(path, bytes)
        .map_err(|source| JobError::Write { path: path.to_path_buf(), source })
}

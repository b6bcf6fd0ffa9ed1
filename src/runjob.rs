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
            serde_json::from_str::<NoDuplicates>(&text).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?.0;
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
    let mut set_keys: Vec<String> = Vec::new();
    for s in set {
        let (k, val) = parse_set(s)?;
        v[k.as_str()] = val;
        set_keys.push(k);
    }
    let mut p: Params = serde_json::from_value(v).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?;
    if let Some(raw) = raw {
        raw.apply(&mut p).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?;
    }
    if let Err(e) = p.validate() {
        if set_keys.contains(&e.key) {
            bail!("--set {}: {} = {} is not allowed: {}", e.key, e.key, e.value, e.allowed);
        }
        if !is_json {
            return Err(crate::campaign::job_error(&text, path, e).into());
        }
        return Err(anyhow::anyhow!("{}: {}", path.display(), e));
    }
    Ok(p)
}

/// One `--set KEY=VALUE`: the key and its value (TOML syntax; a bare word is a
/// string). Errors name the key and never the job file: one key per `--set`
/// (a line break is refused, not read as a second key), `seed` is refused as
/// in a job file, and the value must fit the key's type.
fn parse_set(s: &str) -> Result<(String, serde_json::Value)> {
    let shown = crate::text::shorten(s);
    if s.contains(['\n', '\r']) {
        bail!("--set {shown}: one KEY=VALUE per --set (this one holds a line break): repeat --set for each key");
    }
    let (k, val) = s.split_once('=').with_context(|| format!("--set {shown}: expected KEY=VALUE"))?;
    let k = k.trim();
    match k {
        "" => bail!("--set {shown}: expected KEY=VALUE (the key is empty)"),
        "seed" => bail!(
            "--set seed: not allowed: seeds derive from each point's key and replica (in a campaign; `sweep run` \
             uses the default seed)"
        ),
        "raw" => bail!("--set raw: the `[raw]` table of SI inputs belongs in the job file"),
        _ => {}
    }
    let parsed: toml::Value = format!("x = {val}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("x").cloned())
        .unwrap_or_else(|| toml::Value::String(val.trim().to_string()));
    if let toml::Value::Float(x) = parsed {
        if !x.is_finite() {
            bail!(
                "--set {shown}: {} is not allowed: give a finite number",
                if x.is_nan() { "NaN".into() } else { x.to_string() }
            );
        }
    }
    let value = serde_json::to_value(parsed)?;
    // The key alone, over the defaults: an unknown key or a value of the wrong type names the key.
    if let Err(e) = serde_json::from_value::<Params>(serde_json::json!({ k: value.clone() })) {
        bail!("--set {k}: {e}");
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
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::pool::worker::write_atomic(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

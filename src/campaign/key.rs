//! Canonical parameter text, point keys and seeds (house style point 8).
//!
//! A point's identity must not depend on the order keys were written, on how a
//! float was spelled (`1e-2` or `0.01`), on the thread count, on the platform or
//! on the Rust version. So the key is the SHA-256 of a text built from fixed rules:
//!
//! ```text
//! <canonical_text(params)>replica=<replica>\nmodel_version=<sim_core::MODEL_VERSION>\n
//! ```
//!
//! where `canonical_text` is one `name=value` line per [`sim_core::Params`] field,
//! sorted by name, without `seed` and `threads` (they do not define the physics),
//! without fields that are `None`; integers are written as integers, floats as
//! Rust's shortest round-trip form `{:?}` (`0.01`, `30.0`, `1e-7`, `1000000.0`)
//! after turning `-0.0` into `0.0`. The field list comes from `Params`'s serde
//! form, so a new field enters every key (and changes every key — which is right:
//! the model changed).

use sha2::{Digest, Sha256};
use sim_core::Params;

/// Fields of [`Params`] that do not enter a point's identity.
pub const NOT_IN_KEY: [&str; 2] = ["seed", "threads"];

/// The one text form of a float used in keys: shortest round trip, `-0.0` → `0.0`.
pub(crate) fn canonical_f64(x: f64) -> String {
    let x = if x == 0.0 { 0.0 } else { x };
    format!("{x:?}")
}

/// Float text for messages and coordinates: like [`canonical_f64`] but `30`
/// rather than `30.0`.
pub(crate) fn display_f64(x: f64) -> String {
    let s = canonical_f64(x);
    match s.strip_suffix(".0") {
        Some(t) => t.to_owned(),
        None => s,
    }
}

/// The canonical text of the physics parameters of `params`: sorted
/// `name=value` lines, each ending in `\n`; `seed`, `threads` and `None` fields omitted.
pub fn canonical_text(params: &Params) -> String {
    let value = serde_json::to_value(params).expect("Params serializes to a JSON object");
    let serde_json::Value::Object(map) = value else { unreachable!("Params serializes to a JSON object") };
    let mut fields: Vec<(String, String)> = map
        .into_iter()
        .filter(|(k, _)| !NOT_IN_KEY.contains(&k.as_str()))
        .filter_map(|(k, v)| {
            let text = match v {
                serde_json::Value::Null => return None,
                serde_json::Value::Number(n) => {
                    if let Some(u) = n.as_u64() {
                        u.to_string()
                    } else if let Some(i) = n.as_i64() {
                        i.to_string()
                    } else {
                        canonical_f64(n.as_f64().expect("a JSON number is an f64"))
                    }
                }
                serde_json::Value::Bool(b) => b.to_string(),
                serde_json::Value::String(s) => format!("{s:?}"),
                // Params is flat; a nested value would need its own rule.
                other => panic!("Params field `{k}` is not a scalar: {other}"),
            };
            Some((k, text))
        })
        .collect();
    fields.sort();
    let mut out = String::new();
    for (k, v) in fields {
        out.push_str(&k);
        out.push('=');
        out.push_str(&v);
        out.push('\n');
    }
    out
}

/// The identity of one run: hex SHA-256 of the canonical parameters, the
/// replica number and [`sim_core::MODEL_VERSION`].
pub fn point_key(params: &Params, replica: u32) -> String {
    key_of(&canonical_text(params), replica, sim_core::MODEL_VERSION)
}

fn key_of(canonical: &str, replica: u32, model_version: &str) -> String {
    let text = format!("{canonical}replica={replica}\nmodel_version={model_version}\n");
    hex(&Sha256::digest(text.as_bytes()))
}

/// The seed of a run: the first 8 bytes (big-endian) of SHA-256("seed:" + key).
/// The key already contains the replica, so replicas get distinct seeds.
pub fn seed_from_key(key: &str) -> u64 {
    let digest = Sha256::digest(format!("seed:{key}").as_bytes());
    let mut bytes = [0u8; 8];
    bytes.copy_from_slice(&digest[..8]);
    u64::from_be_bytes(bytes)
}

fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    bytes.iter().fold(String::with_capacity(2 * bytes.len()), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Params {
        Params { iv: Some(1e-2), ..Params::default() }
    }

    /// Every field given explicitly (through serde, so that a new `Params`
    /// field shows up as a failing golden string rather than a compile error),
    /// so that changes of the defaults do not move the golden text.
    fn golden_params() -> Params {
        serde_json::from_value(serde_json::json!({
            "n": 5000, "lx": 30.0, "lz": 30.0, "polydispersity": 0.05,
            "iv": 0.01, "mu_m": 0.4, "roughness": 0.02, "e_over_eta_gd": 1e6,
            "ks_over_kn": 0.3, "keps": 1.0, "stokes": 1e-2, "lub_cutoff": 1.0,
            "theta": 1.0, "dt_safety": 0.3, "skin": 0.3, "servo_gain": 0.02,
            "servo_integral": 0.002, "servo_filter_strain": 0.05, "bulk_margin": 3.0,
            "target_rel_err": 0.02, "transient_window": 1.0, "transient_tol": 0.01,
            "min_average_strain": 5.0, "max_strain": 30.0, "sample_strain": 0.01,
            "seed": 1, "threads": 1
        }))
        .expect("the golden parameters are valid Params")
    }

    /// Golden: the canonical text of fixed parameters. If this fails, either
    /// `Params` gained or lost a field (then every key changes: update the golden
    /// string and key knowingly), or the text rules broke (a bug: stored results
    /// would no longer be found).
    #[test]
    fn canonical_text_is_stable() {
        let golden = "\
bulk_margin=3.0
dt_safety=0.3
e_over_eta_gd=1000000.0
iv=0.01
keps=1.0
ks_over_kn=0.3
lub_cutoff=1.0
lx=30.0
lz=30.0
max_strain=30.0
min_average_strain=5.0
mu_m=0.4
n=5000
polydispersity=0.05
roughness=0.02
sample_strain=0.01
servo_filter_strain=0.05
servo_gain=0.02
servo_integral=0.002
skin=0.3
stokes=0.01
target_rel_err=0.02
theta=1.0
transient_tol=0.01
transient_window=1.0
";
        assert_eq!(canonical_text(&golden_params()), golden);
    }

    /// Golden: the key of that point, replica 0, under model version "1".
    #[test]
    fn point_key_is_stable() {
        let text = canonical_text(&golden_params());
        assert_eq!(key_of(&text, 0, "1"), GOLDEN_KEY);
        assert_eq!(seed_from_key(GOLDEN_KEY), GOLDEN_SEED);
        assert_eq!(point_key(&golden_params(), 0), key_of(&text, 0, sim_core::MODEL_VERSION));
        assert_ne!(key_of(&text, 0, "2"), GOLDEN_KEY);
    }
    // Computed independently: `sha256(golden text + "replica=0\nmodel_version=1\n")`
    // and the first 8 bytes, big-endian, of `sha256("seed:" + key)` (Python hashlib).
    const GOLDEN_KEY: &str = "2147f11f8dd499bcab5f26fff42b659176d33f83f374095fd082bfa8ba1f2dfe";
    const GOLDEN_SEED: u64 = 7448827113031495649;

    #[test]
    fn floats_have_one_text_form() {
        assert_eq!(canonical_f64(-0.0), "0.0");
        assert_eq!(canonical_f64(1e-2), "0.01");
        assert_eq!(canonical_f64(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(canonical_f64(1e-7), "1e-7");
        assert_eq!(canonical_f64(1e20), "1e20");
        assert_eq!(display_f64(30.0), "30");
        let a = Params { mu_m: 0.0, ..base() };
        let b = Params { mu_m: -0.0, ..base() };
        assert_eq!(point_key(&a, 0), point_key(&b, 0));
    }

    #[test]
    fn key_ignores_seed_and_threads() {
        let k = point_key(&base(), 0);
        assert_eq!(point_key(&Params { threads: 2, ..base() }, 0), k);
        assert_eq!(point_key(&Params { seed: 99, ..base() }, 0), k);
        assert!(!canonical_text(&base()).contains("seed"));
        assert!(!canonical_text(&base()).contains("threads"));
    }

    #[test]
    fn key_changes_with_every_physics_parameter() {
        let p = base();
        let k = point_key(&p, 0);
        let mut variants = vec![
            Params { n: 4999, ..p.clone() },
            Params { iv: None, phi: Some(0.5), ..p.clone() },
            Params { e_over_pp: Some(1e4), ..p.clone() },
        ];
        // Every float field, nudged by one ulp, must change the key.
        let json = serde_json::to_value(&p).unwrap();
        for (name, v) in json.as_object().unwrap() {
            if NOT_IN_KEY.contains(&name.as_str()) {
                continue;
            }
            if let Some(x) = v.as_f64().filter(|_| v.is_f64()) {
                let mut j = json.clone();
                j[name] = serde_json::json!(f64::from_bits(x.to_bits() + 1));
                variants.push(serde_json::from_value(j).unwrap());
            }
        }
        assert!(variants.len() > 20);
        for q in &variants {
            assert_ne!(point_key(q, 0), k, "{}", canonical_text(q));
        }
        assert_ne!(point_key(&p, 1), k);
    }

    #[test]
    fn seeds_differ_per_replica() {
        let p = base();
        let seeds: std::collections::BTreeSet<u64> = (0..100).map(|r| seed_from_key(&point_key(&p, r))).collect();
        assert_eq!(seeds.len(), 100);
    }
}

//! `sweep export`: the results table as CSV or JSON, with units in the header.

use crate::store::ResultRow;
use sim_core::outcome::names;
use std::collections::BTreeSet;

/// Unit of an observable, as written in the export header
/// (dimensionless groups `[1]`, stresses in `eta*gamma_dot`, lengths in `a`).
pub fn unit(name: &str) -> &'static str {
    match name {
        names::P_P | names::TAU | names::TAU_YX | names::P_WALL | names::TAU_WALL => "eta*gamma_dot",
        names::GAMMA_DOT => "gamma_dot_nominal",
        names::GAP => "a",
        names::MU
        | names::MU_C
        | names::MU_CN
        | names::MU_CT
        | names::MU_LN
        | names::MU_LS
        | names::MU_L
        | names::PHI
        | names::IV
        | names::ETA_R
        | names::INERTIAL_FRAC
        | names::LUB_SHEAR_SHARE
        | names::Z_CONTACT => "1",
        _ => "?",
    }
}

/// Column name of an observable (the measured I_v is `iv_measured`, apart from the imposed `iv`).
pub fn column(name: &str) -> String {
    if name == names::IV {
        "iv_measured".into()
    } else {
        name.to_string()
    }
}

const KNOWN: &[&str] = &[
    names::IV,
    names::PHI,
    names::MU,
    names::ETA_R,
    names::MU_C,
    names::MU_CN,
    names::MU_CT,
    names::MU_L,
    names::MU_LN,
    names::MU_LS,
    names::P_P,
    names::TAU,
    names::TAU_YX,
    names::GAMMA_DOT,
    names::INERTIAL_FRAC,
    names::P_WALL,
    names::TAU_WALL,
    names::LUB_SHEAR_SHARE,
    names::Z_CONTACT,
    names::GAP,
];

fn observable_names(rows: &[(ResultRow, String)]) -> Vec<String> {
    let present: BTreeSet<&str> =
        rows.iter().flat_map(|(r, _)| r.result.observables.keys().map(String::as_str)).collect();
    let mut out: Vec<String> = KNOWN.iter().filter(|k| present.contains(*k)).map(|k| k.to_string()).collect();
    out.extend(present.iter().filter(|k| !KNOWN.contains(k)).map(|k| k.to_string()));
    out
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// The fixed leading columns with their units.
const HEAD: &[(&str, &str)] = &[
    ("campaign", ""),
    ("point_key", ""),
    ("replica", ""),
    ("outcome", ""),
    ("reason", ""),
    ("iv", "1"),
    ("phi_imposed", "1"),
    ("mu_m", "1"),
    ("roughness", "a"),
    ("n", "1"),
    ("seed", ""),
    ("strain", "1"),
    ("transient_strain", "1"),
    ("steps", "1"),
    ("dt", "1/gamma_dot"),
    ("samples", "1"),
    ("wall_seconds", "s"),
    ("git_revision", ""),
    ("model_version", ""),
];

fn head(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// CSV text: a header with units, one line per result, `coords` and `params` as JSON in the last columns.
pub fn csv(rows: &[(ResultRow, String)]) -> String {
    let obs = observable_names(rows);
    let mut header: Vec<String> = HEAD.iter().map(|(n, u)| head(n, u)).collect();
    for o in &obs {
        header.push(head(&column(o), unit(o)));
        header.push(head(&format!("{}_sem", column(o)), unit(o)));
    }
    header.push("coords".into());
    header.push("params".into());
    let mut out = header.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(",");
    out.push('\n');
    for (r, coords) in rows {
        let p = &r.params;
        let res = &r.result;
        let mut f: Vec<String> = vec![
            r.campaign.clone(),
            r.point_key.clone(),
            r.replica.to_string(),
            res.outcome.as_str().into(),
            res.reason.clone(),
            opt(p.iv),
            opt(p.phi),
            p.mu_m.to_string(),
            p.roughness.to_string(),
            p.n.to_string(),
            p.seed.to_string(),
            res.strain.to_string(),
            opt(res.transient_strain),
            res.steps.to_string(),
            res.dt.to_string(),
            res.samples.to_string(),
            r.wall_seconds.to_string(),
            r.git_revision.clone(),
            res.model_version.clone(),
        ];
        for o in &obs {
            let e = res.observables.get(o);
            f.push(opt(e.map(|e| e.mean)));
            f.push(opt(e.map(|e| e.sem)));
        }
        f.push(coords.clone());
        f.push(serde_json::to_string(p).unwrap_or_default());
        out.push_str(&f.iter().map(|x| csv_field(x)).collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    out
}

/// JSON text: `{"units": {column: unit}, "rows": [...]}`; each row has the
/// full parameters, coordinates, outcome and `observables` {name: {mean, sem}}.
pub fn json(rows: &[(ResultRow, String)]) -> Result<String, serde_json::Error> {
    let obs = observable_names(rows);
    let mut units = serde_json::Map::new();
    for (n, u) in HEAD {
        if !u.is_empty() {
            units.insert(n.to_string(), serde_json::Value::from(*u));
        }
    }
    for o in &obs {
        units.insert(o.clone(), serde_json::Value::from(unit(o)));
    }
    let mut out_rows = Vec::with_capacity(rows.len());
    for (r, coords) in rows {
        let mut v = serde_json::to_value(r)?;
        if let serde_json::Value::Object(m) = &mut v {
            m.insert("coords".into(), serde_json::from_str(coords).unwrap_or(serde_json::Value::Null));
        }
        out_rows.push(v);
    }
    let doc = serde_json::json!({ "units": units, "rows": out_rows });
    serde_json::to_string_pretty(&doc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_in_header() {
        assert_eq!(head(&column("iv"), unit("iv")), "iv_measured [1]");
        assert_eq!(head("p_p", unit("p_p")), "p_p [eta*gamma_dot]");
        assert_eq!(head("gap", unit("gap")), "gap [a]");
        assert_eq!(csv_field("a,\"b\""), "\"a,\"\"b\"\"\"");
    }
}

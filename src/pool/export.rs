//! `sweep export`: the results table as CSV or JSON, with units in the header.

use crate::store::ResultRow;
use sim_core::outcome::names;
use std::collections::BTreeSet;

/// Unit of an observable, as written in the export header
/// (dimensionless groups `[1]`, stresses in `eta*gamma_dot`, lengths in `a`):
/// its declaration in [`sim_core::outcome::OBSERVABLES`]; `?` for a name
/// sim-core does not declare (a row from another code).
pub fn unit(name: &str) -> &'static str {
    sim_core::outcome::observable(name).map_or("?", |o| o.unit.symbol())
}

/// Column name of an observable: its own name. The convention of every export is
/// *plain name = measured, `<name>_imposed` = imposed*: `iv` and `phi` are the measured
/// I_v and φ, `iv_imposed` and `phi_imposed` the control values of the point.
pub fn column(name: &str) -> String {
    name.to_string()
}

/// Observable column names of exports written before the convention above
/// (`iv_measured` was the measured I_v, `iv` the imposed one): read back as the observable.
const LEGACY_COLUMNS: &[(&str, &str)] = &[("iv_measured", names::IV)];

fn observable_names(rows: &[(ResultRow, String)]) -> Vec<String> {
    let present: BTreeSet<&str> =
        rows.iter().flat_map(|(r, _)| r.result.observables.keys().map(String::as_str)).collect();
    // The declared ones in their order, then any others by name.
    let known = || sim_core::outcome::OBSERVABLES.iter().map(|o| o.name);
    let mut out: Vec<String> = known().filter(|k| present.contains(k)).map(|k| k.to_string()).collect();
    out.extend(present.iter().filter(|k| !known().any(|n| n == **k)).map(|k| k.to_string()));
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
    ("iv_imposed", "1"),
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
    // The point whose final state this one started from (`warm_start`); empty for a cold start.
    ("warm_from", ""),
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
            r.warm_from.clone().unwrap_or_default(),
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

/// Why a CSV export could not be read back.
#[derive(Debug, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct CsvError {
    pub line: usize,
    pub message: String,
}

/// Splits CSV text into records of fields (RFC 4180 quoting, as [`csv`] writes it).
fn csv_records(text: &str) -> Result<Vec<(usize, Vec<String>)>, CsvError> {
    let mut out = Vec::new();
    let mut rec: Vec<String> = Vec::new();
    let mut field = String::new();
    let (mut quoted, mut line, mut start_line) = (false, 1usize, 1usize);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => {
                if c == '\n' {
                    line += 1;
                }
                field.push(c);
            }
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => rec.push(std::mem::take(&mut field)),
            (false, '\r') => {}
            (false, '\n') => {
                rec.push(std::mem::take(&mut field));
                out.push((start_line, std::mem::take(&mut rec)));
                line += 1;
                start_line = line;
            }
            (false, c) => field.push(c),
        }
    }
    if quoted {
        return Err(CsvError { line: start_line, message: "unterminated quoted field".into() });
    }
    if !field.is_empty() || !rec.is_empty() {
        rec.push(field);
        out.push((start_line, rec));
    }
    Ok(out)
}

/// Reads the text of [`csv`] back into result rows (`sweep fit --rows results.csv`):
/// the parameters from the `params` column, the outcome and run facts from
/// theirs, every `<name> [unit]` / `<name>_sem [unit]` pair as an observable.
pub fn read_csv(text: &str) -> Result<Vec<ResultRow>, CsvError> {
    let recs = csv_records(text)?;
    let Some(((_, header), body)) = recs.split_first() else {
        return Err(CsvError {
            line: 1,
            message: "empty file: expected the header of `sweep export --format csv`".into(),
        });
    };
    // Column names without their `[unit]`.
    let names: Vec<String> = header.iter().map(|h| h.split(" [").next().unwrap_or(h).trim().to_string()).collect();
    let col = |n: &str| names.iter().position(|h| h == n);
    let need = |n: &str| {
        col(n).ok_or_else(|| CsvError {
            line: 1,
            message: format!("no column `{n}`: not a `sweep export --format csv` file"),
        })
    };
    let c = [
        need("campaign")?,
        need("point_key")?,
        need("replica")?,
        need("outcome")?,
        need("reason")?,
        need("strain")?,
        need("transient_strain")?,
        need("steps")?,
        need("dt")?,
        need("samples")?,
        need("wall_seconds")?,
        need("git_revision")?,
        need("model_version")?,
        need("params")?,
    ];
    let fixed: BTreeSet<usize> = c.iter().copied().chain(HEAD.iter().filter_map(|(n, _)| col(n))).collect();
    // Observable columns: a name followed by its `_sem`.
    let mut obs: Vec<(String, usize, usize)> = Vec::new();
    for (i, n) in names.iter().enumerate() {
        if fixed.contains(&i) || n == "coords" || n.ends_with("_sem") {
            continue;
        }
        if let Some(j) = col(&format!("{n}_sem")) {
            let name = LEGACY_COLUMNS.iter().find(|(old, _)| old == n).map_or(n.as_str(), |(_, new)| new).to_string();
            obs.push((name, i, j));
        }
    }
    let mut rows = Vec::with_capacity(body.len());
    for (line, f) in body {
        let line = *line;
        if f.len() == 1 && f[0].is_empty() {
            continue;
        }
        if f.len() != names.len() {
            return Err(CsvError { line, message: format!("{} fields, the header has {}", f.len(), names.len()) });
        }
        let bad = |what: &str, v: &str| CsvError { line, message: format!("column `{what}`: cannot read `{v}`") };
        let num = |i: usize, what: &str| f[i].parse::<f64>().map_err(|_| bad(what, &f[i]));
        let int = |i: usize, what: &str| f[i].parse::<u64>().map_err(|_| bad(what, &f[i]));
        let mut observables = std::collections::BTreeMap::new();
        for (name, i, j) in &obs {
            if f[*i].is_empty() {
                continue;
            }
            let mean = num(*i, name)?;
            let sem = if f[*j].is_empty() { 0.0 } else { num(*j, &format!("{name}_sem"))? };
            observables.insert(name.clone(), sim_core::Estimate { mean, sem });
        }
        let params: sim_core::Params =
            serde_json::from_str(&f[c[13]]).map_err(|e| CsvError { line, message: format!("column `params`: {e}") })?;
        let outcome: sim_core::Outcome =
            serde_json::from_value(serde_json::Value::from(f[c[3]].as_str())).map_err(|_| bad("outcome", &f[c[3]]))?;
        rows.push(ResultRow {
            campaign: f[c[0]].clone(),
            point_key: f[c[1]].clone(),
            replica: int(c[2], "replica")? as u32,
            params,
            result: sim_core::RunResult {
                model_version: f[c[12]].clone(),
                outcome,
                reason: f[c[4]].clone(),
                strain: num(c[5], "strain")?,
                transient_strain: if f[c[6]].is_empty() { None } else { Some(num(c[6], "transient_strain")?) },
                steps: int(c[7], "steps")?,
                dt: num(c[8], "dt")?,
                samples: int(c[9], "samples")?,
                observables,
                series: None,
                profiles: None,
                finder: None,
            },
            git_revision: f[c[11]].clone(),
            wall_seconds: num(c[10], "wall_seconds")?,
            warm_from: col("warm_from").map(|i| f[i].clone()).filter(|k| !k.is_empty()),
            stages: Vec::new(),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_reads_back_what_it_wrote() {
        let mut rows = crate::fit::synthetic::rows(&crate::fit::synthetic::SynthSpec::paper_default());
        rows.truncate(7);
        rows[0].result.reason = "a, \"quoted\"\nreason".into();
        rows[1].result.transient_strain = None;
        let with_coords: Vec<(ResultRow, String)> = rows.iter().map(|r| (r.clone(), "{\"iv\":0.1}".into())).collect();
        let back = read_csv(&csv(&with_coords)).unwrap();
        assert_eq!(back, rows);
        let e = read_csv("a,b\n1,2\n").unwrap_err();
        assert!(e.to_string().contains("no column `campaign`"), "{e}");
    }

    /// The first `n` synthetic rows and their CSV export.
    fn exported(n: usize) -> (Vec<ResultRow>, String) {
        let mut rows = crate::fit::synthetic::rows(&crate::fit::synthetic::SynthSpec::paper_default());
        rows.truncate(n);
        let with_coords: Vec<(ResultRow, String)> = rows.iter().map(|r| (r.clone(), "{}".into())).collect();
        let text = csv(&with_coords);
        (rows, text)
    }

    #[test]
    fn csv_names_imposed_columns_imposed_and_measured_ones_plain() {
        let (rows, text) = exported(2);
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        for h in ["iv_imposed [1]", "phi_imposed [1]", "iv [1]", "iv_sem [1]", "phi [1]", "phi_sem [1]"] {
            assert!(header.contains(&h), "no column {h} in {header:?}");
        }
        assert!(!header.iter().any(|h| h.contains("measured")), "{header:?}");
        // The imposed column holds the control value, the plain one the measurement.
        let line: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        let at = |h: &str| line[header.iter().position(|x| *x == h).unwrap()].parse::<f64>().unwrap();
        assert_eq!(at("iv_imposed [1]"), rows[0].params.iv.unwrap());
        assert_eq!(at("iv [1]"), rows[0].result.observables[names::IV].mean);
    }

    #[test]
    fn csv_of_the_old_convention_reads_the_measured_iv() {
        let (rows, text) = exported(3);
        let (head_line, body) = text.split_once('\n').unwrap();
        let old = head_line.replace("iv_imposed [1]", "iv [1]").replacen(
            ",iv [1],iv_sem [1],",
            ",iv_measured [1],iv_measured_sem [1],",
            1,
        );
        assert!(old.contains("iv_measured [1]") && old.starts_with("campaign,"), "{old}");
        assert_eq!(read_csv(&format!("{old}\n{body}")).unwrap(), rows);
    }

    #[test]
    fn units_in_header() {
        assert_eq!(head(&column("iv"), unit("iv")), "iv [1]");
        assert_eq!(head("p_p", unit("p_p")), "p_p [eta*gamma_dot]");
        assert_eq!(head("gap", unit("gap")), "gap [a]");
        // Regression: `shear_rate_ratio` was exported as `[?]` (a second list of units had drifted).
        assert_eq!(unit(names::SHEAR_RATE_RATIO), "1");
        for o in sim_core::outcome::OBSERVABLES {
            assert_ne!(unit(o.name), "?", "{}", o.name);
        }
        assert_eq!(csv_field("a,\"b\""), "\"a,\"\"b\"\"\"");
    }
}

//! Result rows read from a file instead of a store (`sweep fit --rows`).

use crate::store::ResultRow;
use anyhow::{Context, Result};
use std::path::Path;

/// Reads result rows from a file, keeping those of `campaign` if given: the CSV
/// of `sweep export --format csv` (name ending in `.csv`), or JSON (an array of
/// [`ResultRow`] or the `sweep export --format json` document).
pub fn read_rows_file(path: &Path, campaign: Option<&str>) -> Result<Vec<ResultRow>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
        let rows = crate::pool::export::read_csv(&text).with_context(|| format!("{}", path.display()))?;
        return Ok(match campaign {
            Some(c) => rows.into_iter().filter(|r| r.campaign == c).collect(),
            None => rows,
        });
    }
    // Either a plain array of rows or the document of `sweep export --format json`
    // (`{"units": …, "rows": [...]}`, rows with an extra `coords` field).
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let v = match v {
        serde_json::Value::Object(mut m) if m.contains_key("rows") => m.remove("rows").unwrap_or_default(),
        other => other,
    };
    let rows: Vec<ResultRow> = serde_json::from_value(v).with_context(|| {
        format!("{}: expected a JSON array of result rows or a `sweep export --format json` document", path.display())
    })?;
    Ok(match campaign {
        Some(c) => rows.into_iter().filter(|r| r.campaign == c).collect(),
        None => rows,
    })
}

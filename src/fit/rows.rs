//! Result rows read from a file instead of a store (`sweep fit --rows`).

use crate::store::ResultRow;
use std::path::{Path, PathBuf};

/// Why a rows file could not be read; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum RowsError {
    #[error("reading {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{}: {source}", path.display())]
    Csv { path: PathBuf, source: crate::pool::export::CsvError },
    #[error("{}: not JSON: {source}", path.display())]
    NotJson { path: PathBuf, source: serde_json::Error },
    #[error("{}: expected a JSON array of result rows or a `sweep export --format json` document: {source}", path.display())]
    NotRows { path: PathBuf, source: serde_json::Error },
}

/// Reads result rows from a file, keeping those of `campaign` if given: the CSV
/// of `sweep export --format csv` (name ending in `.csv`), or JSON (an array of
/// [`ResultRow`] or the `sweep export --format json` document).
pub fn read_rows_file(path: &Path, campaign: Option<&str>) -> Result<Vec<ResultRow>, RowsError> {
    let p = || path.to_path_buf();
    let text = std::fs::read_to_string(path).map_err(|source| RowsError::Read { path: p(), source })?;
    let rows: Vec<ResultRow> = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
        crate::pool::export::read_csv(&text).map_err(|source| RowsError::Csv { path: p(), source })?
    } else {
        // Either a plain array of rows or the document of `sweep export --format json`
        // (`{"units": …, "rows": [...]}`, rows with an extra `coords` field).
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|source| RowsError::NotJson { path: p(), source })?;
        let v = match v {
            serde_json::Value::Object(mut m) if m.contains_key("rows") => m.remove("rows").unwrap_or_default(),
            other => other,
        };
        serde_json::from_value(v).map_err(|source| RowsError::NotRows { path: p(), source })?
    };
    Ok(match campaign {
        Some(c) => rows.into_iter().filter(|r| r.campaign == c).collect(),
        None => rows,
    })
}

//! Figures and the HTML report (being written).
use crate::fit::Analysis;
use std::path::{Path, PathBuf};

/// Errors of the report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// I/O.
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// Drawing.
    #[error("figure {name}: {msg}")]
    Plot { name: String, msg: String },
}

/// Writes the report.
pub fn write_report(dir: &Path, _an: &Analysis) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io { path: dir.into(), source })?;
    Ok(vec![])
}

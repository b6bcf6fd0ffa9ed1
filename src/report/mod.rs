//! Figures (SVG and PNG, one per figure of the paper the data support) and a
//! self-contained HTML report of a [`crate::fit::Analysis`].
//!
//! - [`figures`]: one function per figure (file stems `fig4_eta_r_phi`, `fig5_mu_iv`,
//!   `fig6a_phi_iv`, `fig6b_phi_ratio_iv`, `fig6c_phi_m_mu_m`, `fig7a_eta_r_distance`,
//!   `fig7b_distance_iv`, `fig8a_stress_split`, `fig8b_contact`, `fig8c_lubrication`);
//! - [`plot`]: the declarative figure and its rendering with plotters (log axes, ticks);
//! - [`html`]: the page and the rounding of its numbers.
//!
//! The report depends on `crate::fit`'s analysis types; `crate::fit` does not depend on it
//! (only the `sweep fit` glue calls both). Error bars are the rows' standard errors (the
//! uncertainty of φ_m is not propagated into the abscissae of Fig. 7).

pub mod figures;
pub mod html;
pub mod plot;

use crate::fit::Analysis;
use std::path::{Path, PathBuf};

/// Errors of the report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or directory could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// plotters failed to draw a figure.
    #[error("figure {name}: {msg}")]
    Plot {
        /// Figure stem.
        name: String,
        /// plotters' error.
        msg: String,
    },
}

fn write(path: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Io { path: path.into(), source })
}

/// Writes every figure (`<stem>.svg`, `<stem>.png`) and `report.html` into `dir`
/// (created if needed). Returns the files written.
pub fn write_report(dir: &Path, an: &Analysis) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io { path: dir.into(), source })?;
    let figs = figures::all(an);
    let mut out = Vec::new();
    for f in &figs {
        let (svg, png) = plot::render(f, dir).map_err(|msg| ReportError::Plot { name: f.name.clone(), msg })?;
        out.push(svg);
        out.push(png);
    }
    let page = dir.join("report.html");
    write(&page, &html::html(an, &figs))?;
    out.push(page);
    Ok(out)
}

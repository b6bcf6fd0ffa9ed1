//! What the coordinator shows while it runs: the progress bars on a terminal,
//! plain summary lines with the ETA otherwise, and the short forms of keys,
//! coordinates and worker errors used in them.

use indicatif::{MultiProgress, ProgressBar};
use std::io::IsTerminal;
use std::time::Instant;

/// `iv=0.01 mu_m=0.4` from a coords JSON object.
pub fn coords_label(coords: &str) -> String {
    match serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(coords) {
        Ok(m) if !m.is_empty() => m.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "),
        _ => "(single point)".into(),
    }
}

pub use crate::store::query::with_driving;

pub(super) struct Ui {
    pub(super) multi: Option<MultiProgress>,
    pub(super) overall: Option<ProgressBar>,
    /// Points to run in this launch, and finished (done or failed) so far.
    pub(super) total: usize,
    pub(super) done: usize,
    /// Points already done before this launch.
    pub(super) before: usize,
    /// Worker processes, and the mean wall seconds of the campaign's finished
    /// points (from the store, as `sweep status` reads it).
    pub(super) workers: usize,
    pub(super) mean_point_seconds: Option<f64>,
    pub(super) campaign_id: i64,
}

impl Ui {
    pub(super) fn line(&self, text: &str) {
        match &self.multi {
            Some(m) => {
                let _ = m.println(text);
            }
            None => crate::errln!("{text}"),
        }
    }
}

pub(super) fn short(key: &str) -> String {
    key.chars().take(12).collect()
}

/// `ETA —` until a point of the campaign finished, then
/// [`crate::store::query::eta_seconds`] of the points left: the same number as
/// `sweep status` shows.
pub(super) fn eta_text(left: usize, mean_point_seconds: Option<f64>, workers: usize) -> String {
    let Some(mean) = mean_point_seconds else { return "ETA —".into() };
    let secs = crate::store::query::eta_seconds(left as u64, mean, workers.min(u32::MAX as usize) as u32);
    let s = secs.round() as u64;
    if s >= 3600 {
        format!("ETA {}h{:02}m", s / 3600, s % 3600 / 60)
    } else if s >= 60 {
        format!("ETA {}m{:02}s", s / 60, s % 60)
    } else {
        format!("ETA {s}s")
    }
}

impl Ui {
    /// The ETA text of this launch's points left.
    pub(super) fn eta(&self) -> String {
        eta_text(self.total.saturating_sub(self.done), self.mean_point_seconds, self.workers)
    }
}

pub(super) fn summary(ui: &Ui, running: usize, start: Instant) {
    let queued = ui.total.saturating_sub(ui.done + running);
    let el = start.elapsed();
    let before = if ui.before > 0 { format!(" ({} done before this launch)", ui.before) } else { String::new() };
    ui.line(&format!(
        "[{:.0} s] {}/{} finished{before}, {} running, {} queued, {}",
        el.as_secs_f64(),
        ui.before + ui.done,
        ui.before + ui.total,
        running,
        queued,
        ui.eta()
    ));
}

/// The lines of a worker's stderr worth showing: a panic's message if there is
/// one (backtraces bury it), else the last five lines.
pub(super) fn error_lines(tail: &str) -> String {
    let lines: Vec<&str> = tail.lines().collect();
    if let Some(i) = lines.iter().position(|l| l.contains("panicked at")) {
        return lines[i..(i + 2).min(lines.len())].join("\n");
    }
    lines[lines.len().saturating_sub(5)..].join("\n")
}

/// Whether stderr is a terminal (progress bars) or not (plain lines).
pub fn stderr_is_tty() -> bool {
    std::io::stderr().is_terminal()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_name_the_iv_a_block_fixes() {
        let c = with_driving(r#"{"mu_m":0.4}"#, r#"{"iv":0.01,"phi":null,"mu_m":0.4}"#);
        assert_eq!(coords_label(&c), "iv=0.01 mu_m=0.4");
        assert_eq!(coords_label(&with_driving(r#"{"iv":1.0}"#, r#"{"iv":1.0}"#)), "iv=1.0");
    }

    #[test]
    fn eta_is_a_dash_until_a_point_finished_then_shares_the_points_left_among_the_workers() {
        assert_eq!(eta_text(4, None, 2), "ETA —");
        assert_eq!(eta_text(3, Some(20.0), 2), "ETA 30s");
        assert_eq!(eta_text(8, Some(60.0), 2), "ETA 4m00s");
        assert_eq!(eta_text(2, Some(3600.0), 1), "ETA 2h00m");
        assert_eq!(eta_text(0, Some(10.0), 2), "ETA 0s");
    }
}

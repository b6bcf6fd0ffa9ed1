//! What the coordinator shows while it runs: the progress bars on a terminal,
//! plain summary lines with the ETA otherwise, and the short forms of keys,
//! coordinates and worker errors used in them.

use indicatif::{MultiProgress, ProgressBar};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// `iv=0.01 mu_m=0.4` from a coords JSON object.
pub fn coords_label(coords: &str) -> String {
    match serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(coords) {
        Ok(m) if !m.is_empty() => m.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "),
        _ => "(single point)".into(),
    }
}

pub(super) struct Ui {
    pub(super) multi: Option<MultiProgress>,
    pub(super) overall: Option<ProgressBar>,
    /// Points to run in this launch, and finished (done or failed) so far.
    pub(super) total: usize,
    pub(super) done: usize,
    /// Points already done before this launch.
    pub(super) before: usize,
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

/// `ETA —` until a point of this launch finished, then the mean time per
/// finished point of this launch times the points left of this launch.
pub(super) fn eta_text(done: usize, total: usize, elapsed: Duration) -> String {
    if done == 0 {
        return "ETA —".into();
    }
    let left = total.saturating_sub(done);
    let secs = elapsed.as_secs_f64() / done as f64 * left as f64;
    let s = secs.round() as u64;
    if s >= 3600 {
        format!("ETA {}h{:02}m", s / 3600, s % 3600 / 60)
    } else if s >= 60 {
        format!("ETA {}m{:02}s", s / 60, s % 60)
    } else {
        format!("ETA {s}s")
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
        eta_text(ui.done, ui.total, el)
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
    fn eta_is_a_dash_until_a_point_finished_then_counts_the_points_left() {
        assert_eq!(eta_text(0, 4, Duration::from_secs(100)), "ETA —");
        assert_eq!(eta_text(1, 4, Duration::from_secs(10)), "ETA 30s");
        assert_eq!(eta_text(2, 10, Duration::from_secs(60)), "ETA 4m00s");
        assert_eq!(eta_text(1, 3, Duration::from_secs(3600)), "ETA 2h00m");
        assert_eq!(eta_text(4, 4, Duration::from_secs(10)), "ETA 0s");
    }
}

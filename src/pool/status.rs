//! `sweep status` and `sweep plan` rendering.

use super::console::coords_label;
use super::paths::checkpoint_file;
use crate::campaign::Campaign;
use crate::store::query::{CampaignSummary, FailedPoint, GridCell, RunningPoint};
use crate::store::{DbLocation, Store, StoreError};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;
use std::path::Path;

/// Largest number of distinct values per axis drawn as a grid.
const MAX_GRID: usize = 40;

/// Everything `sweep status` shows about one campaign.
#[derive(Debug, Serialize)]
pub struct CampaignStatus {
    #[serde(flatten)]
    pub summary: CampaignSummary,
    /// The first of `grids` (kept for scripts that read one grid).
    pub grid_axes: Vec<String>,
    pub grid: Vec<GridCell>,
    /// I_v × μ_m of the imposed-pressure points, then φ × μ_m of the imposed-volume ones.
    pub grids: Vec<Grid>,
    pub running: Vec<RunningPoint>,
    pub failures: Vec<FailedPoint>,
    /// Attempts by exit class (`running` for open ones).
    pub attempts: BTreeMap<String, i64>,
    /// Attempts that resumed from a checkpoint.
    pub restored_attempts: i64,
    /// Pending or stale points whose checkpoint is in the campaign's checkpoint directory
    /// (they resume from it), when the directory is known.
    pub resumable: Option<i64>,
    /// Slurm's view of the campaign's job arrays (when it has any).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slurm: Option<super::slurm::SlurmView>,
}

/// One grid of `sweep status`: two parameters and the points' cells.
#[derive(Debug, Serialize)]
pub struct Grid {
    pub axes: Vec<String>,
    pub cells: Vec<GridCell>,
}

/// The paper's grids, read from the points' parameters whatever the campaign's
/// axes are (a block may fix I_v and vary μ_m, or zip them): rows I_v
/// (imposed pressure) or φ (imposed volume), columns μ_m.
const GRIDS: [(&str, &str); 2] = [("iv", "mu_m"), ("phi", "mu_m")];

/// Collects the status of every campaign (or of one).
pub async fn collect(store: &Store, campaign: Option<&str>) -> Result<Vec<CampaignStatus>, StoreError> {
    let mut out = Vec::new();
    for s in store.summaries(campaign).await? {
        let mut grids = Vec::new();
        for (a, b) in GRIDS {
            let cells: Vec<GridCell> =
                store.grid(s.id, a, Some(b)).await?.into_iter().filter(|c| c.a.is_some()).collect();
            if !cells.is_empty() {
                grids.push(Grid { axes: vec![a.to_string(), b.to_string()], cells });
            }
        }
        let (axes, grid) = grids.first().map(|g| (g.axes.clone(), g.cells.clone())).unwrap_or_default();
        let running = store.running(s.id, 50).await?;
        let failures = store.failed(s.id, 20).await?;
        let attempts = store.attempt_classes(s.id).await?;
        let restored_attempts = store.restored_attempts(s.id).await?;
        let resumable = match store.checkpoint_dir(s.id).await? {
            Some(dir) => {
                let dir = Path::new(&dir);
                let states = store.point_states(&s.name).await?;
                let n = states
                    .iter()
                    .filter(|(k, (st, _))| {
                        matches!(st.as_str(), "pending" | "stale") && checkpoint_file(dir, k).exists()
                    })
                    .count();
                Some(n as i64)
            }
            None => None,
        };
        out.push(CampaignStatus {
            summary: s,
            grid_axes: axes,
            grid,
            grids,
            running,
            failures,
            attempts,
            restored_attempts,
            resumable,
            slurm: None,
        });
    }
    Ok(out)
}

fn num(x: Option<f64>) -> String {
    match x {
        Some(v) => short_num(v),
        None => "—".into(),
    }
}

/// A number in at most 4 significant digits (`0.0001778`, `0.3`, `1.2e-7`).
fn short_num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if (-4..6).contains(&mag) {
        let decimals = (3 - mag).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m {}s", s / 60, s % 60),
        _ => format!("{}h {}m", s / 3600, s % 3600 / 60),
    }
}

/// Cell mark: ▶ running, ✗ failed or unstable, · pending, ~ not steady, ✓ steady.
fn mark(cells: &[&GridCell]) -> char {
    let has = |f: &dyn Fn(&GridCell) -> bool| cells.iter().any(|c| f(c));
    if has(&|c| c.state == "running") {
        '▶'
    } else if has(&|c| c.state == "failed" || c.outcome.as_deref() == Some("unstable")) {
        '✗'
    } else if has(&|c| c.state == "pending" || c.state == "stale") {
        '·'
    } else if has(&|c| c.outcome.as_deref() == Some("not_steady")) {
        '~'
    } else {
        '✓'
    }
}

/// Human-readable status text.
pub fn render(all: &[CampaignStatus]) -> String {
    let mut o = String::new();
    if all.is_empty() {
        o.push_str("no campaigns in this store\n");
    }
    for c in all {
        let s = &c.summary;
        let total: i64 = s.states.values().sum();
        let _ = writeln!(o, "campaign `{}` ({}, version {}): {} point(s)", s.name, s.path, s.version, total);
        let states: Vec<String> = ["done", "running", "pending", "stale", "failed"]
            .iter()
            .filter_map(|k| s.states.get(*k).map(|n| (k, n)))
            .map(|(k, n)| {
                if *k == "done" && !s.outcomes.is_empty() {
                    let oc: Vec<String> = s.outcomes.iter().map(|(o, n)| format!("{o} {n}")).collect();
                    format!("{k} {n} ({})", oc.join(", "))
                } else {
                    format!("{k} {n}")
                }
            })
            .collect();
        let _ = write!(o, "  {}", states.join(" · "));
        if let Some(n) = c.resumable.filter(|&n| n > 0) {
            let _ = write!(o, " · {n} resumable from a checkpoint");
        }
        if s.not_in_file > 0 {
            let _ = write!(o, " · {} not in the current file", s.not_in_file);
        }
        o.push('\n');
        if s.warm.planned > 0 {
            let _ = writeln!(
                o,
                "  warm starts: {} planned, {} started from a neighbour's final state, {} ran cold",
                s.warm.planned, s.warm.warm, s.warm.ran_cold
            );
        }
        match (s.eta_seconds, s.mean_wall_seconds) {
            (Some(eta), Some(mean)) if eta > 0.0 => {
                let _ = writeln!(o, "  ETA {} ({} worker(s), {} per point)", duration(eta), s.workers, duration(mean));
            }
            _ => {}
        }
        if let Some(v) = &c.slurm {
            let tasks: Vec<String> = v.tasks.iter().map(|(st, n)| format!("{n} {}", st.to_lowercase())).collect();
            let _ = writeln!(
                o,
                "  slurm: array(s) {}: {}{}",
                v.jobs.join(", "),
                if tasks.is_empty() { "no task queued or running".to_string() } else { tasks.join(", ") + " task(s)" },
                v.error.as_ref().map(|e| format!(" (squeue: {e})")).unwrap_or_default()
            );
        }
        render_grid(&mut o, c);
        if !c.running.is_empty() {
            let _ = writeln!(o, "  running:");
            for r in &c.running {
                let _ = writeln!(
                    o,
                    "    {}  {}  {}  strain {}/{}  {:.0}%  (attempt {}, pid {}, updated {})",
                    &r.key[..r.key.len().min(12)],
                    coords_label(&r.coords.to_string()),
                    r.phase.as_deref().unwrap_or("starting"),
                    r.strain.map(|x| format!("{x:.3}")).unwrap_or_else(|| "0".into()),
                    num(r.max_strain),
                    r.fraction.unwrap_or(0.0) * 100.0,
                    r.attempts,
                    r.worker_pid.map(|p| p.to_string()).unwrap_or_else(|| "?".into()),
                    r.progress_at.as_deref().unwrap_or("—"),
                );
            }
        }
        if !c.failures.is_empty() {
            let _ = writeln!(o, "  failures:");
            for f in &c.failures {
                let _ = writeln!(
                    o,
                    "    {}  {}  ({} attempt(s))",
                    &f.key[..f.key.len().min(12)],
                    coords_label(&f.coords.to_string()),
                    f.attempts
                );
                for l in f.last_error.as_deref().unwrap_or("").lines() {
                    let _ = writeln!(o, "      | {l}");
                }
            }
        }
    }
    o
}

/// How a parameter is written in the grid's header.
fn axis_label(name: &str) -> &str {
    match name {
        "iv" => "I_v",
        "mu_m" => "μ_m",
        "phi" => "φ",
        n => n,
    }
}

fn render_grid(o: &mut String, c: &CampaignStatus) {
    for g in &c.grids {
        render_one_grid(o, g);
    }
}

fn render_one_grid(o: &mut String, g: &Grid) {
    let Some(a_name) = g.axes.first().map(|a| axis_label(a)) else { return };
    let cells = &g.cells;
    let a_vals: BTreeSet<_> = cells.iter().map(|g| OrdF(g.a)).collect();
    let b_vals: BTreeSet<_> = cells.iter().map(|g| OrdF(g.b)).collect();
    if a_vals.len() > MAX_GRID || b_vals.len() > MAX_GRID {
        let _ = writeln!(o, "  (grid too large to draw: {} × {} values)", a_vals.len(), b_vals.len());
        return;
    }
    let b_name = g.axes.get(1).map(|b| axis_label(b)).unwrap_or("");
    let mut per_cell: BTreeMap<(OrdF, OrdF), i64> = BTreeMap::new();
    for c in cells {
        *per_cell.entry((OrdF(c.a), OrdF(c.b))).or_default() += c.count;
    }
    let shared = per_cell.values().any(|&n| n > 1);
    let _ = writeln!(
        o,
        "  grid {a_name}{}  (✓ steady, ~ not_steady, ✗ failed/unstable, ▶ running, · pending{})",
        if b_name.is_empty() { String::new() } else { format!(" × {b_name}") },
        if shared { "; a cell of several points shows the first of ▶ ✗ · ~ ✓ among them" } else { "" }
    );
    let width = a_vals.iter().map(|v| num(v.0).chars().count()).max().unwrap_or(1).max(a_name.chars().count());
    let cols: Vec<String> = b_vals.iter().map(|v| num(v.0)).collect();
    let _ = write!(o, "    {:>width$} ", if b_name.is_empty() { "" } else { b_name });
    for cname in &cols {
        let _ = write!(o, " {cname:>w$}", w = cname.len().max(1));
    }
    o.push('\n');
    for a in &a_vals {
        let _ = write!(o, "    {:>width$} ", num(a.0));
        for (b, cname) in b_vals.iter().zip(&cols) {
            let here: Vec<&GridCell> = cells.iter().filter(|g| OrdF(g.a) == *a && OrdF(g.b) == *b).collect();
            let m = if here.is_empty() { ' ' } else { mark(&here) };
            let _ = write!(o, " {:>w$}", m, w = cname.len().max(1));
        }
        o.push('\n');
    }
}

/// Total order on optional floats for grid axes (None first).
#[derive(Clone, Copy, Debug)]
struct OrdF(Option<f64>);
impl PartialEq for OrdF {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for OrdF {}
impl PartialOrd for OrdF {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for OrdF {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        match (self.0, o.0) {
            (None, None) => std::cmp::Ordering::Equal,
            (None, _) => std::cmp::Ordering::Less,
            (_, None) => std::cmp::Ordering::Greater,
            (Some(a), Some(b)) => a.total_cmp(&b),
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn axis_values_are_short() {
        use super::short_num;
        assert_eq!(short_num(0.30000000000000004), "0.3");
        assert_eq!(short_num(0.00017782794100389227), "0.0001778");
        assert_eq!(short_num(5.623413251903491), "5.623");
        assert_eq!(short_num(1000.0), "1000");
        assert_eq!(short_num(1e-7), "1.000e-7");
    }
}

/// One line of `sweep plan`.
#[derive(Debug, Serialize)]
pub struct PlanRow {
    pub key: String,
    pub replica: u32,
    pub block: String,
    /// `new`, `done`, `resumable`, `failed` or `invalid`.
    pub status: String,
    pub coords: BTreeMap<String, f64>,
    pub attempts: u32,
}

/// Classifies every point of a campaign against the store at `db` (which is
/// not created if missing).
pub async fn plan(campaign: &Campaign, db: &DbLocation, checkpoint_dir: &Path) -> Result<Vec<PlanRow>, StoreError> {
    Store::check_location(db, true)?;
    let states = if db.sqlite_path().is_none_or(Path::exists) {
        Store::open_read_only(db).await?.point_states(&campaign.name).await?
    } else {
        Default::default()
    };
    Ok(campaign
        .points
        .iter()
        .map(|p| {
            let (state, attempts) = states.get(&p.key).cloned().unwrap_or_else(|| ("new".into(), 0));
            let status = if p.params.validate().is_err() {
                "invalid"
            } else {
                match state.as_str() {
                    "done" => "done",
                    "failed" => "failed",
                    _ if attempts > 0 || checkpoint_file(checkpoint_dir, &p.key).exists() => "resumable",
                    _ => "new",
                }
            };
            PlanRow {
                key: p.key.clone(),
                replica: p.replica,
                block: p.block.clone(),
                status: status.into(),
                coords: p.coords.clone(),
                attempts,
            }
        })
        .collect())
}

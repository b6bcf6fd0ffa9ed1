//! The Slurm executor: `sweep launch --executor slurm` syncs the campaign into
//! a PostgreSQL store and submits **one job array**; each array task runs
//! `sweep agent`, which claims points from the store one at a time (leases,
//! `FOR UPDATE SKIP LOCKED`), runs them in `sweep worker` processes (one per
//! CPU of the task) and packs further points into the task while the time
//! budget allows. `sweep status` adds Slurm's view of the arrays (`squeue`),
//! `sweep cancel` cancels them.
//!
//! Time limits and preemption: Slurm sends SIGTERM to every process of the
//! task, then SIGKILL `KillWait` seconds later. Workers checkpoint on SIGTERM
//! and the agent returns their points to `pending`; a SIGKILL before that
//! leaves the point `running` until its lease runs out, then the next claimer
//! requeues it. Either way the point resumes from its last checkpoint in the
//! shared checkpoint directory, in another task of the array or in the array
//! of the next `sweep launch`.
//!
//! Credentials: the store URL reaches the tasks through the environment
//! (`SWEEP_DB`, exported by `sbatch`), never through the script's text.

use super::{PoolError, Result};
use crate::store::{DbLocation, Store};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Options of one submission (campaign `[cluster]` table, overridden by flags).
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    pub time_minutes: Option<f64>,
    pub cpus_per_task: u32,
    pub max_concurrent: u32,
    /// Minutes of points packed into one task (default: 90 % of the time limit).
    pub pack_minutes: Option<f64>,
    /// Array size override (default: from the runnable points and the packing).
    pub tasks: Option<u32>,
    /// Extra `sbatch` arguments, passed as given.
    pub sbatch_args: Vec<String>,
    pub checkpoint_seconds: f64,
    /// The kill tests' `--test-fault`, passed on to every agent (`None` in production).
    pub test_fault: Option<String>,
}

/// What a submission did.
#[derive(Clone, Debug)]
pub struct Submitted {
    pub job_id: String,
    pub tasks: u32,
    pub runnable: i64,
    pub script: PathBuf,
}

/// Array size: enough tasks for every runnable point, each task running
/// `cpus` points at a time, `rounds` times in a row (packing short points).
pub fn array_size(runnable: i64, cpus: u32, pack_seconds: Option<f64>, mean_point_seconds: Option<f64>) -> u32 {
    let rounds = match (pack_seconds, mean_point_seconds) {
        (Some(pack), Some(mean)) if mean > 0.0 => (pack / mean).floor().max(1.0),
        _ => 1.0,
    };
    let per_task = (rounds * f64::from(cpus.max(1))).max(1.0);
    ((runnable.max(0) as f64 / per_task).ceil() as u32).max(1)
}

fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The batch script of an array (no credentials in it).
pub fn script_text(
    exe: &Path,
    campaign: &str,
    job_name: &str,
    tasks: u32,
    o: &SlurmOptions,
    log_dir: &Path,
    checkpoint_dir: &Path,
) -> String {
    let mut s =
        String::from("#!/bin/sh\n# Written by `sweep launch --executor slurm`: one array task = one `sweep agent`.\n");
    s.push_str(&format!("#SBATCH --job-name={job_name}\n"));
    s.push_str(&format!("#SBATCH --array=0-{}%{}\n", tasks.saturating_sub(1), o.max_concurrent.max(1)));
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", o.cpus_per_task.max(1)));
    s.push_str(&format!("#SBATCH --output={}/%x-%A_%a.out\n", log_dir.display()));
    if let Some(p) = &o.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = o.time_minutes {
        s.push_str(&format!("#SBATCH --time={}\n", t.ceil().max(1.0) as u64));
    }
    let budget = o.pack_minutes.or(o.time_minutes.map(|t| 0.9 * t)).map(|m| m * 60.0);
    s.push_str("# The store URL comes from the environment (SWEEP_DB, exported by sbatch).\n");
    s.push_str(&format!(
        "exec {} agent --campaign {} --jobs {} --checkpoint-dir {} --checkpoint-seconds {}{} --summary-seconds 60{}\n",
        sh_quote(&exe.display().to_string()),
        sh_quote(campaign),
        o.cpus_per_task.max(1),
        sh_quote(&checkpoint_dir.display().to_string()),
        o.checkpoint_seconds,
        budget.map(|b| format!(" --time-budget {b:.0}")).unwrap_or_default(),
        o.test_fault.as_deref().map(|f| format!(" --test-fault {}", sh_quote(f))).unwrap_or_default(),
    ));
    s
}

/// Runs a Slurm client command, with its stderr in the error.
fn slurm_cmd(program: &str, args: &[&str], env: &[(&str, &str)]) -> Result<String> {
    let mut c = Command::new(program);
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().map_err(PoolError::io(format!("cannot run `{program}` (is Slurm installed and on PATH?)")))?;
    if !out.status.success() {
        return Err(PoolError::SlurmCommand {
            command: format!("{program} {}", args.join(" ")),
            status: out.status,
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Submits one job array for the runnable points of a campaign already synced
/// into `store`, and records it.
pub async fn submit(
    store: &Store,
    campaign: &str,
    campaign_id: i64,
    checkpoint_dir: &Path,
    o: &SlurmOptions,
) -> Result<Option<Submitted>> {
    let DbLocation::Postgres(url) = store.location() else {
        return Err(PoolError::SlurmNeedsSharedStore { store: store.location().display().to_string() });
    };
    let runnable = store.count_runnable(campaign_id).await?;
    if runnable == 0 {
        return Ok(None);
    }
    let mean = store.mean_point_seconds(campaign_id).await?;
    let pack = o.pack_minutes.or(o.time_minutes.map(|t| 0.9 * t)).map(|m| m * 60.0);
    let tasks = o.tasks.unwrap_or_else(|| array_size(runnable, o.cpus_per_task, pack, mean));
    let log_dir = checkpoint_dir.join("slurm");
    std::fs::create_dir_all(&log_dir).map_err(PoolError::io(format!("cannot create {}", log_dir.display())))?;
    let exe =
        std::env::current_exe().map_err(PoolError::io("cannot find the sweep executable for the batch script"))?;
    let stamp = crate::store::now_rfc3339().replace([':', '.'], "-");
    let script = log_dir.join(format!("{campaign}-{stamp}.sh"));
    let job_name = format!("sweep-{campaign}");
    std::fs::write(&script, script_text(&exe, campaign, &job_name, tasks, o, &log_dir, checkpoint_dir))
        .map_err(PoolError::io(format!("cannot write {}", script.display())))?;
    let script_s = script.display().to_string();
    let mut args: Vec<&str> = vec!["--parsable", "--export=ALL"];
    args.extend(o.sbatch_args.iter().map(String::as_str));
    args.push(&script_s);
    let out = slurm_cmd("sbatch", &args, &[("SWEEP_DB", url.as_str())])?;
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let job_id = out.trim().split(';').next().unwrap_or("").to_string();
    if job_id.is_empty() || !job_id.chars().all(|c| c.is_ascii_digit()) {
        return Err(PoolError::NoJobId(out.trim().to_string()));
    }
    store
        .record_slurm_job(
            campaign_id,
            &job_id,
            tasks,
            o.max_concurrent,
            o.partition.as_deref(),
            o.time_minutes,
            &script_s,
        )
        .await?;
    Ok(Some(Submitted { job_id, tasks, runnable, script }))
}

/// Slurm's view of a campaign's arrays: array tasks counted by state.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SlurmView {
    /// Job ids of the recorded, not cancelled arrays.
    pub jobs: Vec<String>,
    /// `PENDING`, `RUNNING`, `FAILED`, … as `squeue` reports them (finished
    /// tasks stay listed only for the cluster's `MinJobAge`).
    pub tasks: std::collections::BTreeMap<String, u32>,
    /// Why the view is missing (squeue not found, …).
    pub error: Option<String>,
}

/// Parses `squeue -h -r -o '%i|%T'` output into counts per state.
pub fn count_states(squeue: &str) -> std::collections::BTreeMap<String, u32> {
    let mut out = std::collections::BTreeMap::new();
    for line in squeue.lines() {
        if let Some((_, state)) = line.trim().split_once('|') {
            *out.entry(state.trim().to_string()).or_insert(0) += 1;
        }
    }
    out
}

/// Asks `squeue` about the given arrays.
pub fn view(jobs: Vec<String>) -> SlurmView {
    if jobs.is_empty() {
        return SlurmView::default();
    }
    let list = jobs.join(",");
    match slurm_cmd("squeue", &["-h", "-r", "--states=all", "-j", &list, "-o", "%i|%T"], &[]) {
        Ok(out) => SlurmView { tasks: count_states(&out), jobs, error: None },
        Err(e) => SlurmView { jobs, tasks: Default::default(), error: Some(e.to_string()) },
    }
}

/// Cancels the recorded arrays of a campaign (or of all); returns the job ids.
pub async fn cancel(store: &Store, campaign: Option<&str>) -> Result<Vec<String>> {
    let jobs = store.active_slurm_jobs(campaign).await?;
    let mut done = Vec::new();
    for (id, job) in jobs {
        // Plain scancel: SIGTERM to every process of the tasks, SIGKILL after KillWait;
        // the workers checkpoint and the agents return their points to `pending`.
        slurm_cmd("scancel", &[&job], &[])?;
        store.mark_slurm_cancelled(id).await?;
        done.push(job);
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_size_packs_short_points() {
        assert_eq!(array_size(10, 1, None, None), 10);
        assert_eq!(array_size(10, 2, None, None), 5);
        // 100 s points, 1000 s budget, 2 CPUs: 20 points per task.
        assert_eq!(array_size(45, 2, Some(1000.0), Some(100.0)), 3);
        // Points longer than the budget still get one task per CPU-round.
        assert_eq!(array_size(3, 1, Some(10.0), Some(100.0)), 3);
        assert_eq!(array_size(0, 4, None, None), 1);
    }

    #[test]
    fn script_has_the_throttle_and_no_credentials() {
        let o = SlurmOptions {
            partition: Some("debug".into()),
            time_minutes: Some(30.0),
            cpus_per_task: 2,
            max_concurrent: 3,
            pack_minutes: None,
            tasks: None,
            sbatch_args: vec![],
            checkpoint_seconds: 60.0,
            test_fault: None,
        };
        let s = script_text(Path::new("/opt/sweep"), "c'x", "sweep-c", 8, &o, Path::new("/d/slurm"), Path::new("/d"));
        assert!(s.contains("#SBATCH --array=0-7%3\n"), "{s}");
        assert!(s.contains("#SBATCH --time=30\n") && s.contains("#SBATCH --partition=debug\n"), "{s}");
        assert!(s.contains("--time-budget 1620"), "{s}");
        assert!(s.contains("--campaign 'c'\\''x'"), "{s}");
        assert!(!s.contains("postgres") && !s.contains("--test-fault"), "{s}");
    }

    #[test]
    fn squeue_lines_are_counted() {
        let c = count_states("12_0|RUNNING\n12_1|RUNNING\n12_[2-5%2]|PENDING\n\n");
        assert_eq!(c.get("RUNNING"), Some(&2));
        assert_eq!(c.get("PENDING"), Some(&1));
    }
}

//! `sweep show`, `sweep snapshot` and `sweep refine`: looking inside runs, and growing a
//! campaign where it counts.

use super::{runtime, store_location, StoreOpt};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// Arguments of `sweep show`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Store: --db, else $SWEEP_DB, else <campaign>.db beside CAMPAIGN_FILE.")]
pub struct ShowArgs {
    /// The point: a prefix of its key (as `sweep export` lists them), or coordinates such as
    /// `iv=0.01,mu_m=0.4` (parameters of the point; `replica=1` picks a replica).
    pub point: String,
    #[command(flatten)]
    pub view: super::ViewOpt,
    /// Directory for the figures (PNG and SVG) and the averages (`<key>-observables.txt`).
    #[arg(long, default_value = "show")]
    pub out: PathBuf,
}

/// Entry point of `sweep show`.
pub fn show_main(a: ShowArgs) -> Result<u8> {
    let db = a.view.location()?;
    let rows = runtime()?.block_on(async {
        let store = crate::store::Store::open_read_only(&db).await?;
        let rows = store.results(a.view.campaign.as_deref()).await;
        store.close().await;
        rows
    })?;
    if rows.is_empty() {
        bail!("the store {} holds no result yet", db.display());
    }
    let row = crate::show::select(&rows, &a.point)?;
    let drawn = crate::show::figures(row, crate::show::fluid_twin(&rows, row), &a.out)?;
    for p in drawn.png.iter().chain(&drawn.table) {
        crate::outln!("{}", p.display())?;
    }
    for m in &drawn.missing {
        crate::errln!("warning: point {}: no {m}", &row.point_key[..12.min(row.point_key.len())]);
    }
    Ok(0)
}

/// Arguments of `sweep snapshot`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Store (for a point key): --db, else $SWEEP_DB, else <campaign>.db beside CAMPAIGN_FILE.")]
pub struct SnapshotArgs {
    /// A checkpoint file (`<store>.d/checkpoints/<key>.ckpt`, `<key>.final.ckpt`, or one
    /// written by `sweep run --checkpoint`), or a prefix of a point's key (as `sweep export`
    /// lists them): the final state of that finished point (its last checkpoint while it runs).
    pub checkpoint: String,
    #[command(flatten)]
    pub view: super::ViewOpt,
    /// Output: `NAME.vtu` writes NAME.spheres.vtu and NAME.pairs.vtu.
    #[arg(long)]
    pub out: PathBuf,
}

/// The checkpoint file of `sweep snapshot`'s argument: the file itself if it
/// exists, else the final state (or the running checkpoint) of the one point
/// whose key starts with it.
fn snapshot_file(a: &SnapshotArgs) -> Result<PathBuf> {
    let given = PathBuf::from(&a.checkpoint);
    if given.exists() {
        return Ok(given);
    }
    let prefix = a.checkpoint.to_ascii_lowercase();
    if prefix.len() < 4 || !prefix.chars().all(|c| c.is_ascii_hexdigit()) {
        bail!("{}: no such checkpoint file, and not a point key prefix (4 or more hex digits)", a.checkpoint);
    }
    let db = a.view.location()?;
    let found = runtime()?.block_on(async {
        let store = crate::store::Store::open_read_only(&db).await?;
        let found = store.points_by_prefix(&prefix, a.view.campaign.as_deref()).await;
        store.close().await;
        found
    })?;
    let (campaign, key, dir) = match found.as_slice() {
        [] => bail!("no point of the store {} has a key starting with {prefix}", db.display()),
        [one] => one.clone(),
        many => bail!(
            "{} points have a key starting with {prefix} ({}): give more digits",
            many.len(),
            many.iter()
                .take(5)
                .map(|(c, k, _)| format!("{c}/{}", &k[..12.min(k.len())]))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let Some(dir) = dir else {
        bail!("campaign `{campaign}` has no checkpoint directory recorded (it was never launched by this sweep)")
    };
    let dir = PathBuf::from(dir);
    let last = crate::pool::paths::final_checkpoint_file(&dir, &key);
    let running = crate::pool::paths::checkpoint_file(&dir, &key);
    if last.exists() {
        Ok(last)
    } else if running.exists() {
        crate::errln!("point {}: not finished; its last checkpoint {}", &key[..12], running.display());
        Ok(running)
    } else {
        bail!(
            "point {} of `{campaign}` has no final state in {} (finished before final states were kept, or not run)",
            &key[..12],
            dir.display()
        )
    }
}

/// Entry point of `sweep snapshot`.
pub fn snapshot_main(a: SnapshotArgs) -> Result<u8> {
    let file = snapshot_file(&a)?;
    let bytes = std::fs::read(&file).with_context(|| format!("cannot read {}", file.display()))?;
    let payload = crate::pool::checkpoint::unframe(&bytes).with_context(|| format!("checkpoint {}", file.display()))?;
    let sim = sim_core::Simulation::restore(payload).with_context(|| format!("checkpoint {}", file.display()))?;
    let (dir, stem) = vtu_target(&a.out)?;
    let files = crate::vtk::write(&sim.snapshot(), &dir, &stem)?;
    for f in files {
        crate::outln!("{}", f.display())?;
    }
    Ok(0)
}

/// `DIR/NAME.vtu` → (`DIR`, `NAME`); the directory must exist.
pub fn vtu_target(out: &Path) -> Result<(PathBuf, String)> {
    let stem = out
        .file_name()
        .map(|s| s.to_string_lossy().trim_end_matches(".vtu").to_string())
        .filter(|s| !s.is_empty())
        .with_context(|| format!("--out {}: want a file name such as snap.vtu", out.display()))?;
    let dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
    if !dir.is_dir() {
        bail!("--out {}: the directory {} does not exist", out.display(), dir.display());
    }
    Ok((dir, stem))
}

/// Arguments of `sweep refine`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Store: --db, else $SWEEP_DB, else <campaign>.db beside CAMPAIGN_FILE.")]
pub struct RefineArgs {
    /// The campaign file to grow (a block is appended to it unless --dry-run).
    pub campaign_file: PathBuf,
    #[command(flatten)]
    pub store: StoreOpt,
    /// New points per μ_m group.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=50))]
    pub per_group: u32,
    /// Smallest I_v proposed.
    #[arg(long, default_value_t = 1e-4)]
    pub iv_min: f64,
    /// Print the block instead of appending it.
    #[arg(long)]
    pub dry_run: bool,
}

/// Entry point of `sweep refine`.
pub fn refine_main(a: RefineArgs) -> Result<u8> {
    if !(a.iv_min.is_finite() && a.iv_min > 0.0 && a.iv_min < 0.1) {
        bail!("--iv-min {}: want a number in (0, 0.1)", a.iv_min);
    }
    let campaign = crate::campaign::load(&a.campaign_file)?;
    let db = store_location(a.store.db.as_deref(), Some(&a.campaign_file))?;
    let rows = runtime()?.block_on(async {
        let store = crate::store::Store::open_read_only(&db).await?;
        let rows = store.results(Some(&campaign.name)).await;
        store.close().await;
        rows
    })?;
    let an = crate::fit::analysis::analyse(&rows, &crate::fit::analysis::FitOptions::default(), Some(&campaign.name));
    let ro = crate::fit::refine::RefineOptions { per_group: a.per_group as usize, iv_min: a.iv_min };
    let plan = crate::fit::refine::plan(&an, &ro);
    for s in &plan.skipped {
        crate::errln!("μ_m = {}: no proposal: {}", s.mu_m, s.why);
    }
    if plan.points.is_empty() {
        bail!("nothing to propose for campaign `{}` ({} steady rows)", campaign.name, an.data.len());
    }
    let text = std::fs::read_to_string(&a.campaign_file)?;
    let n = (1..).find(|k| !text.contains(&format!("name = \"refine-{k}\""))).unwrap_or(1);
    let block = crate::fit::refine::block_text(&plan, &format!("refine-{n}"));
    if a.dry_run {
        crate::out!("{block}")?;
        return Ok(0);
    }
    // Check that the grown file still loads before replacing the original.
    let grown = format!("{}{}{block}", text, if text.ends_with('\n') { "" } else { "\n" });
    let tmp = a.campaign_file.with_extension("toml.refine.tmp");
    std::fs::write(&tmp, &grown).with_context(|| format!("cannot write {}", tmp.display()))?;
    if let Err(e) = crate::campaign::load(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        bail!("the proposed block does not load ({e}); {} unchanged", a.campaign_file.display());
    }
    std::fs::rename(&tmp, &a.campaign_file)?;
    crate::errln!("appended block `refine-{n}` ({} points) to {}", plan.points.len(), a.campaign_file.display());
    crate::out!("{block}")?;
    Ok(0)
}

//! Stage `neighbours`: rebuild the pair list on the skin criterion
//! ([`crate::neighbours::Skin::needs_rebuild`]); every [`SORT_EVERY_BUILDS`]
//! builds the mobile spheres are first renumbered in spatial order.

use super::{StepCtx, World};
use crate::finder::Neighbours;
use crate::neighbours::PairFinder;
use crate::params::Params;

/// Spatial sorting of the mobile spheres happens at every this many neighbour
/// rebuilds (in steady shear a rebuild comes every ~0.03 strain, a few
/// thousand steps, so the order is renewed every ~0.3 strain; sorting costs
/// O(N log N)).
pub const SORT_EVERY_BUILDS: u64 = 10;

/// Side of the cubes of the spatial sort, in units of a.
pub const SORT_CELL: f64 = 3.0;

pub(super) fn run(w: &mut World, cx: &mut StepCtx) {
    if w.skin.needs_rebuild(w.parts, w.cell, w.params.skin, 2.0 * cx.r_max + cx.reach) {
        if w.skin.builds % SORT_EVERY_BUILDS == 0 {
            sort_spatially(w);
        }
        let sc = &mut *w.scratch;
        w.finder.find(w.parts, w.cell, cx.reach, &mut sc.keys);
        w.pairs.rebuild(&sc.keys);
        sc.stage.pairs_changed();
        w.skin.record(w.parts, w.cell);
    }
}

/// The neighbour reach (surface gap below which the finder lists every
/// pair) and the cutoff of the pair stage (gap beyond which a listed pair
/// is not lubricated), both in a; see [`crate::Simulation::lubrication`].
pub fn lubrication(finder: &Neighbours, params: &Params) -> (f64, f64) {
    match finder {
        Neighbours::CellList(_) => (params.lub_cutoff + params.skin, params.lub_cutoff),
        Neighbours::Delaunay(d) => (d.config.sure_gap + params.skin, f64::INFINITY),
    }
}

/// Renumbers the mobile spheres in the order of a grid of cubes of side
/// [`SORT_CELL`] (y, then z, then x), so that neighbours sit close in memory:
/// without it the cost per particle-step grew 1.5× from N = 1000 to 20 000
/// (cache misses on the second body of each pair). Deterministic: ties keep
/// the old order, and the pair histories follow the renumbering.
fn sort_spatially(w: &mut World) {
    let n = w.n_mobile;
    let y0 = w.cell.y_bottom;
    let key = |x: &crate::state::V3| {
        let c = |v: f64| (v / SORT_CELL).floor() as i64;
        (c(x.y - y0), c(x.z), c(x.x))
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&k| (key(&w.parts.pos[k]), k));
    if order.iter().enumerate().all(|(k, &o)| k == o) {
        return;
    }
    let mut new_of_old = vec![0u32; n];
    for (k, &o) in order.iter().enumerate() {
        new_of_old[o] = k as u32;
    }
    w.parts.permute_prefix(&order);
    w.pairs.renumber(&new_of_old);
    w.finder.renumber(&new_of_old);
    if let Some(net) = w.scratch.fluid.net.as_mut() {
        net.renumber(&new_of_old);
    }
}

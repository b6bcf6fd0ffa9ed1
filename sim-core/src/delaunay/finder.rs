//! [`DelaunayFinder`]: the triangulation's edges behind the [`PairFinder`] seam.
//!
//! **Pairs.** The edges between bodies of the periodic regular triangulation
//! (ghost edges mapped to their bodies, (i, j) with i < j, sorted, unique, no
//! plate–plate pair and no self-image pair, as the cell list gives them), ∪
//! the pairs with surface gap below the `reach` of the call (at least
//! `sure_gap`). The simulation calls it with `reach` = `sure_gap` + skin on the
//! skin criterion of [`Skin`], so that every pair with a gap below `sure_gap`
//! is listed at every step between calls (`crate::sim`).
//!
//! **Rebuild policy.** A pair's edge status changes only when the spheres
//! around it move relative to one another. The triangulation is rebuilt at the
//! first call, when the number of bodies changes, every `max_calls` calls, and
//! when [`Skin::needs_rebuild`] says that some pair at centre distance up to the
//! longest edge (2 r_max + the largest edge gap) may have changed its
//! separation by `tolerance` relative to the mean shear since the build (the
//! bound of the cell list's skin, which subtracts the affine shear, so steady
//! shear alone does not force rebuilds). Between rebuilds the pairs that carry
//! the force stay exact: pairs with gap < `sure_gap` are listed on every call
//! (0.75a, below the 2(√2 − 1)a ≈ 0.83a under which every pair of equal
//! spheres is an edge; the smallest non-edge gap measured with 5 %
//! polydispersity is 0.79a). What is stale between rebuilds is
//! measured by [`DelaunayFinder::stale`].
//!
//! Defaults: `tolerance` = 0.3a, `max_calls` = 50. Sheared at φ = 0.45,
//! N = 5000 (affine shear plus a non-affine velocity of 0.4 a γ̇, the finder
//! called on the cell list's skin criterion with skin 0.1a, about every 0.018
//! strain; `examples/delaunay_rate.rs -- policy`), it triangulates about every
//! third call; the edges of a fresh triangulation missing from the listed
//! pairs are 1.2 % on average (0.25 % of Σ a/h, h floored at 0.1a), 2.3 % at
//! worst (0.52 %). With `tolerance` = 0.1a it triangulates at every call and
//! the stale share is 0.6 % (0.13 %), at about three times the cost.
//!
//! If a triangulation fails (non-finite input, or a cell too small for its ghost
//! band) the finder lists the cell list's pairs within `reach` for that call,
//! counts it in [`Counters::failures`] and keeps the error in
//! [`DelaunayFinder::last_error`].

use super::periodic::{Periodic, DEFAULT_PAD};
use super::DelaunayError;
use crate::neighbours::{CellList, PairFinder, Skin};
use crate::state::{Cell, Kind, Particles};
use serde::{Deserialize, Serialize};

/// Tuning of the finder (lengths in units of a).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DelaunayConfig {
    /// Pairs with a gap below this are listed whatever the triangulation says.
    pub sure_gap: f64,
    /// Relative displacement of a pair that triggers a rebuild.
    pub tolerance: f64,
    /// Rebuild at least every this many calls.
    pub max_calls: u32,
    /// Initial ghost band.
    pub pad: f64,
}

impl Default for DelaunayConfig {
    fn default() -> Self {
        DelaunayConfig { sure_gap: 0.75, tolerance: 0.3, max_calls: 50, pad: DEFAULT_PAD }
    }
}

/// Counters of the finder. `pad` steers the next triangulation's ghost band
/// (checkpointed with the finder, so that a restored run triangulates alike).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Calls of `find`.
    pub calls: u64,
    /// Triangulations built.
    pub builds: u64,
    /// Triangulations computed, counting the rebuilds of a growing ghost band.
    pub attempts: u64,
    /// Triangulations that failed (the call used the cell list).
    pub failures: u64,
    /// Pairs of the last triangulation.
    pub edges: usize,
    /// 2 × edges / bodies whose stars are complete (mobile bodies with plates).
    pub edges_per_sphere: f64,
    /// Largest surface gap of an edge of the last triangulation (a).
    pub largest_gap: f64,
    /// Ghost band of the last triangulation (a).
    pub pad: f64,
    /// Edges of the last triangulation that join a body to an image of the
    /// other that is not the minimum image [`Cell::delta`] gives (the laws
    /// would see the wrong separation; happens only in cells narrower than
    /// about twice the longest edge).
    pub not_minimum_image: usize,
}

/// Edges of a fresh triangulation missing from a pair set.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stale {
    /// Edges of the fresh triangulation.
    pub fresh: usize,
    /// Of those, missing from the pair set.
    pub missing: usize,
    /// Σ a/h of the missing edges over Σ a/h of all fresh edges (h floored at 0.1a).
    pub share_of_a_over_h: f64,
}

/// Neighbour finder listing the regular triangulation's edges (module docs).
///
/// Serialisable: the edges, the rebuild policy's state (`skin`, `since`) and
/// the counters decide the pairs of later calls, so they are part of a
/// simulation's checkpoint; the cell list and the near pairs are scratch.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct DelaunayFinder {
    /// Tuning.
    pub config: DelaunayConfig,
    /// Counters.
    pub counters: Counters,
    /// Error of the last failed triangulation.
    pub last_error: Option<DelaunayError>,
    edges: Vec<(u32, u32)>,
    skin: Skin,
    since: u32,
    #[serde(skip)]
    cells: CellList,
    #[serde(skip)]
    near: Vec<(u32, u32)>,
    /// Keep the last triangulation ([`DelaunayFinder::triangulation`]; the fluid
    /// stage's pores). Scratch: not checkpointed.
    #[serde(skip)]
    pub keep: bool,
    #[serde(skip)]
    last: Option<Periodic>,
}

/// Surface gap of pair (i, j) (minimum image).
fn gap(p: &Particles, cell: &Cell, i: u32, j: u32) -> f64 {
    let (i, j) = (i as usize, j as usize);
    cell.delta(&p.pos[i], &p.pos[j]).norm() - p.radius[i] - p.radius[j]
}

/// The body pairs of a fresh periodic triangulation of `p` in `cell`.
pub fn triangulation_pairs(p: &Particles, cell: &Cell, pad: f64) -> Result<(Vec<(u32, u32)>, Periodic), DelaunayError> {
    let (pairs, per, _) = triangulation_edges(p, cell, pad)?;
    Ok((pairs, per))
}

/// [`triangulation_pairs`] and the checked edges (vertex ids) they come from.
fn triangulation_edges(
    p: &Particles,
    cell: &Cell,
    pad: f64,
) -> Result<(Vec<(u32, u32)>, Periodic, Vec<(u32, u32)>), DelaunayError> {
    let checked: Vec<bool> = p.kind.iter().map(|&k| cell.periodic_y() || k == Kind::Mobile).collect();
    let per = Periodic::build(&p.pos, &p.radius, &checked, cell, pad)?;
    let edges = per.checked_edge_list(&checked);
    let mut pairs = per.body_pairs_of(&edges);
    pairs.retain(|&(i, j)| p.kind[i as usize] == Kind::Mobile || p.kind[j as usize] == Kind::Mobile);
    Ok((pairs, per, edges))
}

/// Number of checked edges whose length differs from the minimum-image
/// distance of their bodies (see [`Counters::not_minimum_image`]).
pub fn not_minimum_image(p: &Particles, cell: &Cell, per: &Periodic) -> usize {
    let checked: Vec<bool> = p.kind.iter().map(|&k| cell.periodic_y() || k == Kind::Mobile).collect();
    count_not_minimum_image(p, cell, per, &per.checked_edge_list(&checked))
}

fn count_not_minimum_image(p: &Particles, cell: &Cell, per: &Periodic, edges: &[(u32, u32)]) -> usize {
    edges
        .iter()
        .filter(|&&(u, v)| {
            let (a, b) = (per.tri.point(u), per.tri.point(v));
            let edge = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
            let (i, j) = (per.body[u as usize] as usize, per.body[v as usize] as usize);
            i != j && (edge - cell.delta(&p.pos[i], &p.pos[j]).norm()).abs() > 1e-9 * (1.0 + edge)
        })
        .count()
}

impl DelaunayFinder {
    /// A finder with the given tuning.
    pub fn new(config: DelaunayConfig) -> DelaunayFinder {
        DelaunayFinder { config, ..Default::default() }
    }

    /// Triangulates now and records the state for the rebuild policy.
    pub fn rebuild(&mut self, p: &Particles, cell: &Cell) -> Result<(), DelaunayError> {
        // The band that passed last time is reused; every 10th build starts from the
        // configured one again, so that the band can shrink as the packing densifies.
        let pad = if self.counters.pad > 0.0 && !self.counters.builds.is_multiple_of(10) {
            self.counters.pad
        } else {
            self.config.pad
        };
        let (pairs, per, edges) = triangulation_edges(p, cell, pad)?;
        let stars = p.kind.iter().filter(|&&k| cell.periodic_y() || k == Kind::Mobile).count().max(1);
        self.counters.builds += 1;
        self.counters.attempts += per.attempts as u64;
        self.counters.edges = pairs.len();
        self.counters.edges_per_sphere = 2.0 * pairs.len() as f64 / stars as f64;
        self.counters.largest_gap = pairs.iter().map(|&(i, j)| gap(p, cell, i, j)).fold(0.0, f64::max);
        self.counters.pad = per.pad;
        self.counters.not_minimum_image = count_not_minimum_image(p, cell, &per, &edges);
        self.edges = pairs;
        self.skin.record(p, cell);
        self.since = 0;
        self.last = self.keep.then_some(per);
        Ok(())
    }

    /// The last triangulation, when [`DelaunayFinder::keep`] was set at its build.
    pub fn triangulation(&self) -> Option<&Periodic> {
        self.last.as_ref()
    }

    /// The pairs of the last triangulation.
    pub fn edges(&self) -> &[(u32, u32)] {
        &self.edges
    }

    /// Follows a renumbering of the bodies (`new_of_old[k]` = new index of body
    /// k; bodies beyond its length keep theirs): the edges are mapped and
    /// re-sorted, the positions recorded at the last build are permuted alike.
    pub fn renumber(&mut self, new_of_old: &[u32]) {
        let map = |k: u32| new_of_old.get(k as usize).copied().unwrap_or(k);
        for e in &mut self.edges {
            let (i, j) = (map(e.0), map(e.1));
            *e = (i.min(j), i.max(j));
        }
        self.edges.sort_unstable();
        if self.skin.reference.len() >= new_of_old.len() {
            let old = self.skin.reference[..new_of_old.len()].to_vec();
            for (k, &n) in new_of_old.iter().enumerate() {
                self.skin.reference[n as usize] = old[k];
            }
        }
    }

    fn needs_rebuild(&self, p: &Particles, cell: &Cell) -> bool {
        if self.edges.is_empty() || self.skin.reference.len() != p.len() || self.since >= self.config.max_calls {
            return true;
        }
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let tol = self.config.tolerance;
        self.skin.needs_rebuild(p, cell, tol, 2.0 * r_max + self.counters.largest_gap + tol)
    }

    /// Edges of a fresh triangulation of `p` missing from `current` (sorted),
    /// and their share of Σ a/h (h floored at 0.1a).
    pub fn stale(&self, p: &Particles, cell: &Cell, current: &[(u32, u32)]) -> Result<Stale, DelaunayError> {
        let (fresh, _) = triangulation_pairs(p, cell, self.config.pad)?;
        let weight = |&(i, j): &(u32, u32)| 1.0 / gap(p, cell, i, j).max(0.1);
        let total: f64 = fresh.iter().map(weight).sum();
        let missing: Vec<_> = fresh.iter().filter(|q| current.binary_search(q).is_err()).collect();
        let lost: f64 = missing.iter().map(|q| weight(q)).sum();
        Ok(Stale {
            fresh: fresh.len(),
            missing: missing.len(),
            share_of_a_over_h: if total > 0.0 { lost / total } else { 0.0 },
        })
    }
}

impl PairFinder for DelaunayFinder {
    fn find(&mut self, p: &Particles, cell: &Cell, reach: f64, out: &mut Vec<(u32, u32)>) {
        self.counters.calls += 1;
        self.since += 1;
        if self.needs_rebuild(p, cell) {
            if let Err(e) = self.rebuild(p, cell) {
                self.counters.failures += 1;
                self.last_error = Some(e);
                self.edges.clear();
                self.cells.find(p, cell, reach, out);
                return;
            }
        }
        self.cells.find(p, cell, reach.max(self.config.sure_gap), &mut self.near);
        out.clear();
        out.reserve(self.edges.len() + self.near.len());
        let (mut a, mut b) = (self.edges.iter().peekable(), self.near.iter().peekable());
        loop {
            let next = match (a.peek(), b.peek()) {
                (Some(&&x), Some(&&y)) if x < y => {
                    a.next();
                    x
                }
                (Some(&&x), Some(&&y)) if y < x => {
                    b.next();
                    y
                }
                (Some(&&x), Some(_)) => {
                    a.next();
                    b.next();
                    x
                }
                (Some(&&x), None) => {
                    a.next();
                    x
                }
                (None, Some(&&y)) => {
                    b.next();
                    y
                }
                (None, None) => break,
            };
            if p.kind[next.0 as usize] == Kind::Mobile || p.kind[next.1 as usize] == Kind::Mobile {
                out.push(next);
            }
        }
    }
}

//! The seam of the neighbour stage: the `neighbours` parameter chooses the
//! finder ([`Neighbours`]: the cell list of [`crate::neighbours`] or the
//! Delaunay graph of [`crate::delaunay`]), both behind
//! [`crate::neighbours::PairFinder`].

use crate::delaunay::{DelaunayConfig, DelaunayFinder};
use crate::neighbours::{CellList, PairFinder};
use crate::params::NeighbourKind;
use crate::state::{Cell, Particles};
use serde::{Deserialize, Serialize};

/// The swappable neighbour method (enum dispatch), chosen by the `neighbours`
/// parameter. Part of a simulation's checkpointed state: the Delaunay finder
/// carries its edges and rebuild policy between calls (the cell list nothing).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Neighbours {
    /// Linked cells rebuilt on the skin criterion.
    CellList(CellList),
    /// The regular triangulation's edges ∪ the pairs within the reach
    /// ([`crate::delaunay::finder`]).
    Delaunay(Box<DelaunayFinder>),
}

impl Neighbours {
    /// The finder of `kind` (the Delaunay finder with its default tuning).
    pub fn of(kind: NeighbourKind) -> Neighbours {
        match kind {
            NeighbourKind::Cutoff => Neighbours::CellList(CellList::default()),
            NeighbourKind::Delaunay => Neighbours::Delaunay(Box::new(DelaunayFinder::new(DelaunayConfig::default()))),
        }
    }

    /// Follows a renumbering of the bodies (see [`DelaunayFinder::renumber`]).
    pub fn renumber(&mut self, new_of_old: &[u32]) {
        if let Neighbours::Delaunay(d) = self {
            d.renumber(new_of_old);
        }
    }

    /// The Delaunay finder, if it is the one in use.
    pub fn delaunay(&self) -> Option<&DelaunayFinder> {
        match self {
            Neighbours::Delaunay(d) => Some(d),
            Neighbours::CellList(_) => None,
        }
    }
}

impl Default for Neighbours {
    fn default() -> Self {
        Neighbours::CellList(CellList::default())
    }
}

impl PairFinder for Neighbours {
    fn find(&mut self, p: &Particles, cell: &Cell, reach: f64, out: &mut Vec<(u32, u32)>) {
        match self {
            Neighbours::CellList(c) => c.find(p, cell, reach, out),
            Neighbours::Delaunay(d) => d.find(p, cell, reach, out),
        }
    }
}

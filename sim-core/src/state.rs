//! Simulation state as plain data: particles in struct-of-arrays, the cell, and
//! the pair store with its histories.
//!
//! Layout of the particle arrays: indices `0..n_mobile` are the mobile
//! spheres, then the bottom plate's spheres, then the top plate's. Plate
//! spheres are rigid bodies with prescribed velocities (they never integrate
//! forces); the force the suspension exerts on them is what the wall
//! tractions and the servo read.

use crate::laws::{PairHistory, PairShape};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// 3-vector of f64 used throughout.
pub type V3 = Vector3<f64>;

/// What a body is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    /// Integrated by Newton's equations (Eq. 1).
    Mobile,
    /// Sphere of the bottom rough plate (moves with velocity −V/2 in x).
    Bottom,
    /// Sphere of the top rough plate (moves with velocity +V/2 in x).
    Top,
}

/// Particle state, struct-of-arrays. Units: a = η = γ̇ = 1 (see [`crate::params`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Centre positions; x and z are wrapped into [0, L).
    pub pos: Vec<V3>,
    /// Translational velocities (at the half step, leapfrog).
    pub vel: Vec<V3>,
    /// Angular velocities (at the half step).
    pub spin: Vec<V3>,
    /// Force accumulator of the current step.
    pub force: Vec<V3>,
    /// Torque accumulator of the current step.
    pub torque: Vec<V3>,
    /// Radii.
    pub radius: Vec<f64>,
    /// 1/m for mobile spheres, 0 for plate spheres.
    pub inv_mass: Vec<f64>,
    /// 1/I (I = 2/5 m r²) for mobile spheres, 0 for plate spheres.
    pub inv_inertia: Vec<f64>,
    /// Body kind.
    pub kind: Vec<Kind>,
}

impl Particles {
    /// Number of bodies (mobile and plate).
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no bodies.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Appends one body at rest.
    pub fn push(&mut self, pos: V3, radius: f64, density: f64, kind: Kind) {
        let m = 4.0 / 3.0 * std::f64::consts::PI * density * radius.powi(3);
        let i = 0.4 * m * radius * radius;
        let mobile = kind == Kind::Mobile;
        self.pos.push(pos);
        self.vel.push(V3::zeros());
        self.spin.push(V3::zeros());
        self.force.push(V3::zeros());
        self.torque.push(V3::zeros());
        self.radius.push(radius);
        self.inv_mass.push(if mobile { 1.0 / m } else { 0.0 });
        self.inv_inertia.push(if mobile { 1.0 / i } else { 0.0 });
        self.kind.push(kind);
    }
}

impl Particles {
    /// Reorders the first `order.len()` bodies: new body k is old body
    /// `order[k]`. Used for spatial sorting (memory locality of the pair loop).
    pub fn permute_prefix(&mut self, order: &[usize]) {
        fn apply<T: Clone>(v: &mut [T], order: &[usize]) {
            let old: Vec<T> = v[..order.len()].to_vec();
            for (k, &o) in order.iter().enumerate() {
                v[k] = old[o].clone();
            }
        }
        apply(&mut self.pos, order);
        apply(&mut self.vel, order);
        apply(&mut self.spin, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.radius, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.kind, order);
    }
}

/// The cell: periodic in x (flow) and z (vorticity), bounded in y by the plates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Period in x.
    pub lx: f64,
    /// Period in z.
    pub lz: f64,
    /// y of the bottom plate's reference plane (mean centre height of its spheres).
    pub y_bottom: f64,
    /// y of the top plate's reference plane.
    pub y_top: f64,
}

impl Cell {
    /// Distance between the plates' reference planes.
    pub fn gap(&self) -> f64 {
        self.y_top - self.y_bottom
    }

    /// Area of one plate, L_x L_z.
    pub fn area(&self) -> f64 {
        self.lx * self.lz
    }

    /// Minimum-image separation x_j − x_i in the periodic directions. Both
    /// positions are wrapped into [0, L), so one correction suffices (a branch
    /// instead of `round`, which is a libm call and showed at 5 % in profiles).
    #[inline]
    pub fn delta(&self, xi: &V3, xj: &V3) -> V3 {
        let mut d = xj - xi;
        d.x = min_image(d.x, self.lx);
        d.z = min_image(d.z, self.lz);
        d
    }

    /// Wraps a position into the primary cell in x and z.
    #[inline]
    pub fn wrap(&self, p: &mut V3) {
        p.x -= self.lx * (p.x / self.lx).floor();
        p.z -= self.lz * (p.z / self.lz).floor();
    }
}

/// Minimum image of a separation `d` with |d| < 2L along a period L.
#[inline]
fn min_image(d: f64, l: f64) -> f64 {
    let h = 0.5 * l;
    if d > h {
        d - l
    } else if d < -h {
        d + l
    } else {
        d
    }
}

/// One entry of the pair store: a pair (i < j) within the neighbour reach and its history.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Pair {
    /// Lower index.
    pub i: u32,
    /// Higher index.
    pub j: u32,
    /// History of the laws (film gap, tangential spring …).
    pub hist: PairHistory,
    /// Radius-only constants of the laws, filled by the pair stage on first
    /// use. A cache: not serialised (a restored store refills it with the
    /// same values) and ignored by `==`.
    #[serde(skip)]
    pub shape: PairShape,
}

impl PartialEq for Pair {
    fn eq(&self, other: &Self) -> bool {
        self.i == other.i && self.j == other.j && self.hist == other.hist
    }
}

/// The pair store: sorted by (i, j), rebuilt by the neighbour stage; histories
/// of pairs present before and after a rebuild are carried over (merge on the
/// sorted keys, so the order, and hence the summation order, is canonical).
/// Swapping i and j never happens: i < j always.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairStore {
    /// Pairs sorted by (i, j).
    pub pairs: Vec<Pair>,
}

impl PairStore {
    /// Renumbers the bodies of every pair through `new_of_old` (bodies not
    /// renumbered map to themselves), keeping i < j: a swapped pair negates
    /// the vectors of its history that point from 1 to 2 or act on 1
    /// (`PairHistory::swap`). The store is then re-sorted.
    pub fn renumber(&mut self, new_of_old: &[u32]) {
        let map = |k: u32| new_of_old.get(k as usize).copied().unwrap_or(k);
        for p in &mut self.pairs {
            let (i, j) = (map(p.i), map(p.j));
            if i < j {
                (p.i, p.j) = (i, j);
            } else {
                (p.i, p.j) = (j, i);
                p.hist.swap();
            }
        }
        self.pairs.sort_by_key(|p| (p.i, p.j));
    }

    /// Replaces the pair set by `keys` (sorted, unique, i < j), keeping the
    /// histories of pairs already present.
    pub fn rebuild(&mut self, keys: &[(u32, u32)]) {
        let old = std::mem::take(&mut self.pairs);
        let mut it = old.into_iter().peekable();
        let mut out = Vec::with_capacity(keys.len());
        for &(i, j) in keys {
            while let Some(p) = it.peek() {
                if (p.i, p.j) < (i, j) {
                    it.next();
                } else {
                    break;
                }
            }
            let hist = match it.peek() {
                Some(p) if (p.i, p.j) == (i, j) => it.next().map(|p| p.hist).unwrap_or_else(PairHistory::new),
                _ => PairHistory::new(),
            };
            out.push(Pair { i, j, hist, shape: PairShape::UNSET });
        }
        self.pairs = out;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rebuild_keeps_histories_of_surviving_pairs() {
        let mut s = PairStore::default();
        s.rebuild(&[(0, 1), (0, 2), (3, 4)]);
        s.pairs[0].hist.u = 0.5;
        s.pairs[2].hist.u = 0.7;
        s.rebuild(&[(0, 1), (1, 2), (3, 4), (5, 6)]);
        let keys: Vec<_> = s.pairs.iter().map(|p| (p.i, p.j)).collect();
        assert_eq!(keys, vec![(0, 1), (1, 2), (3, 4), (5, 6)]);
        assert_eq!(s.pairs[0].hist.u, 0.5);
        assert_eq!(s.pairs[2].hist.u, 0.7);
        assert_eq!(s.pairs[1].hist, PairHistory::new());
    }

    #[test]
    fn renumbering_keeps_histories_and_swaps_their_vectors() {
        let mut s = PairStore::default();
        s.rebuild(&[(0, 1), (1, 2), (2, 5)]);
        s.pairs[0].hist.fs_contact = V3::new(1.0, 0.0, 0.0);
        s.pairs[0].hist.n_prev = V3::new(0.0, 1.0, 0.0);
        s.pairs[0].hist.u = 0.3;
        s.pairs[2].hist.u = 0.9;
        // 0 ↔ 2 exchanged, 1 stays; 5 is beyond the map (a plate sphere).
        s.renumber(&[2, 1, 0]);
        let keys: Vec<_> = s.pairs.iter().map(|p| (p.i, p.j)).collect();
        assert_eq!(keys, vec![(0, 1), (0, 5), (1, 2)]);
        let swapped = &s.pairs[2].hist; // old (0, 1) is now (2, 1) → (1, 2), swapped
        assert_eq!(swapped.u, 0.3);
        assert_eq!(swapped.fs_contact, V3::new(-1.0, 0.0, 0.0));
        assert_eq!(swapped.n_prev, V3::new(0.0, -1.0, 0.0));
        assert_eq!(s.pairs[1].hist.u, 0.9); // old (2, 5) → (0, 5), not swapped
    }

    #[test]
    fn minimum_image() {
        let c = Cell { lx: 10.0, lz: 8.0, y_bottom: 0.0, y_top: 5.0 };
        let d = c.delta(&V3::new(9.5, 1.0, 0.5), &V3::new(0.5, 2.0, 7.5));
        assert!((d - V3::new(1.0, 1.0, -1.0)).norm() < 1e-12);
    }
}

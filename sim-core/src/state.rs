//! Simulation state as plain data: particles in struct-of-arrays and the
//! cell (the pair store is the pair stage's, [`crate::pairs::PairStore`]).
//!
//! Layout of the particle arrays: indices `0..n_mobile` are the mobile
//! spheres, then the bottom plate's spheres, then the top plate's. Plate
//! spheres are rigid bodies with prescribed velocities (they never integrate
//! forces); the force the suspension exerts on them is what the wall
//! tractions and the servo read.

use crate::real::{r3, sub, v3, Real, R3};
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

/// The cell's geometry: periodic in x (flow) and z (vorticity); in y (gradient)
/// either bounded by the plates or periodic (`periodic_y`, then `y_bottom` = 0 and
/// `y_top` = L_y, the period in y) with the sheared images of `shift`. Which one is
/// the boundary's decision ([`crate::boundary::Boundary::prepare`] builds the cell).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "CellLayout", into = "CellLayout")]
pub struct Cell {
    /// Period in x.
    pub lx: f64,
    /// Period in z.
    pub lz: f64,
    /// y of the bottom plate's reference plane (mean centre height of its spheres); 0 when periodic in y.
    pub y_bottom: f64,
    /// y of the top plate's reference plane; L_y when periodic in y.
    pub y_top: f64,
    /// Periodic in y (the Lees–Edwards images); false between plates.
    pub periodic_y: bool,
    /// The shift of the images one period up in y: zero, and never read, between plates.
    pub shift: LeShift,
}

/// The serialized layout of a [`Cell`] (checkpoints): the shift present exactly
/// when the cell is periodic in y, as checkpoints have always stored it.
#[derive(Clone, Serialize, Deserialize)]
struct CellLayout {
    lx: f64,
    lz: f64,
    y_bottom: f64,
    y_top: f64,
    le: Option<LeShift>,
}

impl From<CellLayout> for Cell {
    fn from(c: CellLayout) -> Cell {
        let CellLayout { lx, lz, y_bottom, y_top, le } = c;
        Cell { lx, lz, y_bottom, y_top, periodic_y: le.is_some(), shift: le.unwrap_or_default() }
    }
}

impl From<Cell> for CellLayout {
    fn from(c: Cell) -> CellLayout {
        let Cell { lx, lz, y_bottom, y_top, periodic_y, shift } = c;
        CellLayout { lx, lz, y_bottom, y_top, le: periodic_y.then_some(shift) }
    }
}

/// Lees–Edwards image convention (lab-frame velocities): the image of a body at
/// (x, y, z) one period up is at (x + δ, y + L_y, z) and moves with v + U x̂,
/// U = γ̇ L_y; one period down, (x − δ, y − L_y, z) with v − U x̂.
/// δ(t) = U t mod L_x, kept in [−L_x/2, L_x/2) so that one x correction of
/// the minimum image suffices.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LeShift {
    /// Offset δ of the image above, in [−L_x/2, L_x/2) (units of a).
    pub offset: f64,
    /// Velocity U = γ̇ L_y of the image above relative to the body (a γ̇); 0 before shear.
    pub velocity: f64,
    /// ∫U dt since shear started, not wrapped: the neighbour list's skin
    /// criterion reads how far δ moved since the last build from it.
    pub travelled: f64,
}

impl Cell {
    /// A cell bounded by plates at `y_bottom` and `y_top`.
    pub fn plates(lx: f64, lz: f64, y_bottom: f64, y_top: f64) -> Cell {
        Cell { lx, lz, y_bottom, y_top, periodic_y: false, shift: LeShift::default() }
    }

    /// A fully periodic Lees–Edwards cell [0, lx) × [0, ly) × [0, lz), not yet sheared (δ = U = 0).
    pub fn lees_edwards(lx: f64, ly: f64, lz: f64) -> Cell {
        Cell { lx, lz, y_bottom: 0.0, y_top: ly, periodic_y: true, shift: LeShift::default() }
    }

    /// Distance between the plates' reference planes (the period L_y for Lees–Edwards).
    pub fn gap(&self) -> f64 {
        self.y_top - self.y_bottom
    }

    /// Area of one plate, L_x L_z.
    pub fn area(&self) -> f64 {
        self.lx * self.lz
    }

    /// Volume L_x L_z (y_top − y_bottom).
    pub fn volume(&self) -> f64 {
        self.area() * self.gap()
    }

    /// Minimum-image separation x_j − x_i in the periodic directions
    /// ([`separation`]).
    #[inline]
    pub fn delta(&self, xi: &V3, xj: &V3) -> V3 {
        self.delta_shift(xi, xj).0
    }

    /// Minimum-image separation x_j − x_i and the velocity of j's image relative
    /// to j, which the relative velocity v_j − v_i of the pair must include:
    /// ∓U x̂ when the nearest image of j is one period below/above, else 0
    /// (always 0 with plates): [`separation`] on one pair.
    #[inline]
    pub fn delta_shift(&self, xi: &V3, xj: &V3) -> (V3, f64) {
        let (d, dv) = separation::<f64>(self, r3(xi), r3(xj));
        (v3(d), dv)
    }

    /// True when the cell is periodic in y (the sheared Lees–Edwards images).
    pub fn periodic_y(&self) -> bool {
        self.periodic_y
    }

    /// Wraps a position into the primary cell in x and z.
    #[inline]
    pub fn wrap(&self, p: &mut V3) {
        // x − L⌊x/L⌋, skipped when ⌊x/L⌋ = 0 (same bits: x − L·0 = x);
        // `floor` is a libm call on baseline x86-64 and showed at 1.3 %.
        let qx = p.x / self.lx;
        if !(0.0..1.0).contains(&qx) {
            p.x -= self.lx * qx.floor();
        }
        let qz = p.z / self.lz;
        if !(0.0..1.0).contains(&qz) {
            p.z -= self.lz * qz.floor();
        }
    }

    /// Lees–Edwards wrap in y of a moving body (no-op with plates): a body that
    /// left [0, L_y) through the top re-enters at the bottom with x − δ and
    /// v_x − U (through the bottom: y + L_y, x + δ, v_x + U), so that its
    /// peculiar velocity v − γ̇ y x̂ is continuous. Call [`Cell::wrap`] after it.
    #[inline]
    pub fn wrap_y(&self, p: &mut V3, v: &mut V3) {
        if self.periodic_y {
            let (le, ly) = (&self.shift, self.gap());
            if p.y >= ly {
                p.y -= ly;
                p.x -= le.offset;
                v.x -= le.velocity;
            } else if p.y < 0.0 {
                p.y += ly;
                p.x += le.offset;
                v.x += le.velocity;
            }
            // y = −tiny gives y + L_y = L_y after rounding: keep y < L_y.
            if p.y >= ly {
                p.y = 0.0;
            }
        }
    }

    /// Advances the Lees–Edwards shift by one step: δ += U dt (wrapped into
    /// [−L_x/2, L_x/2)), `travelled` += U dt. No-op with plates.
    pub fn advance_shift(&mut self, dt: f64) {
        let lx = self.lx;
        if self.periodic_y {
            let le = &mut self.shift;
            let step = le.velocity * dt;
            le.travelled += step;
            let o = le.offset + step;
            le.offset = o - lx * (o / lx + 0.5).floor();
        }
    }
}

/// The minimum image, once for every caller (one pair in `f64`, or one pair
/// per lane in the pair stage): x_j − x_i with, in a Lees–Edwards cell, the y
/// image first (x shifted by ∓δ), then x and z, and the velocity of j's image
/// relative to j in x (∓U where the y image is one period down/up, else 0).
/// Branches are selects. Both positions are wrapped into [0, L), so one
/// correction per direction suffices (a select instead of `round`, which is
/// a libm call and showed at 5 % in profiles).
#[inline(always)]
pub(crate) fn separation<V: Real>(cell: &Cell, xi: R3<V>, xj: R3<V>) -> (R3<V>, V) {
    let c = V::splat;
    let [mut dx, mut dy, dz] = sub(xj, xi);
    let mut shift = c(0.0);
    if cell.periodic_y {
        let (le, ly) = (&cell.shift, cell.gap());
        let up = dy.gt(c(0.5 * ly));
        let dn = V::and(dy.lt(c(-0.5 * ly)), V::not(up));
        dy = V::sel(up, dy - c(ly), V::sel(dn, dy + c(ly), dy));
        dx = V::sel(up, dx - c(le.offset), V::sel(dn, dx + c(le.offset), dx));
        shift = V::sel(up, c(-le.velocity), V::sel(dn, c(le.velocity), shift));
    }
    // |dx| < 1.5 L_x here (|δ| ≤ L_x/2): one correction still suffices.
    ([min_image(dx, cell.lx), dy, min_image(dz, cell.lz)], shift)
}

/// Minimum image of a separation `d` with |d| < 2L along a period L:
/// d − L above L/2, d + L below −L/2.
#[inline(always)]
pub(crate) fn min_image<V: Real>(d: V, l: f64) -> V {
    let h = 0.5 * l;
    V::sel(d.gt(V::splat(h)), d - V::splat(l), V::sel(d.lt(V::splat(-h)), d + V::splat(l), d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_image() {
        let c = Cell::plates(10.0, 8.0, 0.0, 5.0);
        let d = c.delta(&V3::new(9.5, 1.0, 0.5), &V3::new(0.5, 2.0, 7.5));
        assert!((d - V3::new(1.0, 1.0, -1.0)).norm() < 1e-12);
    }

    fn sheared(offset: f64) -> Cell {
        let mut c = Cell::lees_edwards(10.0, 6.0, 8.0);
        c.shift = LeShift { offset, velocity: 6.0, travelled: 0.0 };
        c
    }

    #[test]
    fn lees_edwards_minimum_image_shifts_x_and_velocity_across_y() {
        let c = sheared(3.0);
        // j near the top, i near the bottom: j's nearest image is one period
        // down, at (x − δ, y − L_y), moving at v − U.
        let (d, dv) = c.delta_shift(&V3::new(2.0, 0.5, 1.0), &V3::new(5.5, 5.8, 1.0));
        assert!((d - V3::new(0.5, -0.7, 0.0)).norm() < 1e-12, "{d}");
        assert_eq!(dv, -6.0);
        let (d2, dv2) = c.delta_shift(&V3::new(5.5, 5.8, 1.0), &V3::new(2.0, 0.5, 1.0));
        assert!((d2 + d).norm() < 1e-12 && dv2 == 6.0);
        // Offsets near ±L_x/2 combined with the x period.
        let c = sheared(-4.9);
        let (d, _) = c.delta_shift(&V3::new(9.8, 0.2, 1.0), &V3::new(5.0, 5.9, 1.0));
        assert!((d - V3::new(0.1, -0.3, 0.0)).norm() < 1e-12, "{d}");
        // Interior pairs see no shift.
        assert_eq!(c.delta_shift(&V3::new(1.0, 2.0, 1.0), &V3::new(2.0, 3.0, 1.0)), (V3::new(1.0, 1.0, 0.0), 0.0));
    }

    #[test]
    fn lees_edwards_wrap_keeps_the_peculiar_velocity() {
        let c = sheared(3.0);
        let (mut x, mut v) = (V3::new(1.0, 6.1, 1.0), V3::new(3.2, 0.1, 0.0));
        let peculiar = v.x - x.y; // γ̇ = 1
        c.wrap_y(&mut x, &mut v);
        c.wrap(&mut x);
        assert!((x - V3::new(8.0, 0.1, 1.0)).norm() < 1e-12, "{x}");
        assert!((v.x - x.y - peculiar).abs() < 1e-12);
        let mut c = sheared(4.0);
        c.advance_shift(0.25); // δ = 4 + 1.5 → wraps to −4.5
        let le = c.shift;
        assert!((le.offset + 4.5).abs() < 1e-12 && (le.travelled - 1.5).abs() < 1e-12);
    }
}

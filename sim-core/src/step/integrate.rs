//! Stage `integrate`: the leapfrog of the mobile spheres inside the
//! boundary's kinematics ([`crate::boundary::Boundary::drift`]: plates moved
//! after it, a Lees–Edwards cell scaled and shifted before it).

use super::{StepCtx, World};
use crate::state::{Cell, Particles};

pub(super) fn run(w: &mut World, _cx: &mut StepCtx) {
    w.boundary.drift(w.parts, w.cell, w.n_mobile, w.dt, integrate);
}

/// Leapfrog (kick then drift) for the mobile spheres `0..n_mobile`;
/// a sphere leaving a Lees–Edwards cell in y re-enters shifted ([`Cell::wrap_y`]).
pub fn integrate(parts: &mut Particles, cell: &Cell, n_mobile: usize, dt: f64) {
    for k in 0..n_mobile {
        let f = parts.force[k];
        let t = parts.torque[k];
        let (im, ii) = (parts.inv_mass[k], parts.inv_inertia[k]);
        parts.vel[k] += f * (im * dt);
        parts.spin[k] += t * (ii * dt);
        let v = parts.vel[k];
        let x = &mut parts.pos[k];
        *x += v * dt;
        cell.wrap_y(x, &mut parts.vel[k]);
        cell.wrap(x);
    }
}

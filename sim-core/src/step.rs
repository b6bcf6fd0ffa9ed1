//! One time step as an ordered list of named stages, each timed
//! (`Simulation::step` runs them in this order):
//!
//! 1. `neighbours` — rebuild the pair list when some body moved more than
//!    skin/2 ([`crate::neighbours`], merged into [`crate::pairs::PairStore`]);
//! 2. `pair_forces` — the laws on every listed pair within the cutoff, forces
//!    and torques accumulated in list order, plus the virial sums on sampling
//!    steps ([`crate::pairs::pair_forces`]);
//! 3. `boundary` — wall tractions, servo, plate velocities ([`crate::boundary`]);
//! 4. `observe` — on sampling steps, complete the sample (stresses, φ, γ̇; [`crate::measure`]);
//! 5. `integrate` — leapfrog for the mobile spheres (Eq. 1, [`integrate`]), plates moved kinematically.
//!
//! Forces at step n use positions x(t_n) and velocities v(t_n − dt/2).

use crate::state::{Cell, Particles};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Names of the stages, in order.
pub const STAGES: [&str; 5] = ["neighbours", "pair_forces", "boundary", "observe", "integrate"];

/// Accumulated wall-clock time per stage.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timers {
    /// Seconds per stage, indexed like [`STAGES`].
    pub seconds: [f64; 5],
}

impl Timers {
    /// Adds the time since `t0` to stage `k` and returns now.
    #[inline]
    pub fn stamp(&mut self, k: usize, t0: Instant) -> Instant {
        let now = Instant::now();
        self.seconds[k] += (now - t0).as_secs_f64();
        now
    }
}

/// Stage 5: leapfrog (kick then drift) for the mobile spheres `0..n_mobile`;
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

//! The boundary stage: kinematics of the rough plates and the pressure servo.
//!
//! Plates move at ∓V/2 in x with V = γ̇ (H − 2a) (H − 2a is the height open to
//! the mobile spheres, so the nominal shear rate stays γ̇ = 1 as H changes,
//! §II D). In y they are fixed (imposed volume) or driven by the servo
//! (imposed pressure, docs/model.md §7):
//!
//!   dH/dt = −γ̇ H (G e + G_I ∫e dγ),  e = max((P* − P̄)/P*, −4),
//!
//! with P̄ an exponential moving average of the wall traction P_wall over a
//! strain `servo_filter_strain`. Both plates move symmetrically. e ≤ 1 since
//! P̄ ≥ 0; a tighter symmetric clamp would bias the mean pressure upwards,
//! because pressure spikes are larger than dips.
//!
//! The alternative is a fully periodic Lees–Edwards cell ([`LeesEdwards`]):
//! no walls; the preparation compresses the whole cell affinely, then the
//! images one period up in y move at U = γ̇ L_y ([`crate::state::LeShift`]).
//! At imposed pressure the same servo law drives the period L_y instead of
//! H, with P̄ the filtered virial pressure −σ_yy of the cell: every step the
//! cell and all positions are stretched affinely in y by 1 + (dL_y/dt) dt/L_y
//! (peculiar velocities unchanged), like a barostat acting on the gradient
//! direction only (the paper's walls also only move in y).

use crate::measure::{self, Sample, Slab, VirialAcc};
use crate::pairs::PairStats;
use crate::params::{BoundaryKind, Control, Params};
use crate::prepare;
use crate::state::{Cell, Kind, Particles, V3};
use crate::stats;
use serde::{Deserialize, Serialize};

/// Driving mode of the plates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Drive {
    /// Compression before shear: dH/dt = −rate·H until H ≤ target or, for
    /// imposed pressure, until the wall pressure reaches `p_stop`; no shear.
    Compress { target_gap: f64, rate: f64, p_stop: f64 },
    /// Shear at fixed gap.
    FixedGap,
    /// Shear with the pressure servo on the gap.
    Servo { p_target: f64 },
}

/// Strain rate of the preparation's compression, |dH/dt|/H, in units of γ̇.
/// Fast enough to cost less than one unit of shear, slow enough that the
/// lubrication stresses it creates stay far below the contact stiffness.
pub const COMPRESSION_RATE: f64 = 1.0;

/// The compression slows down as the wall pressure approaches P_cap = E/1000
/// (in η γ̇; a contact then carries ~4 P a² ≈ k_n ε/5, a fraction of the
/// roughness as overlap): rate_eff = rate · max(1 − P̄/P_cap, 0.02). A packing
/// that jams below the target stalls, and the driver reports it.
pub const COMPRESSION_PRESSURE_SCALE: f64 = 1e-3;

/// Exponential moving average over `servo_filter_strain`: P̄ += α (P − P̄),
/// α = min(dt / filter, 1).
#[inline]
fn filter(p: &Params, filtered: &mut f64, value: f64, dt: f64) {
    let alpha = (dt / p.servo_filter_strain).min(1.0);
    *filtered += alpha * (value - *filtered);
}

/// The servo law shared by the plates and the Lees–Edwards cell: returns
/// k = G e + G_I ∫e dγ with e = max((P* − P̄)/P*, −4), so that the height
/// changes as dH/dt = −γ̇ H k. Anti-windup: the integral only accumulates
/// near the target (|e| < 0.2) and its action is capped at 2 % of H per unit
/// strain (it only removes a bias).
#[inline]
fn servo_rate(p: &Params, p_target: f64, p_filtered: f64, integral: &mut f64, dt: f64) -> f64 {
    let e = ((p_target - p_filtered) / p_target).max(-4.0);
    if e.abs() < 0.2 {
        let cap = if p.servo_integral > 0.0 { 0.02 / p.servo_integral } else { 0.0 };
        *integral = (*integral + e * dt).clamp(-cap, cap);
    }
    p.servo_gain * e + p.servo_integral * *integral
}

/// State of the rough-plate boundary (plain data, checkpointed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plates {
    /// Current drive.
    pub drive: Drive,
    /// Plate velocity in x: top +vx, bottom −vx.
    pub vx: f64,
    /// Rate of change of the gap dH/dt (top moves +dH/2, bottom −dH/2).
    pub dh_dt: f64,
    /// Filtered wall pressure P̄.
    pub p_filtered: f64,
    /// Integral of the servo error over strain.
    pub integral: f64,
    /// Instantaneous wall normal traction of the last step (units η γ̇).
    pub p_wall: f64,
    /// Instantaneous wall shear traction of the last step.
    pub tau_wall: f64,
}

/// The swappable boundary (enum dispatch): the one value that decides the
/// boundary of a simulation once it is built ([`Boundary::prepare`] reads
/// the `boundary` parameter once). The stages ask it, never the cell or the
/// parameters, what the boundary does: the preparation, which virial it
/// reads, where the stress is measured, the servo, the sample, the
/// kinematics of the integration, the bulk region of the profiles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Boundary {
    /// Two rough rigid plates bounding the cell in y.
    Plates(Plates),
    /// Fully periodic Lees–Edwards cell (the cell's sheared image in y,
    /// [`Cell::le`], is set up by [`Boundary::prepare`] and driven by it).
    LeesEdwards(LeesEdwards),
}

/// An integrator of the mobile spheres within the cell ([`crate::step::integrate`]).
pub type Integrator = fn(&mut Particles, &Cell, usize, f64);

impl Boundary {
    /// The preparation (§II D): the initial bodies and cell of `params`
    /// (plates with a dilute random packing between them, or a dilute periodic
    /// cube) and the boundary about to compress them to the target φ (the gap,
    /// or the whole cube affinely to V_solid/φ; at imposed pressure φ is the
    /// preparation's estimate and the servo then adjusts). `density` is ρ (= St).
    pub fn prepare(params: &Params, density: f64) -> (Particles, Cell, Boundary) {
        match params.boundary_kind() {
            BoundaryKind::LeesEdwards => {
                let (parts, cell) = prepare::initial_state_periodic(params, density);
                let solid = prepare::solid_volume(&parts.radius[..params.n]);
                let le = LeesEdwards::compressing(solid / params.compression_target());
                (parts, cell, Boundary::LeesEdwards(le))
            }
            BoundaryKind::Plates => {
                let (parts, cell) = prepare::initial_state_plates(params, density);
                let solid = prepare::solid_volume(&parts.radius[..params.n]);
                let target =
                    prepare::gap_for_phi(solid, cell.area(), params.compression_target(), params.wall_exclusion());
                let p_stop = prepare::compression_pressure_stop(params);
                (parts, cell, Boundary::Plates(Plates::compressing(target, p_stop)))
            }
        }
    }

    /// True when the pair stage must sum the virial by part at every step,
    /// sampling or not: the Lees–Edwards compression reads the cell's virial
    /// pressure.
    pub fn reads_cell_virial(&self, shear: bool) -> bool {
        matches!(self, Boundary::LeesEdwards(_)) && !shear
    }

    /// True when the pair stage must give Σ F_y d_y at every step (the
    /// Lees–Edwards servo, [`PairStats::virial_yy`]).
    pub fn reads_virial_yy(&self) -> bool {
        matches!(self, Boundary::LeesEdwards(le) if le.servo())
    }

    /// Where the stress is measured: the bulk slab away from the plates, or
    /// the whole Lees–Edwards cell.
    pub fn slab(&self, cell: &Cell, params: &Params) -> Slab {
        match self {
            Boundary::Plates(_) => Slab::bulk(cell, params.wall_exclusion(), params.bulk_margin),
            Boundary::LeesEdwards(_) => Slab::unbounded(),
        }
    }

    /// The bulk region of the profiles across the gap, in y measured from
    /// the bottom plane (the bulk slab, or the whole period).
    pub fn bulk_region(&self, cell: &Cell, params: &Params) -> Slab {
        match self {
            Boundary::Plates(_) => {
                let b = Slab::bulk(cell, params.wall_exclusion(), params.bulk_margin);
                Slab { lo: b.lo - cell.y_bottom, hi: b.hi - cell.y_bottom }
            }
            Boundary::LeesEdwards(_) => Slab { lo: 0.0, hi: cell.gap() },
        }
    }

    /// The boundary stage: reads this step's forces (the wall tractions on
    /// the plates' spheres, or the cell's virial pressure while compressing
    /// and under the servo) and sets the drive of the integration. True when
    /// the compression of the preparation has reached its target.
    #[allow(clippy::too_many_arguments)]
    pub fn control(
        &mut self,
        params: &Params,
        parts: &Particles,
        cell: &Cell,
        n_mobile: usize,
        dt: f64,
        shear: bool,
        acc: &VirialAcc,
        ps: &PairStats,
    ) -> bool {
        match self {
            Boundary::Plates(plates) => {
                plates.read_tractions(parts, cell, n_mobile);
                plates.control(params, cell, dt)
            }
            Boundary::LeesEdwards(le) => {
                if !shear {
                    le.p_cell = -acc.yy.iter().sum::<f64>() / cell.volume();
                } else if le.servo() {
                    // The pairs' virial pressure (the kinetic part is < 1e-3 of it, §measure).
                    le.p_cell = -ps.virial_yy / cell.volume();
                }
                le.control(params, cell, dt)
            }
        }
    }

    /// The sample of this step from the virial sums `acc` over `slab`
    /// ([`measure::sample_slab`] with the wall tractions, or
    /// [`measure::sample_periodic`]).
    pub fn sample(&self, acc: &VirialAcc, parts: &Particles, cell: &Cell, slab: &Slab, n_mobile: usize) -> Sample {
        match self {
            Boundary::Plates(plates) => {
                let mut s = measure::sample_slab(acc, parts, cell, slab, n_mobile);
                s.p_wall = plates.p_wall;
                s.tau_wall = plates.tau_wall;
                s
            }
            Boundary::LeesEdwards(_) => measure::sample_periodic(acc, parts, cell, n_mobile),
        }
    }

    /// The integration within the boundary's kinematics: the plates' spheres
    /// move after the mobile ones; a Lees–Edwards cell is scaled and shifted
    /// first, so that the drift wraps with δ(t + dt).
    pub fn drift(&self, parts: &mut Particles, cell: &mut Cell, n_mobile: usize, dt: f64, integrate: Integrator) {
        match self {
            Boundary::Plates(plates) => {
                integrate(parts, cell, n_mobile, dt);
                plates.move_plates(parts, cell, n_mobile, dt);
            }
            Boundary::LeesEdwards(le) => {
                le.move_cell(parts, cell, dt);
                integrate(parts, cell, n_mobile, dt);
            }
        }
    }

    /// The end of the preparation: shear starts with the drive `params` ask
    /// for (fixed gap or volume, or the servo).
    pub fn start_shear(&mut self, params: &Params, parts: &mut Particles, cell: &mut Cell) {
        match self {
            Boundary::Plates(plates) => plates.start_shear(params),
            Boundary::LeesEdwards(le) => le.start_shear(params, parts, cell),
        }
    }

    /// The velocity in x of the image one period up in y (`None` with plates).
    pub fn image_velocity(&self, cell: &Cell) -> Option<f64> {
        match self {
            Boundary::Plates(_) => None,
            Boundary::LeesEdwards(_) => Some(cell.shift.velocity),
        }
    }

    /// The nominal solid fraction: between the plates (the height open to the
    /// mobile spheres), or V_solid/V of the periodic cell (exact).
    pub fn nominal_phi(&self, parts: &Particles, n_mobile: usize, cell: &Cell, params: &Params) -> f64 {
        let solid = prepare::solid_volume(&parts.radius[..n_mobile]);
        match self {
            Boundary::Plates(_) => prepare::phi_for_gap(solid, cell.area(), cell.gap(), params.wall_exclusion()),
            Boundary::LeesEdwards(_) => solid / cell.volume(),
        }
    }

    /// Instantaneous and filtered controlled pressure (η γ̇): the wall
    /// pressure, or the cell's virial pressure −σ_yy the Lees–Edwards
    /// preparation and servo read (0 at imposed volume once shearing).
    pub fn pressures(&self) -> (f64, f64) {
        match self {
            Boundary::Plates(p) => (p.p_wall, p.p_filtered),
            Boundary::LeesEdwards(le) => (le.p_cell, le.p_filtered),
        }
    }

    /// At imposed pressure 1/`iv`: whether the controlled pressure of the last
    /// window of `w` samples is on target (within 5 %, or within twice its
    /// standard error). It is the wall traction with plates, the cell's pair
    /// pressure P_p with Lees–Edwards (whose samples have no wall).
    pub fn servo_on_target(&self, samples: &[Sample], w: usize, iv: f64) -> bool {
        let n = samples.len();
        match self {
            Boundary::LeesEdwards(_) => {
                // The whole cell's pressure of a few hundred spheres
                // fluctuates by ~10 % per window, and one window is too
                // short to estimate its own error: the error of a window
                // mean comes from blocking the series since the first
                // window, scaled to one window (as `windows_agree`).
                let pc: Vec<f64> = samples[w..].iter().map(|s| s.p_total() * iv).collect();
                let last = stats::mean(&pc[pc.len() - w..]);
                let se_w = stats::block_sem(&pc) * (pc.len() as f64 / w as f64).sqrt();
                (last - 1.0).abs() <= 0.05f64.max(2.0 * se_w)
            }
            Boundary::Plates(_) => {
                let pw: Vec<f64> = samples[n - w..].iter().map(|s| s.p_wall * iv).collect();
                let e = stats::estimate(&pw);
                (e.mean - 1.0).abs() <= 0.05f64.max(2.0 * e.sem)
            }
        }
    }

    /// The boundary of a warm start: the servo on `p_target` with its
    /// integral reset (and no scaling pending in a Lees–Edwards cell).
    pub fn warm(&mut self, p_target: f64) {
        match self {
            Boundary::Plates(pl) => {
                pl.drive = Drive::Servo { p_target };
                pl.integral = 0.0;
            }
            Boundary::LeesEdwards(le) => {
                le.drive = LeDrive::Servo { p_target };
                le.integral = 0.0;
                le.scale = 1.0;
                le.scale_y = 1.0;
            }
        }
    }

    /// True for the plates (whose cell shape `lx`, `lz` is a parameter).
    pub fn has_plates(&self) -> bool {
        matches!(self, Boundary::Plates(_))
    }
}

/// Driving mode of the Lees–Edwards cell.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LeDrive {
    /// Preparation: the cell and every position are scaled isotropically,
    /// dV/dt = −rate_eff V, until V ≤ `target_volume`; no shear. rate_eff as
    /// for the plates: [`COMPRESSION_RATE`] · max(1 − P̄/P_cap, 0.02) with P̄ the
    /// filtered virial pressure −σ_yy of the cell.
    Compress { target_volume: f64, rate: f64 },
    /// Simple shear at γ̇ = 1, fixed volume.
    Shear,
    /// Simple shear at γ̇ = 1 with the pressure servo on L_y (module docs).
    Servo { p_target: f64 },
}

/// State of the Lees–Edwards boundary (plain data, checkpointed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeesEdwards {
    /// Current drive.
    pub drive: LeDrive,
    /// Virial pressure −σ_yy of the cell at the last step (η γ̇; read during
    /// the preparation and under the servo).
    pub p_cell: f64,
    /// Its exponential moving average over `servo_filter_strain`.
    pub p_filtered: f64,
    /// Factor applied to every length of the cell and every position in this step (1 under shear).
    pub scale: f64,
    /// Factor applied to L_y and every y in this step (the servo; 1 otherwise).
    pub scale_y: f64,
    /// Integral of the servo error over strain.
    pub integral: f64,
}

impl LeesEdwards {
    /// A cell at rest about to compress to `target_volume`.
    pub fn compressing(target_volume: f64) -> Self {
        LeesEdwards {
            drive: LeDrive::Compress { target_volume, rate: COMPRESSION_RATE },
            p_cell: 0.0,
            p_filtered: 0.0,
            scale: 1.0,
            scale_y: 1.0,
            integral: 0.0,
        }
    }

    /// True when the servo drives the cell (the caller must then supply
    /// [`LeesEdwards::p_cell`] at every step).
    pub fn servo(&self) -> bool {
        matches!(self.drive, LeDrive::Servo { .. })
    }

    /// Chooses this step's scale factors; true when the compression has reached its target.
    pub fn control(&mut self, p: &Params, cell: &Cell, dt: f64) -> bool {
        self.scale = 1.0;
        self.scale_y = 1.0;
        let (target_volume, rate) = match self.drive {
            LeDrive::Compress { target_volume, rate } => (target_volume, rate),
            LeDrive::Shear => return false,
            LeDrive::Servo { p_target } => {
                filter(p, &mut self.p_filtered, self.p_cell, dt);
                let k = servo_rate(p, p_target, self.p_filtered, &mut self.integral, dt);
                // dL_y = −γ̇ L_y k dt; a step never changes L_y by more than 1 %.
                self.scale_y = (1.0 - k * dt).clamp(0.99, 1.01);
                return false;
            }
        };
        filter(p, &mut self.p_filtered, self.p_cell, dt);
        let v = cell.volume();
        if v <= target_volume * (1.0 + 1e-9) {
            return true;
        }
        let factor = (1.0 - self.p_filtered / (COMPRESSION_PRESSURE_SCALE * p.stiffness())).max(0.02);
        let next = (v * (1.0 - rate * factor * dt)).max(target_volume);
        self.scale = (next / v).cbrt();
        false
    }

    /// Scales the cell and the positions of the bodies by [`LeesEdwards::scale`]
    /// (affine, about the origin: positions stay in the cell), and advances the
    /// shift δ by U dt. Call before the integration, which wraps with the new δ.
    ///
    /// The servo's stretch in y (about y = 0) keeps every peculiar velocity
    /// v − γ̇ (y − L_y/2) x̂ and sets the image velocity U = γ̇ L_y to the new period.
    pub fn move_cell(&self, parts: &mut Particles, cell: &mut Cell, dt: f64) {
        if self.scale != 1.0 {
            let s = self.scale;
            cell.lx *= s;
            cell.lz *= s;
            cell.y_top *= s;
            for x in &mut parts.pos {
                *x *= s;
            }
        }
        if self.scale_y != 1.0 {
            let s = self.scale_y;
            let ly0 = cell.y_top;
            cell.y_top *= s;
            let half_dly = 0.5 * (cell.y_top - ly0);
            for (x, v) in parts.pos.iter_mut().zip(parts.vel.iter_mut()) {
                let y0 = x.y;
                x.y *= s;
                v.x += (x.y - y0) - half_dly;
            }
            cell.shift.velocity = cell.y_top;
        }
        cell.advance_shift(dt);
    }

    /// Starts the shear (with the servo at imposed pressure): U = γ̇ L_y, δ = 0,
    /// and every sphere gets the affine velocity v_x += γ̇ (y − L_y/2) on top
    /// of its own (the centre plane stays at rest).
    pub fn start_shear(&mut self, p: &Params, parts: &mut Particles, cell: &mut Cell) {
        self.drive = match p.control() {
            Control::ImposedVolume { .. } => LeDrive::Shear,
            Control::ImposedPressure { iv } => LeDrive::Servo { p_target: 1.0 / iv },
        };
        self.scale = 1.0;
        self.scale_y = 1.0;
        let ly = cell.gap();
        cell.shift.offset = 0.0;
        cell.shift.velocity = ly;
        for (x, v) in parts.pos.iter().zip(parts.vel.iter_mut()) {
            v.x += x.y - 0.5 * ly;
        }
    }
}

impl Plates {
    /// Plates at rest, about to compress to `target_gap` at the strain rate
    /// [`COMPRESSION_RATE`], stopping early if the wall pressure reaches `p_stop`.
    pub fn compressing(target_gap: f64, p_stop: f64) -> Self {
        Plates {
            drive: Drive::Compress { target_gap, rate: COMPRESSION_RATE, p_stop },
            vx: 0.0,
            dh_dt: 0.0,
            p_filtered: 0.0,
            integral: 0.0,
            p_wall: 0.0,
            tau_wall: 0.0,
        }
    }

    /// Switches from compression to shear with the drive the parameters ask for.
    pub fn start_shear(&mut self, p: &Params) {
        self.drive = match p.control() {
            Control::ImposedVolume { .. } => Drive::FixedGap,
            Control::ImposedPressure { iv } => Drive::Servo { p_target: 1.0 / iv },
        };
    }

    /// Reads the wall tractions from the forces the mobile spheres put on the
    /// plate spheres this step: P_wall = (F_y^top − F_y^bottom)/(2A),
    /// τ_wall = (F_x^bottom − F_x^top)/(2A).
    pub fn read_tractions(&mut self, parts: &Particles, cell: &Cell, first_plate: usize) {
        let (mut top, mut bot) = (V3::zeros(), V3::zeros());
        for k in first_plate..parts.len() {
            match parts.kind[k] {
                Kind::Top => top += parts.force[k],
                Kind::Bottom => bot += parts.force[k],
                Kind::Mobile => {}
            }
        }
        let a2 = 2.0 * cell.area();
        self.p_wall = (top.y - bot.y) / a2;
        self.tau_wall = (bot.x - top.x) / a2;
    }

    /// Updates the plate velocities for the next step (servo, shear speed).
    /// Returns true when a compression stage has reached its target.
    pub fn control(&mut self, p: &Params, cell: &Cell, dt: f64) -> bool {
        let h = cell.gap();
        match self.drive {
            Drive::Compress { target_gap, rate, p_stop } => {
                self.vx = 0.0;
                filter(p, &mut self.p_filtered, self.p_wall, dt);
                // The pressure stop only counts near the target (h < 1.2 H_target):
                // fast compression of a dilute packing makes transient lubrication
                // pressure that says nothing about jamming.
                // The last move lands on the target up to rounding: accept 1e-9 relative.
                let reached = h <= target_gap * (1.0 + 1e-9);
                if reached || (h < 1.2 * target_gap && self.p_filtered >= p_stop) {
                    self.dh_dt = 0.0;
                    return true;
                }
                let factor = (1.0 - self.p_filtered / (COMPRESSION_PRESSURE_SCALE * p.stiffness())).max(0.02);
                self.dh_dt = -(rate * h * factor).min((h - target_gap) / dt);
            }
            Drive::FixedGap => {
                self.vx = 0.5 * (h - 2.0 * p.wall_exclusion());
                self.dh_dt = 0.0;
            }
            Drive::Servo { p_target } => {
                self.vx = 0.5 * (h - 2.0 * p.wall_exclusion());
                filter(p, &mut self.p_filtered, self.p_wall, dt);
                self.dh_dt = -h * servo_rate(p, p_target, self.p_filtered, &mut self.integral, dt);
            }
        }
        false
    }

    /// Moves the plate spheres with their prescribed velocities and the plate planes with them.
    pub fn move_plates(&self, parts: &mut Particles, cell: &mut Cell, first_plate: usize, dt: f64) {
        let half = 0.5 * self.dh_dt;
        for k in first_plate..parts.len() {
            let v = match parts.kind[k] {
                Kind::Top => V3::new(self.vx, half, 0.0),
                Kind::Bottom => V3::new(-self.vx, -half, 0.0),
                Kind::Mobile => continue,
            };
            parts.vel[k] = v;
            parts.pos[k] += v * dt;
            cell.wrap(&mut parts.pos[k]);
        }
        cell.y_top += half * dt;
        cell.y_bottom -= half * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: the compression's last move lands on the target gap only up
    /// to rounding; a strict `h <= target` never ended the preparation
    /// (seen as "jammed … stalled at φ 0.537 below the target 0.537").
    #[test]
    fn compression_ends_when_the_gap_is_on_target_up_to_rounding() {
        let p = Params { iv: Some(0.01), ..Params::default() };
        let target = 31.7;
        let cell = Cell::plates(10.0, 10.0, -1e-13, target);
        let mut plates = Plates::compressing(target, f64::INFINITY);
        assert!(plates.control(&p, &cell, 1e-5), "gap {} vs target {target}", cell.gap());
        let far = Cell { y_top: target + 1.0, ..cell };
        assert!(!plates.control(&p, &far, 1e-5));
        assert!(plates.dh_dt < 0.0);
    }
}

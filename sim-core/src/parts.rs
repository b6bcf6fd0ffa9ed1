//! The parts of the stress: one named list ([`Part::ALL`]) from which the
//! pair stage's outputs by part ([`crate::laws::PairForces::parts`]), the
//! virial sums ([`crate::measure::VirialAcc`]), the samples
//! ([`crate::measure::Sample::tau`], `p`), the observables μ by part and by
//! family ([`crate::outcome::names`], [`crate::sim::observables`]), the
//! series of a result and the snapshot's stress fields by family follow.
//!
//! Every part is computed as itself by the law that owns it (the normal
//! lubrication force is the film law's F_L = F − F_C of the series model,
//! docs/model.md §5, not a residual of the pair's total force), so a new
//! force term with its own part is one more entry here plus its law; the
//! total force the bodies receive is the sum of the parts to rounding
//! (`laws::tests`). A new part changes the layout of the samples in a
//! checkpoint: it comes with a model version.

use crate::laws::PairForces;
use crate::state::V3;

/// Number of stress parts.
pub const N_PARTS: usize = 6;

/// One value per stress part, in the order of [`Part::ALL`].
pub type ByPart<T> = [T; N_PARTS];

/// Number of the parts the pair laws produce (the first of [`Part::ALL`]).
pub const N_PAIR_PARTS: usize = 4;

/// One value per pair part, in the order of [`Part::PAIR`].
pub type PairParts<T> = [T; N_PAIR_PARTS];

/// A part of the pair stress (the force on body 1 of a pair, split as the
/// laws split it; Eq. 10, docs/model.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Normal asperity contact, −F_C n (Eq. 2).
    ContactNormal,
    /// Tangential contact, the Coulomb-capped spring (Eqs. 4–5).
    ContactTangential,
    /// Normal lubrication, −F_L n (Eq. 6, the film law).
    LubNormal,
    /// Shear lubrication, c_t v_s (Eq. 7).
    LubShear,
    /// Pore pressure on the sphere surfaces (the fluid stage, [`crate::fluid`]).
    FluidPressure,
    /// Viscous drag of the pore flow, shared by wetted area ([`crate::fluid`]).
    FluidDrag,
}

/// The families the parts belong to (the contact and lubrication shares of
/// the stress: μ_C, μ_L; the snapshot's stress fields).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    Contact,
    Lubrication,
    /// The pore fluid of `pore_pressure = true` (zero otherwise).
    Fluid,
}

impl Part {
    /// Every part, in the order of [`ByPart`].
    pub const ALL: ByPart<Part> = [
        Part::ContactNormal,
        Part::ContactTangential,
        Part::LubNormal,
        Part::LubShear,
        Part::FluidPressure,
        Part::FluidDrag,
    ];

    /// The parts of the pair laws ([`crate::laws::PairForces::parts`]), the first of [`Part::ALL`].
    pub const PAIR: PairParts<Part> = [Part::ContactNormal, Part::ContactTangential, Part::LubNormal, Part::LubShear];

    /// The part's name (stable).
    pub const fn name(self) -> &'static str {
        match self {
            Part::ContactNormal => "contact_normal",
            Part::ContactTangential => "contact_tangential",
            Part::LubNormal => "lub_normal",
            Part::LubShear => "lub_shear",
            Part::FluidPressure => "fluid_pressure",
            Part::FluidDrag => "fluid_drag",
        }
    }

    /// Its family.
    pub const fn family(self) -> Family {
        match self {
            Part::ContactNormal | Part::ContactTangential => Family::Contact,
            Part::LubNormal | Part::LubShear => Family::Lubrication,
            Part::FluidPressure | Part::FluidDrag => Family::Fluid,
        }
    }

    /// The observable of its share of μ, σ^part_xy / P_p (declared, with its
    /// unit, in [`crate::outcome::OBSERVABLES`] from this name).
    pub const fn observable(self) -> &'static str {
        match self {
            Part::ContactNormal => "mu_cn",
            Part::ContactTangential => "mu_ct",
            Part::LubNormal => "mu_ln",
            Part::LubShear => "mu_ls",
            Part::FluidPressure => "mu_fp",
            Part::FluidDrag => "mu_fd",
        }
    }

    /// Index in [`ByPart`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

impl Family {
    /// Every family.
    pub const ALL: [Family; 3] = [Family::Contact, Family::Lubrication, Family::Fluid];

    /// The family's name (the snapshot's `stress_<name>` fields).
    pub const fn name(self) -> &'static str {
        match self {
            Family::Contact => "contact",
            Family::Lubrication => "lubrication",
            Family::Fluid => "fluid",
        }
    }

    /// The snapshot's field of its stress (`stress_<name>`, VTK).
    pub const fn stress_field(self) -> &'static str {
        match self {
            Family::Contact => "stress_contact",
            Family::Lubrication => "stress_lubrication",
            Family::Fluid => "stress_fluid",
        }
    }

    /// The observable of its share of μ (declared in [`crate::outcome::OBSERVABLES`]).
    pub const fn observable(self) -> &'static str {
        match self {
            Family::Contact => "mu_c",
            Family::Lubrication => "mu_l",
            Family::Fluid => "mu_f",
        }
    }

    /// Its parts, in list order.
    pub fn parts(self) -> impl Iterator<Item = Part> {
        Part::ALL.into_iter().filter(move |p| p.family() == self)
    }

    /// Σ over its parts of `v` (in list order, from the first part: no
    /// added zero, so a family of one part is that part's bits).
    pub fn sum(self, v: &ByPart<f64>) -> f64 {
        self.parts().map(|p| v[p.index()]).reduce(|a, b| a + b).unwrap_or(0.0)
    }
}

impl PairForces {
    /// The forces on 1 by pair part, in the order of [`Part::PAIR`].
    #[inline]
    pub fn parts(&self) -> PairParts<V3> {
        [self.f_cn, self.f_ct, self.f_ln, self.f_ls]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_has_a_declared_observable_and_one_family() {
        for (k, p) in Part::ALL.into_iter().enumerate() {
            assert_eq!(p.index(), k);
            assert!(crate::outcome::observable(p.observable()).is_some(), "{}", p.name());
            assert_eq!(Family::ALL.iter().filter(|f| f.parts().any(|q| q == p)).count(), 1);
        }
        assert_eq!(Part::PAIR, Part::ALL[..N_PAIR_PARTS]);
        for f in Family::ALL {
            assert!(crate::outcome::observable(f.observable()).is_some(), "{}", f.name());
        }
    }
}

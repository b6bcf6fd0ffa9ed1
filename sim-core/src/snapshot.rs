//! A picture of a simulation at one instant: the spheres with their kinematics and their share
//! of the virial stress, and the pair network with its forces ([`crate::Simulation::snapshot`]).
//! Plain data; `sweep` writes it as VTK files for ParaView.
//!
//! The pair forces are those the laws give at the current positions and velocities, from a copy
//! of each pair's history (what the next step would apply; the simulation is not advanced).
//! Per sphere, the stress contribution is half of each of its pairs' F ⊗ l (F the force on the
//! sphere, l the branch vector towards the other one), split by family of stress parts
//! ([`crate::parts::Family`]: contact F_C,n + F_C,s, lubrication F_L,n + F_L,s): Σ over the spheres, divided by the volume, is the pair
//! virial stress of [`crate::measure`] (tension positive). Units: a = η = γ̇ = 1 (forces ηγ̇a²,
//! stress contributions ηγ̇a³).

use crate::laws::{self, LawParams, PairGeom, PairKin};
use crate::pairs::Pair;
use crate::parts::Family;
use crate::state::{Cell, Kind, Particles, V3};

/// The spheres of a snapshot (mobile first, then the plates' spheres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spheres {
    /// Centres.
    pub pos: Vec<[f64; 3]>,
    /// Radii.
    pub radius: Vec<f64>,
    /// Translational velocities (lab frame).
    pub vel: Vec<[f64; 3]>,
    /// Angular velocities.
    pub spin: Vec<[f64; 3]>,
    /// 0 for a mobile sphere, 1 for a plate (wall) sphere.
    pub kind: Vec<u8>,
    /// Asperity contacts of each sphere.
    pub contacts: Vec<u32>,
    /// Per family of stress parts ([`Family::ALL`], e.g. contact F_C,n + F_C,s and
    /// lubrication F_L,n + F_L,s): ½ Σ F ⊗ l over the sphere's pairs (row-major 3 × 3).
    pub stress: Vec<(Family, Vec<[f64; 9]>)>,
}

/// The pairs within the lubrication cutoff.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pairs {
    /// Sphere indices (i < j).
    pub ends: Vec<[u32; 2]>,
    /// Separation from i to the nearest image of j.
    pub branch: Vec<[f64; 3]>,
    /// Total normal force, repulsion positive.
    pub normal_force: Vec<f64>,
    /// Asperity contact.
    pub contact: Vec<u8>,
    /// Geometric surface gap (negative: overlap).
    pub gap: Vec<f64>,
}

/// The pores of the fluid stage (`pore_pressure = true`; empty otherwise):
/// tetrahedra of the sphere centres (their vertices as the pore sees them,
/// images included) and their pressure [ηγ̇].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pores {
    /// The four vertices of each pore.
    pub tets: Vec<[[f64; 3]; 4]>,
    /// The pore pressure of the last step.
    pub pressure: Vec<f64>,
}

/// One snapshot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// Strain sheared so far.
    pub strain: f64,
    /// Time steps taken.
    pub steps: u64,
    /// The spheres.
    pub spheres: Spheres,
    /// The pair network.
    pub pairs: Pairs,
    /// The pore pressures.
    pub pores: Pores,
}

fn arr(v: &V3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn outer_half(f: &V3, l: &V3) -> [f64; 9] {
    let mut t = [0.0; 9];
    for a in 0..3 {
        for b in 0..3 {
            t[3 * a + b] = 0.5 * f[a] * l[b];
        }
    }
    t
}

fn add9(a: &mut [f64; 9], b: &[f64; 9]) {
    a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
}

/// Builds the snapshot of `parts` and `pairs` (listed pairs; those beyond `cutoff` are left out).
#[allow(clippy::too_many_arguments)]
pub(crate) fn take(
    parts: &Particles,
    cell: &Cell,
    pairs: &[Pair],
    law: &LawParams,
    dt: f64,
    cutoff: f64,
    strain: f64,
    steps: u64,
) -> Snapshot {
    let n = parts.len();
    let mut s = Spheres {
        pos: parts.pos.iter().map(arr).collect(),
        radius: parts.radius.clone(),
        vel: parts.vel.iter().map(arr).collect(),
        spin: parts.spin.iter().map(arr).collect(),
        kind: parts.kind.iter().map(|k| u8::from(*k != Kind::Mobile)).collect(),
        contacts: vec![0; n],
        stress: Family::ALL.iter().map(|&f| (f, vec![[0.0; 9]; n])).collect(),
    };
    let mut p = Pairs::default();
    for pair in pairs {
        let (i, j) = (pair.i as usize, pair.j as usize);
        let (d, shift) = cell.delta_shift(&parts.pos[i], &parts.pos[j]);
        let dist = d.norm();
        let (r1, r2) = (parts.radius[i], parts.radius[j]);
        let gap = dist - r1 - r2;
        if gap > cutoff {
            continue;
        }
        let geom = PairGeom { n: laws::unit_normal(d, dist), gap, r1, r2 };
        let mut v2 = parts.vel[j];
        v2.x += shift;
        let kin = PairKin { v1: parts.vel[i], v2, w1: parts.spin[i], w2: parts.spin[j] };
        let mut hist = pair.hist.clone();
        let f = laws::interact(&geom, &kin, &mut hist, law, dt);
        let parts = f.parts();
        // Body i feels F towards j along l = d; body j feels −F along −d: the same F ⊗ l.
        for (family, stress) in &mut s.stress {
            // The pair laws give the first parts (`Part::PAIR`); the fluid's are not pair forces
            // (its family's field stays zero here).
            let ff =
                family.parts().filter_map(|q| parts.get(q.index()).copied()).reduce(|a, b| a + b).unwrap_or_default();
            let t = outer_half(&ff, &d);
            add9(&mut stress[i], &t);
            add9(&mut stress[j], &t);
        }
        for k in [i, j] {
            if f.in_contact {
                s.contacts[k] += 1;
            }
        }
        p.ends.push([pair.i, pair.j]);
        p.branch.push(arr(&d));
        p.normal_force.push(-f.tot.dot(&geom.n));
        p.contact.push(u8::from(f.in_contact));
        p.gap.push(gap);
    }
    Snapshot { strain, steps, spheres: s, pairs: p, pores: Pores::default() }
}

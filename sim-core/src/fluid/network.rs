//! The pore network of one periodic regular triangulation: its pores (real
//! tetrahedra), the facets between them with their conductances, the force
//! cache, and the factorised system; rebuilt at every triangulation, followed
//! by the spheres in between (volumes, rates and image shifts).

use super::amg::{Amg, SolveCounts};
use super::geometry::{signed_volume, volume_gradients, Facet};
use super::solve::{Factor, SolveError};
use crate::delaunay::Periodic;
use crate::state::{Cell, Kind, Particles, V3};
use std::cell::RefCell;
use std::collections::HashMap;

/// No pore (a facet towards a drained reservoir).
pub const RESERVOIR: u32 = u32::MAX;

/// What the fluid meets at the plates' spheres (plates only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Walls {
    /// No flux into the pores whose four vertices are wall spheres (imposed volume).
    Impervious,
    /// Those pores are a reservoir at p = 0 (imposed pressure: the gap drains).
    Drained,
}

/// How the pressures are solved for ([`Network::solve`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PressureSolver {
    /// A sparse Cholesky factor per triangulation, one substitution per step ([`Factor`]).
    Cholesky,
    /// Conjugate gradient preconditioned by a classical (Ruge–Stüben) AMG
    /// V-cycle ([`Amg`]), set up per triangulation, warm-started from the given pressures, to
    /// ‖b − A p‖ ≤ `tol` ‖b‖.
    Amg {
        /// The relative residual at which PCG stops.
        tol: f64,
    },
}

/// The suggested relative tolerance of [`PressureSolver::Amg`]: the pressures
/// and the forces then differ from the Cholesky ones by at most 2 × 10⁻⁸ of
/// their largest value (`examples/fluid_rate.rs`, N = 1000 and 5000; 10⁻⁶ of it
/// at a tolerance of 10⁻⁶).
pub const AMG_TOL: f64 = 1e-8;

/// Cholesky: its substitution is faster per step than the AMG-PCG at N ≤ 5000
/// spheres (`sweep bench`, sheared Lees–Edwards packing, one core: the fluid
/// stage besides the builds takes 2.1 against 4.8 ms per step at N = 1000, 16.7
/// against 27.8 ms at N = 5000), and the network is rebuilt rarely (2 builds
/// in 1500 steps), so the AMG's cheaper setup (28 against 54 ms, 173 against
/// 570 ms per build) does not make up for it.
impl Default for PressureSolver {
    fn default() -> Self {
        PressureSolver::Cholesky
    }
}

/// The solver of a network's system.
pub enum System {
    /// See [`PressureSolver::Cholesky`].
    Cholesky(Factor),
    /// See [`PressureSolver::Amg`].
    Amg {
        /// The hierarchy.
        amg: Amg,
        /// Its tolerance.
        tol: f64,
    },
}

/// Inputs of a network that are not geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NetworkConfig {
    /// Fluid viscosity η (1 in the internal units).
    pub eta: f64,
    /// Yade's `permeabilityFactor` m of g = m A^f R_h² / (2ηL) (1: Poiseuille).
    pub permeability_factor: f64,
    /// The plates' boundary condition.
    pub walls: Walls,
    /// Conductances are clamped to [lo, hi] × their median (Yade's
    /// `minKdivKmean`, `maxKdivKmean` = 10⁻⁴, 10², with a median g as the
    /// reference so that the window does not depend on the unit of length).
    pub clamp: (f64, f64),
    /// Order the factor by a nested dissection of the pore centres
    /// ([`super::solve::nested_dissection`]) instead of minimum degree.
    pub nested_dissection: bool,
    /// The solver of the pressures.
    pub solver: PressureSolver,
    /// Macroscopic pressure gradient carried by the periodic images
    /// (p of an image = p + ∇P·shift; zero in simulations, set by permeameters).
    pub grad_p: V3,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        NetworkConfig {
            eta: 1.0,
            permeability_factor: 1.0,
            walls: Walls::Impervious,
            clamp: (1e-4, 1e2),
            nested_dissection: true,
            solver: PressureSolver::default(),
            grad_p: V3::zeros(),
        }
    }
}

/// One facet between two pores (or a pore and the reservoir).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face {
    /// The pore on one side.
    pub i: u32,
    /// The pore on the other, or [`RESERVOIR`].
    pub j: u32,
    /// Conductance g [a³/(ηγ̇) per 1/γ̇, i.e. flux per pressure].
    pub g: f64,
    /// c_j − c_i in pore i's frame (the image of j next to i).
    pub branch: V3,
    /// ∇P · (lattice shift from j's frame to i's): p of j's image = p_j + jump.
    pub jump: f64,
}

/// Counts of one network (what needed care is an observable).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NetworkStats {
    /// Pores (unknowns).
    pub pores: usize,
    /// Facets between two pores.
    pub interior_faces: usize,
    /// Facets towards the drained reservoir.
    pub reservoir_faces: usize,
    /// Closed facets (impervious walls, the hull).
    pub closed_faces: usize,
    /// Facets of a pore whose other side was not found among the real pores (0 in a verified triangulation).
    pub unpaired_faces: usize,
    /// Facets whose conductance needed the length floor or had no positive void.
    pub degenerate_faces: usize,
    /// Facets whose conductance was clamped into the window of [`NetworkConfig::clamp`].
    pub clamped_faces: usize,
    /// Median conductance.
    pub median_g: f64,
    /// Whether the system had no drained pore and pore 0 was pinned (p defined up to a constant).
    pub pinned: bool,
    /// Whether the factor needed the tiny diagonal shift.
    pub regularised: bool,
}

impl NetworkStats {
    /// Share of the conducting facets whose conductance needed a floor or a clamp.
    pub fn treated_share(&self) -> f64 {
        let n = self.interior_faces + self.reservoir_faces;
        if n == 0 {
            0.0
        } else {
            (self.degenerate_faces.max(self.clamped_faces)) as f64 / n as f64
        }
    }
}

/// The pore network (module docs).
pub struct Network {
    /// Its inputs.
    pub config: NetworkConfig,
    x0: Vec<V3>,
    vbody: Vec<u32>,
    vimage_y: Vec<f64>,
    /// ∇P · (the lattice shift of each vertex's image): a pore's pressure as seen
    /// from the original of a body whose image is its vertex is p_i − this.
    vjump: Vec<f64>,
    /// Vertices (padded triangulation ids) of each pore.
    pub pores: Vec<[u32; 4]>,
    sign: Vec<f64>,
    /// |V| of each pore at the build.
    pub volume0: Vec<f64>,
    /// Power centre of each pore at the build.
    pub centre: Vec<V3>,
    /// The conducting facets.
    pub faces: Vec<Face>,
    /// Force cache per pore and local vertex: the pressure part −Σ s n and the
    /// drag part −Σ (χ_k/χ) A^f n over the pore's faces at that vertex (n into the pore).
    u_p: Vec<[V3; 4]>,
    u_v: Vec<[V3; 4]>,
    pos_ref: Vec<V3>,
    travelled0: f64,
    used: Vec<u32>,
    xs: Vec<V3>,
    vs: Vec<V3>,
    /// Counts.
    pub stats: NetworkStats,
    /// The factorised system or the AMG hierarchy.
    pub system: System,
    /// The right-hand side (scratch of [`Network::solve`] with [`PressureSolver::Amg`]).
    rhs: RefCell<Vec<f64>>,
}

/// (body, image) of a vertex.
type Tag = (u32, [i8; 3]);

fn minus(a: [i8; 3], b: [i8; 3]) -> [i8; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The lattice vector of image (a, b, c): (a L_x + b δ, b L_y, c L_z).
fn lattice(cell: &Cell, img: [i8; 3]) -> V3 {
    let delta = cell.shift.offset;
    let (a, b, c) = (img[0] as f64, img[1] as f64, img[2] as f64);
    V3::new(a * cell.lx + b * delta, b * cell.gap(), c * cell.lz)
}

/// The tag with the smallest (body, image) of a set, the rest translated by its image.
fn canonical<const K: usize>(tags: [Tag; K]) -> ([Tag; K], [i8; 3]) {
    let rep = *tags.iter().min().expect("non-empty");
    let mut t = tags.map(|(b, i)| (b, minus(i, rep.1)));
    t.sort_unstable();
    (t, rep.1)
}

impl Network {
    /// The network of the triangulation `per` of the bodies of `p` in `cell`.
    pub fn build(per: &Periodic, p: &Particles, cell: &Cell, config: NetworkConfig) -> Result<Network, SolveError> {
        let tri = &per.tri;
        let tag = |v: u32| -> Tag { (per.body[v as usize], per.image[v as usize]) };
        let mobile = |v: u32| p.kind[per.body[v as usize] as usize] == Kind::Mobile;
        let pt = |v: u32| -> V3 {
            let q = tri.point(v);
            V3::new(q[0], q[1], q[2])
        };
        let power_centre = |v: [u32; 4]| -> V3 {
            let (c, _) = tri.power_sphere(v);
            V3::new(c[0], c[1], c[2])
        };
        // The real pores: finite tetrahedra with a mobile vertex whose smallest
        // (body, image) vertex is the original image. Every tetrahedron of the
        // periodic triangulation has exactly one such copy, and it touches an
        // original body, so the band check verified it (the bodies are mobile
        // first, as in a simulation, so that this body is a mobile, checked one).
        // They are numbered in the order of their (body, image) vertices, so that
        // the network does not depend on the triangulation's internal order.
        let mut real: Vec<([Tag; 4], [u32; 4], [Option<[u32; 4]>; 4])> = vec![];
        // Drained plates: the wall-side power centre of each all-wall facet, in
        // the facet's canonical frame, from the copy nearest the middle of the
        // cell in x and z (wall spheres are not band-checked, so the padded
        // triangulation's tetrahedron beyond a real pore's facet near the x/z
        // edges may be wrong; a copy in the middle is not).
        let middle = V3::new(0.5 * cell.lx, 0.0, 0.5 * cell.lz);
        let off_middle = |x: &V3| (x.x - middle.x).powi(2) + (x.z - middle.z).powi(2);
        let mut wall_side: HashMap<[Tag; 3], (f64, V3)> = HashMap::new();
        for (v, nb) in tri.adjacency() {
            if v.iter().any(|&x| tri.is_dummy(x)) {
                continue;
            }
            if !v.iter().any(|&x| mobile(x)) {
                if config.walls == Walls::Drained {
                    let c = power_centre(v);
                    for l in 0..4 {
                        let f = [v[(l + 1) % 4], v[(l + 2) % 4], v[(l + 3) % 4]];
                        let (key, rep) = canonical(f.map(tag));
                        let d = off_middle(&((pt(f[0]) + pt(f[1]) + pt(f[2])) / 3.0));
                        let e = wall_side.entry(key).or_insert((f64::INFINITY, c));
                        if d < e.0 {
                            *e = (d, c - lattice(cell, rep));
                        }
                    }
                }
                continue;
            }
            let (key, rep) = canonical(v.map(tag));
            if rep == [0; 3] {
                real.push((key, v, nb));
            }
        }
        real.sort_unstable_by(|a, b| a.0.cmp(&b.0));
        let pores: Vec<[u32; 4]> = real.iter().map(|r| r.1).collect();
        let beyond: Vec<[Option<[u32; 4]>; 4]> = real.iter().map(|r| r.2).collect();
        let n = pores.len();
        let centre: Vec<V3> = pores.iter().map(|&v| power_centre(v)).collect();
        let r_mean = p.radius.iter().sum::<f64>() / p.len().max(1) as f64;
        let l_min = 1e-6 * 2.0 * r_mean;
        // Faces by their translation-invariant key.
        let mut by_key: HashMap<[Tag; 3], Vec<(u32, u8, [i8; 3])>> = HashMap::with_capacity(2 * n);
        for (i, v) in pores.iter().enumerate() {
            for l in 0..4 {
                let f = [v[(l + 1) % 4], v[(l + 2) % 4], v[(l + 3) % 4]];
                let (key, rep) = canonical(f.map(tag));
                by_key.entry(key).or_default().push((i as u32, l as u8, rep));
            }
        }
        let mut stats = NetworkStats { pores: n, ..Default::default() };
        let mut faces: Vec<Face> = vec![];
        let mut u_p = vec![[V3::zeros(); 4]; n];
        let mut u_v = vec![[V3::zeros(); 4]; n];
        let mut degenerate = vec![];
        // Facet data in pore i's frame; the other side's centre is `cj`.
        let facet_of = |i: usize, l: usize, cj: &V3| -> (Facet, [usize; 3], V3) {
            let v = pores[i];
            let loc = [(l + 1) % 4, (l + 2) % 4, (l + 3) % 4];
            let x = loc.map(|k| pt(v[k]));
            let r = loc.map(|k| p.radius[per.body[v[k] as usize] as usize]);
            let f = Facet::new(&x, &r, &centre[i], cj);
            // Unit normal into pore i: towards its vertex opposite the face.
            let into = if f.normal.dot(&(pt(v[l]) - x[0])) >= 0.0 { f.normal } else { -f.normal };
            (f, loc, into)
        };
        // The pressure on the sectors of every face of a pore, and the drag of
        // the conducting ones, at the pore's vertices.
        let add_forces = |u_p: &mut Vec<[V3; 4]>,
                          u_v: &mut Vec<[V3; 4]>,
                          i: usize,
                          f: &Facet,
                          loc: &[usize; 3],
                          into: &V3,
                          drag: bool| {
            let chi: f64 = f.wetted.iter().sum();
            for s in 0..3 {
                u_p[i][loc[s]] -= into * f.sectors[s];
                if drag && chi > 0.0 {
                    u_v[i][loc[s]] -= into * (f.wetted[s] / chi * f.fluid_area);
                }
            }
        };
        let mut keys: Vec<_> = by_key.into_iter().collect();
        keys.sort_unstable_by_key(|(_, occ)| (occ[0].0, occ[0].1));
        for (key, occ) in keys {
            match occ.as_slice() {
                [(i, l, ri), (j, m, rj)] => {
                    let (i, l, j, m) = (*i as usize, *l as usize, *j as usize, *m as usize);
                    // Positions in i's frame = positions in j's frame + shift.
                    let shift = lattice(cell, minus(*ri, *rj));
                    let cj = centre[j] + shift;
                    let (f, loc, into) = facet_of(i, l, &cj);
                    add_forces(&mut u_p, &mut u_v, i, &f, &loc, &into, true);
                    let ci = centre[i] - shift;
                    let (fj, locj, intoj) = facet_of(j, m, &ci);
                    add_forces(&mut u_p, &mut u_v, j, &fj, &locj, &intoj, true);
                    let (g, deg) = f.conductance(config.eta, config.permeability_factor, l_min);
                    if i != j {
                        degenerate.push(deg);
                        faces.push(Face {
                            i: i as u32,
                            j: j as u32,
                            g,
                            branch: cj - centre[i],
                            jump: config.grad_p.dot(&shift),
                        });
                    }
                    stats.interior_faces += 1;
                }
                [(i, l, ri)] => {
                    let (i, l) = (*i as usize, *l as usize);
                    let other = beyond[i][l].filter(|w| !w.iter().any(|&x| tri.is_dummy(x)));
                    let v = pores[i];
                    let all_wall = (1..4).all(|k| !mobile(v[(l + k) % 4]));
                    // The wall side of an all-wall facet from its central copy.
                    let side = if all_wall { wall_side.get(&key).map(|&(_, c)| c + lattice(cell, *ri)) } else { None };
                    let wall = side.or_else(|| other.filter(|w| !w.iter().any(|&x| mobile(x))).map(power_centre));
                    match (wall, config.walls) {
                        (Some(cj), Walls::Drained) => {
                            let (f, loc, into) = facet_of(i, l, &cj);
                            add_forces(&mut u_p, &mut u_v, i, &f, &loc, &into, true);
                            let (g, deg) = f.conductance(config.eta, config.permeability_factor, l_min);
                            degenerate.push(deg);
                            faces.push(Face { i: i as u32, j: RESERVOIR, g, branch: cj - centre[i], jump: 0.0 });
                            stats.reservoir_faces += 1;
                        }
                        _ => {
                            let cj = centre[i];
                            let (f, loc, into) = facet_of(i, l, &cj);
                            add_forces(&mut u_p, &mut u_v, i, &f, &loc, &into, false);
                            stats.closed_faces += 1;
                            if other.is_some() && wall.is_none() {
                                stats.unpaired_faces += 1;
                            }
                        }
                    }
                }
                more => {
                    stats.unpaired_faces += more.len();
                }
            }
        }
        // Clamp into the window around the median (dimensionally consistent).
        let mut gs: Vec<f64> = faces.iter().map(|f| f.g).filter(|g| g.is_finite() && *g > 0.0).collect();
        gs.sort_unstable_by(f64::total_cmp);
        let median = if gs.is_empty() { 1.0 } else { gs[gs.len() / 2] };
        stats.median_g = median;
        let (lo, hi) = (config.clamp.0 * median, config.clamp.1 * median);
        for (f, &deg) in faces.iter_mut().zip(&degenerate) {
            stats.degenerate_faces += deg as usize;
            let g = if f.g.is_finite() { f.g } else { hi };
            let c = g.clamp(lo, hi);
            if c != f.g {
                stats.clamped_faces += 1;
            }
            f.g = c;
        }
        // The system: A_ii = Σ g, A_ij = −g; pinned at pore 0 without a reservoir.
        let pinned = stats.reservoir_faces == 0 && n > 0;
        let mut diag = vec![0.0; n];
        let mut off = Vec::with_capacity(faces.len());
        for f in &faces {
            let (i, j) = (f.i as usize, f.j);
            if pinned && (i == 0 || j == 0) {
                if i != 0 {
                    diag[i] += f.g;
                }
                if j != RESERVOIR && j != 0 {
                    diag[j as usize] += f.g;
                }
                continue;
            }
            diag[i] += f.g;
            if j != RESERVOIR {
                diag[j as usize] += f.g;
                off.push((f.i, j, -f.g));
            }
        }
        if pinned {
            diag[0] = 1.0;
        }
        let system = match config.solver {
            PressureSolver::Cholesky => {
                System::Cholesky(Factor::new(&diag, &off, config.nested_dissection.then_some(centre.as_slice()))?)
            }
            PressureSolver::Amg { tol } => System::Amg { amg: Amg::new(&diag, &off)?, tol },
        };
        stats.pinned = pinned;
        stats.regularised = match &system {
            System::Cholesky(f) => f.regularised,
            System::Amg { amg, .. } => amg.regularised,
        };
        // The vertices the pores use, and the state at the build.
        let mut used: Vec<u32> = pores.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        let nv = tri.n_points();
        let x0: Vec<V3> = (0..nv as u32).map(pt).collect();
        let vimage_y = per.image.iter().map(|i| i[1] as f64).collect();
        let vjump = per.image.iter().map(|&i| config.grad_p.dot(&lattice(cell, i))).collect();
        let sign =
            pores.iter().map(|v| if signed_volume(&v.map(pt)) >= 0.0 { 1.0 } else { -1.0 }).collect::<Vec<f64>>();
        let volume0 = pores.iter().map(|v| signed_volume(&v.map(pt)).abs()).collect();
        Ok(Network {
            config,
            x0,
            vbody: per.body.clone(),
            vimage_y,
            vjump,
            pores,
            sign,
            volume0,
            centre,
            faces,
            u_p,
            u_v,
            pos_ref: p.pos.clone(),
            travelled0: cell.shift.travelled,
            used,
            xs: vec![V3::zeros(); nv],
            vs: vec![V3::zeros(); nv],
            stats,
            system,
            rhs: RefCell::new(vec![]),
        })
    }

    /// Follows a renumbering of the bodies (`new_of_old[k]` = new index of body
    /// k; bodies beyond its length keep theirs), as the spatial sort of the
    /// neighbour stage makes.
    pub fn renumber(&mut self, new_of_old: &[u32]) {
        for b in &mut self.vbody {
            if let Some(&n) = new_of_old.get(*b as usize) {
                *b = n;
            }
        }
        let old = self.pos_ref[..new_of_old.len()].to_vec();
        for (k, &n) in new_of_old.iter().enumerate() {
            self.pos_ref[n as usize] = old[k];
        }
    }

    /// Number of pores.
    pub fn len(&self) -> usize {
        self.pores.len()
    }

    /// Whether the network has no pore.
    pub fn is_empty(&self) -> bool {
        self.pores.is_empty()
    }

    /// Moves the used vertices to the bodies' current positions (the image of a
    /// body follows the body; an image above in y also follows the Lees–Edwards
    /// shift) and sets their velocities (lab frame; an image above moves with
    /// v + U x̂).
    fn follow(&mut self, p: &Particles, cell: &Cell) {
        let (travelled, u) = (cell.shift.travelled, cell.shift.velocity);
        let moved = travelled - self.travelled0;
        for &v in &self.used {
            let v = v as usize;
            let b = self.vbody[v] as usize;
            let d = cell.delta(&self.pos_ref[b], &p.pos[b]);
            let ky = self.vimage_y[v];
            self.xs[v] = self.x0[v] + d + V3::x() * (ky * moved);
            self.vs[v] = p.vel[b] + V3::x() * (ky * u);
        }
    }

    /// The current signed volume of pore i (after [`Network::rates`]).
    pub fn volume(&self, i: usize) -> f64 {
        self.sign[i] * signed_volume(&self.pores[i].map(|v| self.xs[v as usize]))
    }

    /// dV_i/dt of every pore from the current positions and velocities: the
    /// rate of the volume of the tetrahedron of the sphere centres,
    /// Σ_k v_k·∂V/∂x_k (Yade differentiates the same volume, by a backward
    /// difference).
    pub fn rates(&mut self, p: &Particles, cell: &Cell, out: &mut Vec<f64>) {
        self.follow(p, cell);
        self.rates_here(out);
    }

    /// [`Network::rates`] with the vertex velocities given as a field of the
    /// current vertex positions (tests: rigid rotations, affine flows).
    pub fn rates_with(&mut self, p: &Particles, cell: &Cell, v: impl Fn(&V3) -> V3, out: &mut Vec<f64>) {
        self.follow(p, cell);
        for &k in &self.used {
            self.vs[k as usize] = v(&self.xs[k as usize]);
        }
        self.rates_here(out);
    }

    /// The largest rate λ [1/time] at which the fluid forces damp the mobile
    /// spheres' velocities, |M⁻¹ F(v)| ≤ λ |v| (M-norm), by power iteration from
    /// a fixed start (`iters` solves): F(v) is the fluid force of the body
    /// velocities v alone, at the current positions. The explicit coupling of the
    /// step is stable for dt < 2/λ (leapfrog: v ← v (1 − λ dt)).
    pub fn damping_rate(&mut self, p: &Particles, cell: &Cell, n_mobile: usize, iters: usize) -> f64 {
        self.follow(p, cell);
        let nb = p.len();
        let mut v: Vec<V3> = (0..nb)
            .map(|k| {
                if k < n_mobile {
                    V3::new(1.0, 0.7 - (k % 7) as f64 * 0.2, 0.3 * ((k % 3) as f64 - 1.0))
                } else {
                    V3::zeros()
                }
            })
            .collect();
        let norm = |v: &[V3]| (0..n_mobile).map(|k| v[k].norm_squared() / p.inv_mass[k]).sum::<f64>().sqrt();
        let (mut rates, mut pr) = (vec![], vec![]);
        let (mut fp, mut fv) = (vec![V3::zeros(); nb], vec![V3::zeros(); nb]);
        let mut lambda = 0.0;
        for _ in 0..iters {
            let n0 = norm(&v);
            if !(n0 > 0.0) {
                return lambda;
            }
            for &k in &self.used {
                self.vs[k as usize] = v[self.vbody[k as usize] as usize];
            }
            self.rates_here(&mut rates);
            // From zero: the previous iterate's pressures are no guess for this one.
            pr.clear();
            self.solve(&rates, &mut pr);
            fp.iter_mut().chain(fv.iter_mut()).for_each(|f| *f = V3::zeros());
            self.forces(&pr, &mut fp, &mut fv);
            for k in 0..nb {
                v[k] = if k < n_mobile { (fp[k] + fv[k]) * (p.inv_mass[k] / n0) } else { V3::zeros() };
            }
            lambda = norm(&v);
        }
        lambda
    }

    fn rates_here(&self, out: &mut Vec<f64>) {
        out.clear();
        for (i, v) in self.pores.iter().enumerate() {
            let x = v.map(|k| self.xs[k as usize]);
            let g = volume_gradients(&x);
            let rate: f64 = (0..4).map(|k| self.vs[v[k] as usize].dot(&g[k])).sum();
            out.push(self.sign[i] * rate);
        }
    }

    /// Solves continuity Σ_j g_ij (p_i − p_j − jump_ij) = −dV_i/dt for the pore
    /// pressures (`rates` in; `p` in: with one value per pore, the initial guess
    /// of [`PressureSolver::Amg`], e.g. the previous step's pressures, else
    /// ignored; out: the pressures). Without a reservoir the pressure is
    /// defined up to a constant and the sources must sum to zero: their sum is
    /// removed in proportion to the pore volumes (a uniform source, as a
    /// reservoir would be; it is the rounding of Σ dV/dt = 0 at constant cell
    /// volume, and the dilatancy of a closed cell, which an incompressible fluid
    /// cannot follow), pore 0 is pinned at 0 (an initial guess is shifted so),
    /// and the pressures are returned with zero volume-weighted mean.
    pub fn solve(&self, rates: &[f64], p: &mut Vec<f64>) {
        let n = self.len();
        let pinned = self.stats.pinned;
        match &self.system {
            System::Cholesky(factor) => {
                self.rhs_into(rates, p);
                if n > 0 {
                    factor.solve(p);
                }
            }
            System::Amg { amg, tol } => {
                let mut b = self.rhs.borrow_mut();
                self.rhs_into(rates, &mut b);
                if p.len() == n {
                    if pinned && n > 0 {
                        let p0 = p[0];
                        p.iter_mut().for_each(|x| *x -= p0);
                    }
                } else {
                    p.clear();
                    p.resize(n, 0.0);
                }
                if n > 0 {
                    amg.solve(&b, p, *tol);
                }
            }
        }
        if pinned && n > 0 {
            let total_v: f64 = self.volume0.iter().sum();
            let mean = p.iter().zip(&self.volume0).map(|(x, v)| x * v).sum::<f64>() / total_v;
            p.iter_mut().for_each(|x| *x -= mean);
        }
    }

    /// The right-hand side of [`Network::solve`] into `b`: −dV/dt, the images'
    /// pressure jumps, and without a reservoir the sources' sum removed in
    /// proportion to the pore volumes and pore 0 pinned.
    fn rhs_into(&self, rates: &[f64], b: &mut Vec<f64>) {
        b.clear();
        b.extend(rates.iter().map(|r| -r));
        for f in &self.faces {
            if f.jump != 0.0 && f.j != RESERVOIR {
                b[f.i as usize] += f.g * f.jump;
                b[f.j as usize] -= f.g * f.jump;
            }
        }
        if self.stats.pinned && !b.is_empty() {
            let total_v: f64 = self.volume0.iter().sum();
            let s: f64 = b.iter().sum();
            for (b, v) in b.iter_mut().zip(&self.volume0) {
                *b -= s * v / total_v;
            }
            b[0] = 0.0;
        }
    }

    /// The PCG iterations of the solves so far ([`PressureSolver::Amg`]; `None` with Cholesky).
    pub fn solve_counts(&self) -> Option<SolveCounts> {
        match &self.system {
            System::Amg { amg, .. } => Some(amg.counts()),
            System::Cholesky(_) => None,
        }
    }

    /// Adds the fluid forces of the pressures `pr` to the bodies, split as
    /// (pressure on the sphere surfaces, viscous drag), into `f_p`, `f_v`
    /// (indexed by body, zeroed by the caller).
    pub fn forces(&self, pr: &[f64], f_p: &mut [V3], f_v: &mut [V3]) {
        for i in 0..self.len() {
            for k in 0..4 {
                let (a, b) = self.pore_force(i, k, pr[i]);
                let body = self.body(i, k);
                f_p[body] += a;
                f_v[body] += b;
            }
        }
    }

    /// The force parts of pore i on its vertex k: (pressure, drag) at pressure
    /// p_i (less the imposed gradient's share when the vertex is an image).
    #[inline]
    pub fn pore_force(&self, i: usize, k: usize, p_i: f64) -> (V3, V3) {
        let p = p_i - self.vjump[self.pores[i][k] as usize];
        (self.u_p[i][k] * p, self.u_v[i][k] * p)
    }

    /// Current position of local vertex k of pore i (after [`Network::rates`]).
    pub fn vertex(&self, i: usize, k: usize) -> V3 {
        self.xs[self.pores[i][k] as usize]
    }

    /// The current centre of pore i: its build centre moved with the mean of its vertices.
    pub fn current_centre(&self, i: usize) -> V3 {
        let v = self.pores[i];
        let moved: V3 = v.iter().map(|&k| self.xs[k as usize] - self.x0[k as usize]).sum::<V3>() / 4.0;
        self.centre[i] + moved
    }

    /// The body of local vertex k of pore i.
    pub fn body(&self, i: usize, k: usize) -> usize {
        self.vbody[self.pores[i][k] as usize] as usize
    }

    /// The flux of each conducting face, q = g (p_i − p_j − jump), from i to j.
    pub fn fluxes<'a>(&'a self, pr: &'a [f64]) -> impl Iterator<Item = (&'a Face, f64)> + 'a {
        self.faces.iter().map(move |f| {
            let pj = if f.j == RESERVOIR { 0.0 } else { pr[f.j as usize] };
            (f, f.g * (pr[f.i as usize] - pj - f.jump))
        })
    }

    /// (A p)_i from the faces (the matrix of the system, without the pin):
    /// Σ_j g_ij (p_i − p_j), p_j = 0 for the reservoir.
    pub fn apply(&self, pr: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; pr.len()];
        for f in &self.faces {
            let pj = if f.j == RESERVOIR { 0.0 } else { pr[f.j as usize] };
            let q = f.g * (pr[f.i as usize] - pj);
            out[f.i as usize] += q;
            if f.j != RESERVOIR {
                out[f.j as usize] -= q;
            }
        }
        out
    }

    /// Σ_faces q (c_j − c_i): the volume integral of the fluid velocity
    /// (superficial velocity × volume) of the network.
    pub fn flux_moment(&self, pr: &[f64]) -> V3 {
        self.fluxes(pr).map(|(f, q)| f.branch * q).sum()
    }
}

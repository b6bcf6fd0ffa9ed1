//! Two-sphere tests of the pair laws (analytic two-sphere cases): analytic solutions,
//! conservation laws, dissipation, and the implicit scheme against the oracle.

use super::*;
use std::f64::consts::PI;

/// The laws' test parameters with modulus `e` (also used by the pair stage's tests).
pub(crate) fn params(e: f64) -> LawParams {
    LawParams {
        eta: 1.0,
        e_modulus: e,
        ks_over_kn: 0.3,
        keps: 1.0,
        eps: 0.02,
        mu_m: 0.4,
        theta: 1.0,
        normal: NormalScheme::Implicit,
        couples: Couples::of(crate::RollingKind::Eq8, crate::TwistingKind::Eq9),
        stick_lubrication: true,
    }
}

fn geom(x1: V3, x2: V3, r1: f64, r2: f64) -> PairGeom {
    let d = x2 - x1;
    let dist = d.norm();
    PairGeom { n: unit_normal(d, dist), gap: dist - r1 - r2, r1, r2 }
}

fn at_rest() -> PairKin {
    PairKin { v1: V3::zeros(), v2: V3::zeros(), w1: V3::zeros(), w2: V3::zeros() }
}

/// Repulsive normal force (positive) of a result along n.
fn normal_force(f: &PairForces, n: V3) -> f64 {
    -(f.f_cn + f.f_ln).dot(&n)
}

/// One massless quasi-static step of two unit spheres on the x axis under the
/// compressive load `load`: finds by bisection the geometric gap g at which the
/// law's normal force equals the load, and commits that step.
fn quasi_static_step(hist: &mut PairHistory, p: &LawParams, load: f64, dt: f64) -> (f64, PairForces) {
    let n = V3::x();
    let force_at = |g: f64, h: &mut PairHistory| {
        let gm = PairGeom { n, gap: g, r1: 1.0, r2: 1.0 };
        let f = interact(&gm, &at_rest(), h, p, dt);
        (normal_force(&f, n), f)
    };
    // The force decreases with g; bracket the root.
    let k = p.e_modulus;
    let mut hi = hist.u - load / k + 1e-3;
    let mut lo = hist.u - load / k - 1e-3;
    while force_at(lo, &mut hist.clone()).0 < load {
        lo -= 10.0 * (hi - lo);
    }
    while force_at(hi, &mut hist.clone()).0 > load {
        hi += 10.0 * (hi - lo);
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if force_at(mid, &mut hist.clone()).0 > load {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let g = 0.5 * (lo + hi);
    let (_, f) = force_at(g, hist);
    (g, f)
}

fn squeeze_history(u0: f64, load: f64) -> PairHistory {
    let nu = 1.5 * PI;
    PairHistory { u: u0, udot: -load * u0 / nu, fs_contact: V3::zeros(), n_prev: V3::x(), initialised: true }
}

/// Relative error of u(t) against u0 exp(−F t/ν) after `steps` steps up to t = ν/F.
fn squeeze_error(theta: f64, steps: usize) -> f64 {
    let (u0, load) = (0.1, 1.0);
    let nu = 1.5 * PI;
    let p = LawParams { theta, ..params(1e8) };
    let dt = nu / load / steps as f64;
    let mut hist = squeeze_history(u0, load);
    let mut worst: f64 = 0.0;
    for s in 1..=steps {
        let (_, f) = quasi_static_step(&mut hist, &p, load, dt);
        assert!(!f.in_contact && f.f_cn == V3::zeros());
        let exact = u0 * (-load * s as f64 * dt / nu).exp();
        worst = worst.max((hist.u / exact - 1.0).abs());
    }
    worst
}

/// Memo §8: under a constant load the film closes as u0 exp(−F t/ν), whatever k.
#[test]
fn squeeze_film_decays_exponentially() {
    let err = squeeze_error(0.5, 1000);
    assert!(err < 1e-6, "θ = 0.5: relative error {err}");
    // Backward Euler is first order: halving dt halves the error.
    let e1 = squeeze_error(1.0, 100);
    let e2 = squeeze_error(1.0, 200);
    assert!(e1 > 1e-3, "the θ = 1 error should be visible: {e1}");
    let order = (e1 / e2).log2();
    assert!((order - 1.0).abs() < 0.05, "θ = 1: observed order {order} ({e1}, {e2})");
}

/// Memo §8: at rest under a load, u = ε − F/k_ε and the surface deflection is F/k.
#[test]
fn resting_gap_under_load() {
    for &(theta, keps) in &[(1.0, 1.0), (0.5, 2.5)] {
        let p = LawParams { theta, keps, ..params(1e4) };
        let load = 100.0;
        let mut hist = squeeze_history(0.1, load);
        let mut last = None;
        for _ in 0..4000 {
            last = Some(quasi_static_step(&mut hist, &p, load, 1e-3));
        }
        let (g, f) = last.unwrap();
        let k = p.e_modulus;
        let u_rest = p.eps - load / (p.keps * k);
        assert!((hist.u / u_rest - 1.0).abs() < 1e-9, "θ = {theta}: u = {} vs {u_rest}", hist.u);
        assert!(((hist.u - g) / (load / k) - 1.0).abs() < 1e-8, "deflection {}", hist.u - g);
        assert!(f.in_contact);
        assert!((f.f_cn.norm() / load - 1.0).abs() < 1e-9);
        assert!(f.f_ln.norm() < 1e-8 * load, "lubrication force at rest {}", f.f_ln.norm());
    }
}

/// A fresh pair starts from u = g (no force) or, overlapping, from a closed film.
#[test]
fn fresh_pair_initialisation() {
    let p = params(1e6);
    let mut hist = PairHistory::new();
    let gm = PairGeom { n: V3::y(), gap: 0.3, r1: 1.0, r2: 1.0 };
    let f = interact(&gm, &at_rest(), &mut hist, &p, 1e-5);
    assert!(hist.initialised && (hist.u - 0.3).abs() < 1e-15);
    assert!(f.total().norm() < 1e-9 && !f.in_contact);
    let mut hist = PairHistory::new();
    let gm = PairGeom { gap: -0.01, ..gm };
    let f = interact(&gm, &at_rest(), &mut hist, &p, 1e-5);
    assert!(hist.u > 0.0 && hist.u < p.eps && f.in_contact);
    let fy = f.total().y;
    assert!(fy < 0.0 && fy.is_finite(), "overlapping new pair pushes 1 along −n: {fy}");
    // The first step is backward Euler whatever θ.
    let mut fresh = PairHistory::new();
    let half = LawParams { theta: 0.5, ..p };
    assert_eq!(interact(&gm, &at_rest(), &mut fresh, &half, 1e-5), f);
}

/// Relaxes a static pair until u is converged, returning its history.
fn relaxed(gm: &PairGeom, p: &LawParams) -> PairHistory {
    let mut hist = PairHistory::new();
    for _ in 0..5000 {
        interact(gm, &at_rest(), &mut hist, p, 1e-3);
    }
    hist
}

/// Eq. 5: below μ_m F_C the tangential contact is a spring, above it slides at
/// exactly μ_m F_C; unloading is elastic again; losing contact resets it.
#[test]
fn coulomb_threshold() {
    let p = params(1e4);
    let gm = PairGeom { n: V3::x(), gap: 0.0, r1: 1.0, r2: 1.0 };
    let mut hist = relaxed(&gm, &p);
    let (ks, dt, v) = (0.3 * 1e4, 1e-3, 0.1);
    let kin = PairKin { v2: V3::new(0.0, 0.0, v), ..at_rest() };
    let mut slid = false;
    for m in 1..=300 {
        let f = interact(&gm, &kin, &mut hist, &p, dt);
        assert!(f.in_contact);
        let cap = p.mu_m * f.f_cn.norm();
        assert!((cap - 40.0).abs() < 1e-9, "F_C = k_ε(ε − U) = 100: cap {cap}");
        let spring = ks * v * dt * m as f64;
        assert!(f.f_ct.x == 0.0 && f.f_ct.y == 0.0 && f.f_ct.z > 0.0);
        if spring < cap {
            assert!((f.f_ct.z / spring - 1.0).abs() < 1e-12, "stick at step {m}: {} vs {spring}", f.f_ct.z);
        } else {
            slid = true;
            assert!((f.f_ct.z / cap - 1.0).abs() < 1e-14, "slide at step {m}: {} vs {cap}", f.f_ct.z);
        }
    }
    assert!(slid);
    let back = PairKin { v2: V3::new(0.0, 0.0, -v), ..at_rest() };
    for m in 1..=10 {
        let f = interact(&gm, &back, &mut hist, &p, dt);
        let expect = 40.0 - ks * v * dt * m as f64;
        assert!((f.f_ct.z - expect).abs() < 1e-9, "elastic unloading {} vs {expect}", f.f_ct.z);
    }
    // Closing while sliding: the film carries a large share of the normal load,
    // and the cap still uses the contact part only.
    let fast = PairKin { v2: V3::new(0.0, 0.0, 10.0), ..at_rest() };
    for m in 1..=20 {
        let closing = PairGeom { gap: -5e-4 * m as f64, ..gm };
        let f = interact(&closing, &fast, &mut hist, &p, dt);
        if m > 3 {
            assert!(f.f_ln.norm() > 0.1 * f.f_cn.norm(), "film force too small to test: {}", f.f_ln.norm());
        }
        assert!((f.f_ct.norm() / (p.mu_m * f.f_cn.norm()) - 1.0).abs() < 1e-14, "cap uses F_C only");
    }
    let apart = PairGeom { gap: 0.5, ..gm };
    for _ in 0..200 {
        interact(&apart, &at_rest(), &mut hist, &p, dt);
    }
    let f = interact(&apart, &at_rest(), &mut hist, &p, dt);
    assert!(!f.in_contact && f.f_ct == V3::zeros() && hist.fs_contact == V3::zeros());
}

/// Co-rotation error of the shear contact force of a pair turning rigidly.
fn rigid_rotation_error(dt: f64) -> f64 {
    let p = params(1e4);
    let (r1, r2) = (1.0, 1.1);
    let n0 = V3::new(1.0, 0.5, -0.3).normalize();
    let x1 = V3::new(0.3, -0.2, 0.1);
    let x2 = x1 + n0 * (r1 + r2 + 0.005);
    let mut hist = relaxed(&geom(x1, x2, r1, r2), &p);
    // A tangential force at half the Coulomb cap.
    let t0 = n0.cross(&V3::z()).normalize();
    let fc = p.keps * p.e_modulus * 2.0 * r1 * r2 / (r1 + r2) * (p.eps - hist.u);
    hist.fs_contact = t0 * (0.5 * p.mu_m * fc);
    let f0 = hist.fs_contact;
    let omega = V3::new(0.3, -0.7, 0.5);
    let total_angle = 1.8;
    let steps = (total_angle / omega.norm() / dt).round() as usize;
    let mut worst: f64 = 0.0;
    let mut fcn0 = None;
    for s in 1..=steps {
        let rot = nalgebra::Rotation3::new(omega * (s as f64 * dt));
        let (y1, y2) = (rot * x1, rot * x2);
        let kin = PairKin { v1: omega.cross(&y1), v2: omega.cross(&y2), w1: omega, w2: omega };
        let f = interact(&geom(y1, y2, r1, r2), &kin, &mut hist, &p, dt);
        assert!(f.in_contact);
        let fcn = *fcn0.get_or_insert(f.f_cn.norm());
        assert!((f.f_cn.norm() / fcn - 1.0).abs() < 1e-12, "|F_C,n| changed");
        assert!((f.f_ct.norm() / f0.norm() - 1.0).abs() < 1e-12, "|F_C,s| changed: {}", f.f_ct.norm());
        assert!(f.f_ls.norm() < 1e-10, "v_s ≠ 0 in a rigid motion: {}", f.f_ls.norm());
        worst = worst.max((f.f_ct - rot * f0).norm() / f0.norm());
    }
    worst
}

/// Eq. 4: a pair in contact turning as a rigid body keeps |F_C,n| and |F_C,s|
/// and its shear force co-rotates; v_s = 0 so no shear lubrication either.
#[test]
fn rigid_rotation_corotates_contact_forces() {
    let e1 = rigid_rotation_error(2e-3);
    let e2 = rigid_rotation_error(1e-3);
    // Dropping the twist about n would give an O(1) error here.
    // Second order in dt (about 2e-8 at dt = 1e-3 over 1.8 rad).
    assert!(e2 < 1e-6, "direction error {e2}");
    assert!(e2 < 0.35 * e1, "no second-order convergence with dt: {e1} → {e2}");
}

/// Deterministic generator for the random-pair tests (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        (crate::rng::splitmix64(&mut self.0) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn vec(&mut self, scale: f64) -> V3 {
        V3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0)) * scale
    }
}

struct RandomPair {
    x1: V3,
    x2: V3,
    gm: PairGeom,
    kin: PairKin,
    hist: PairHistory,
}

/// A random pair, in contact or not, with a history built by a few random steps.
fn random_pair(rng: &mut Rng, p: &LawParams, dt: f64) -> RandomPair {
    let (r1, r2) = (rng.range(0.85, 1.15), rng.range(0.85, 1.15));
    let n = rng.vec(1.0).normalize();
    let gap = if rng.next() < 0.5 { rng.range(-0.02, 0.02) } else { rng.range(0.02, 0.8) };
    let x1 = rng.vec(5.0);
    let x2 = x1 + n * (r1 + r2 + gap);
    let gm = geom(x1, x2, r1, r2);
    let mut hist = PairHistory::new();
    for _ in 0..5 {
        let kin = PairKin { v1: rng.vec(1.0), v2: rng.vec(1.0), w1: rng.vec(1.0), w2: rng.vec(1.0) };
        interact(&gm, &kin, &mut hist, p, dt);
    }
    let kin = PairKin { v1: rng.vec(1.0), v2: rng.vec(1.0), w1: rng.vec(1.0), w2: rng.vec(1.0) };
    RandomPair { x1, x2, gm, kin, hist }
}

/// Eqs. 10–12: force on 2 = −force on 1 (by construction: only the force on 1
/// is returned); angular momentum about the origin is conserved by the
/// tangential forces with mid-gap lever arms, and the rolling/twisting torques
/// are couples that balance on their own.
#[test]
fn angular_momentum_balances() {
    let mut rng = Rng(7);
    let dt = 1e-4;
    let mut contacts = 0;
    for _ in 0..300 {
        let p = LawParams { mu_m: rng.range(0.0, 1.0), theta: rng.range(0.5, 1.0), ..params(1e4) };
        let mut pair = random_pair(&mut rng, &p, dt);
        let mut hist_off = pair.hist.clone();
        let f = interact(&pair.gm, &pair.kin, &mut pair.hist, &p, dt);
        let off = LawParams { couples: Couples::OFF, ..p };
        let g = interact(&pair.gm, &pair.kin, &mut hist_off, &off, dt);
        contacts += f.in_contact as usize;
        for r in [&f, &g] {
            let force = r.total();
            let scale = force.norm() * (pair.x1.norm() + pair.x2.norm()) + r.t1.norm() + r.t2.norm() + 1e-300;
            let l = r.t1 + r.t2 + pair.x1.cross(&force) + pair.x2.cross(&(-force));
            assert!(l.norm() < 1e-13 * scale, "angular momentum {l} (scale {scale})");
        }
        // The couple is the difference between the two runs: +T on 1, −T on 2.
        let (c1, c2) = (f.t1 - g.t1, f.t2 - g.t2);
        assert!((c1 + c2).norm() <= 1e-13 * c1.norm().max(1e-300));
        if pair.hist.u < 0.5 * (pair.gm.r1 + pair.gm.r2) {
            assert!(c1.norm() > 0.0, "rolling/twisting torque missing below h = a");
        }
    }
    assert!(contacts > 50, "too few contacts sampled: {contacts}");
}

/// The lubrication forces and torques dissipate: shear power = −c_t |v_s|²,
/// couple power −T·ω ≤ 0, and the normal film dashpot F_L u̇ = −ν u̇²/u ≤ 0.
#[test]
fn lubrication_dissipates() {
    let mut rng = Rng(11);
    let dt = 1e-4;
    for _ in 0..300 {
        let p = LawParams { theta: rng.range(0.5, 1.0), ..params(1e4) };
        let mut pair = random_pair(&mut rng, &p, dt);
        let f = interact(&pair.gm, &pair.kin, &mut pair.hist, &p, dt);
        let k = &pair.kin;
        let (n, gap, r1, r2) = (pair.gm.n, pair.gm.gap, pair.gm.r1, pair.gm.r2);
        let (l1, l2) = (r1 + 0.5 * gap, r2 + 0.5 * gap);
        let a = 0.5 * (r1 + r2);
        let arm = n.cross(&f.f_ls);
        let p_shear = f.f_ls.dot(&(k.v1 - k.v2)) + (arm * l1).dot(&k.w1) + (arm * l2).dot(&k.w2);
        let dv = k.v2 - k.v1 - (k.w1 * l1 + k.w2 * l2).cross(&n);
        let vs = dv - n * n.dot(&dv);
        let ct = lub_shear::coefficient(1.0, a, pair.hist.u.max(TANGENTIAL_GAP_FLOOR * p.eps));
        let expect = -ct * vs.norm_squared();
        assert!(p_shear <= 1e-12 * expect.abs(), "shear lubrication generates power {p_shear}");
        assert!((p_shear - expect).abs() <= 1e-10 * expect.abs().max(1e-300), "{p_shear} vs {expect}");
        let couple = f.t1 - n.cross(&(f.f_ct + f.f_ls)) * l1;
        let p_couple = couple.dot(&(k.w1 - k.w2));
        assert!(p_couple <= 0.0, "rolling/twisting torque generates power {p_couple}");
        let fl = -f.f_ln.dot(&n);
        let p_film = fl * pair.hist.udot;
        let nu = 1.5 * PI * a * a;
        let film = -nu * pair.hist.udot * pair.hist.udot / pair.hist.u;
        assert!(p_film <= 1e-9 * fl.abs().max(1.0), "film dashpot generates power {p_film}");
        assert!((p_film - film).abs() <= 1e-6 * film.abs() + 1e-9, "F_L ≠ −ν u̇/u: {p_film} vs {film}");
    }
}

/// Physical sign of the lever-arm torque: sphere 2 sits above 1 (n = +y) and
/// moves towards +x: 1 is dragged towards +x and spins about −z, so that its
/// top moves towards +x; 2 spins about −z too (its bottom is dragged back).
#[test]
fn shear_drag_spins_the_right_way() {
    let p = LawParams { couples: Couples::OFF, ..params(1e6) };
    let gm = PairGeom { n: V3::y(), gap: 0.1, r1: 1.0, r2: 1.0 };
    let mut hist = PairHistory::new();
    let kin = PairKin { v2: V3::x(), ..at_rest() };
    let f = interact(&gm, &kin, &mut hist, &p, 1e-5);
    assert!(f.f_ls.x > 0.0 && f.t1.z < 0.0 && f.t2.z < 0.0);
    assert!((f.t1.z + 1.05 * f.f_ls.x).abs() < 1e-12 * f.f_ls.x, "arm r1 + g/2");
    // Rolling: 2 spinning about +z drags 1 along (+z torque on 1).
    let p = params(1e6);
    let kin = PairKin { w2: V3::z(), ..at_rest() };
    let f = interact(&gm, &kin, &mut hist, &p, 1e-5);
    assert!(f.t1.z > 0.0 && f.t2.z < 0.0);
}

/// Normal force history along g(t) = 0.03 + 0.025 cos t (in and out of asperity
/// contact), returning the (contact, lubrication) force samples.
fn normal_history(scheme: NormalScheme, theta: f64, dt: f64) -> Vec<(f64, f64)> {
    let p = LawParams { normal: scheme, theta, ..params(1e3) };
    let mut hist = PairHistory::new();
    let steps = (2.0 * PI / dt).round() as usize;
    (0..=steps)
        .map(|s| {
            let gm = PairGeom { n: V3::x(), gap: 0.03 + 0.025 * (s as f64 * dt).cos(), r1: 1.0, r2: 1.0 };
            let f = interact(&gm, &at_rest(), &mut hist, &p, dt);
            (f.f_cn.norm(), -f.f_ln.x)
        })
        .collect()
}

fn max_diff(a: &[(f64, f64)], b: &[(f64, f64)]) -> (f64, f64) {
    let mut d = (0.0f64, 0.0f64);
    let mut scale = 0.0f64;
    for (x, y) in a.iter().zip(b) {
        d.0 = d.0.max((x.0 - y.0).abs());
        d.1 = d.1.max((x.1 - y.1).abs());
        scale = scale.max(x.0.abs() + x.1.abs());
    }
    (d.0 / scale, d.1 / scale)
}

/// The implicit scheme and the explicit oracle converge to the same solution.
#[test]
fn implicit_matches_explicit_oracle() {
    let exp1 = normal_history(NormalScheme::Explicit, 1.0, 1e-3);
    let exp2 = normal_history(NormalScheme::Explicit, 1.0, 5e-4);
    let contact = exp1.iter().filter(|s| s.0 > 0.0).count();
    assert!(contact > 100 && contact < exp1.len() - 100, "trajectory must enter and leave contact");
    for theta in [1.0, 0.5] {
        let imp1 = normal_history(NormalScheme::Implicit, theta, 1e-3);
        let imp2 = normal_history(NormalScheme::Implicit, theta, 5e-4);
        let d1 = max_diff(&imp1, &exp1);
        let d2 = max_diff(&imp2, &exp2);
        assert!(d1.0 < 1e-2 && d1.1 < 1e-2, "θ = {theta}: {d1:?}");
        assert!(d2.0 < 0.6 * d1.0 && d2.1 < 0.6 * d1.1, "θ = {theta}: no convergence {d1:?} → {d2:?}");
    }
}

/// Memo §3 bounds for the defaults (St = 1e-2, E = 1e6, ϵ = 0.02, z = 6), by hand:
/// m = (4π/3)·0.01, I = 0.4 m; √(m/(6·1.3e6)); √(I/(6·3e5)); c_t at the floor h = 0.1ε = 0.002:
/// 18.585, 1/(6 c_t (1/m + 1/I)); the exact rolling couple c_r(0.002) = π (3/5 + (63/125)·0.002) ln 500
/// = 11.734, I/(6 c_r); explicit min(m ε/(6ν), 2ν/k_n).
#[test]
fn dt_limits_for_the_defaults() {
    let mut p = LawParams::from_params(&crate::Params::default());
    let m = 4.0 * PI / 3.0 * 0.01;
    let i = 0.4 * m;
    let d = dt_limits(&p, m, i, 1.0, 6.0);
    let close = |x: f64, y: f64| (x / y - 1.0).abs() < 1e-9;
    assert!(close(d.elastic, 7.328194765622871e-05), "{d:?}");
    assert!(close(d.rotational_elastic, 9.648016727443567e-05), "{d:?}");
    assert!(close(d.shear_damping, 0.00010732872673729866), "{d:?}");
    assert!(close(d.rolling_damping, 2.3798713345875592e-04), "{d:?}");
    assert_eq!(d.explicit_normal, None);
    assert_eq!(d.min(), d.elastic);
    p.normal = NormalScheme::Explicit;
    let d = dt_limits(&p, m, i, 1.0, 6.0);
    assert!(close(d.explicit_normal.unwrap(), 9.424777960769379e-06), "{d:?}");
    p.couples = Couples::OFF;
    assert_eq!(dt_limits(&p, m, i, 1.0, 6.0).rolling_damping, f64::INFINITY);
}

/// Jeffrey & Onishi (1984)'s near-contact resistance of two spheres of radius
/// ratio λ = a₂/a₁ (Townsend 2018 lists the same forms): the coefficients of
/// ln(1/ξ), ξ = gap/a, in the functions the pairwise law can be held to.
/// Forces in units of 6πηa, torques from translation in 4πηa², torques from
/// rotation in 8πηa³ (a₁ = a, Jeffrey & Onishi's scalings).
struct JeffreyOnishi {
    /// Y^A₁₁: tangential translation of 1 (2 at rest), force on 1.
    ya11: f64,
    /// Y^B₁₁: the same translation, torque on 1.
    yb11: f64,
    /// Y^C₁₁: rotation of 1 ⊥ n (2 at rest), torque on 1.
    yc11: f64,
    /// Y^C₁₂: rotation of 2 ⊥ n, torque on 1 (at λ = 1, scaled by (a₁ + a₂)³/8 = a³).
    yc12: f64,
}

impl JeffreyOnishi {
    fn log_coefficients(l: f64) -> Self {
        let l1 = 1.0 + l;
        JeffreyOnishi {
            ya11: 4.0 / 15.0 * l * (2.0 + l + 2.0 * l * l) / l1.powi(3),
            yb11: -1.0 / 5.0 * l * (4.0 + l) / (l1 * l1),
            yc11: 2.0 / 5.0 * l / l1,
            yc12: 4.0 / 5.0 * l * l / l1.powi(4),
        }
    }
}

/// Two equal spheres at rest but for the motion `kin`, film gap h (no
/// contact, no normal motion): the torque on 1 about z (η γ̇ a³) and the
/// force on 1 along z (η γ̇ a²), n = x.
fn two_sphere(p: &LawParams, kin: &PairKin, h: f64) -> (f64, f64) {
    let gm = PairGeom { n: V3::x(), gap: h, r1: 1.0, r2: 1.0 };
    let mut hist = PairHistory { u: h, initialised: true, ..PairHistory::new() };
    let f = interact(&gm, kin, &mut hist, p, 1e-6);
    assert!((hist.u / h - 1.0).abs() < 1e-9, "the film moved: {} vs {h}", hist.u);
    (f.t1.z, (f.f_ls + f.f_ct).z)
}

/// The slope d(·)/d ln(1/ξ) of the torque and the force between ξ = 1e-3 and 1e-4:
/// the singular part alone (the O(1) terms cancel, the ξ ln ξ ones are < 0.5 %).
fn log_slope(p: &LawParams, kin: &PairKin) -> (f64, f64) {
    let (t1, f1) = two_sphere(p, kin, 1e-3);
    let (t2, f2) = two_sphere(p, kin, 1e-4);
    let d = 10f64.ln();
    ((t2 - t1) / d, (f2 - f1) / d)
}

/// Eqs. 7–9 against the exact two-sphere hydrodynamics. Singular parts of the
/// torque on 1 (units πηa³ per unit of ω), Jeffrey & Onishi against the law:
///
/// | mode | Jeffrey & Onishi | exact | Eq. 8 as printed | FlowEngine | off |
/// |---|---|---|---|---|---|
/// | 1 turns, 2 at rest: 8 Y^C₁₁ | 8/5 | 1 + 3/5 | 1 + 3/2 | 1 + 3/20 | 1 |
/// | both turn alike: 8 (Y^C₁₁ + Y^C₁₂) | 2 | 2 | 2 | 2 | 2 |
/// | rolling, ω₁ = −ω₂: 8 (Y^C₁₁ − Y^C₁₂) | 6/5 | 2 · 3/5 | 2 · 3/2 | 2 · 3/20 | 0 |
///
/// (the "1" is the shear force of Eq. 7 with its lever arm, the rest the
/// rolling couple of the reading). Eq. 7 matches Y^A₁₁ and Y^B₁₁ (tangential
/// translation: force π, torque π); only the exact rolling coefficient,
/// 3/5 = 4 · (3/20), matches the three rotation modes at once.
#[test]
fn two_sphere_rotation_against_jeffrey_onishi() {
    use crate::{RollingKind as R, TwistingKind as T};
    let jo = JeffreyOnishi::log_coefficients(1.0);
    let z = V3::z();
    let turn1 = PairKin { w1: z, ..at_rest() };
    let alike = PairKin { w1: z, w2: z, ..at_rest() };
    let rolling = PairKin { w1: z, w2: -z, ..at_rest() };
    let slide = PairKin { v1: z, ..at_rest() };
    // Torques on 1 resist: −8πηa³ (Y^C₁₁ ω₁ + Y^C₁₂ ω₂).
    let want = [-8.0 * PI * jo.yc11, -8.0 * PI * (jo.yc11 + jo.yc12), -8.0 * PI * (jo.yc11 - jo.yc12)];
    assert!((want[0] / PI + 1.6).abs() < 1e-12 && (want[2] / PI + 1.2).abs() < 1e-12);
    let mut p = params(1e6);
    p.eps = 1e-7; // no asperity contact, and the tangential gap floor (0.1 ε) far below the gaps
    for (reading, wrong_by) in [(R::Exact, 0.0), (R::Eq8, 0.56), (R::FlowEngine, 0.28), (R::Off, 0.37)] {
        p.couples = Couples::of(reading, T::Eq9);
        let got = [log_slope(&p, &turn1).0, log_slope(&p, &alike).0, log_slope(&p, &rolling).0];
        let worst = (0..3).map(|k| (got[k] / want[k] - 1.0).abs()).fold(0.0, f64::max);
        if reading == R::Exact {
            assert!(worst < 5e-3, "{reading:?}: {got:?} vs Jeffrey & Onishi {want:?}");
        } else {
            assert!(worst > wrong_by, "{reading:?} should miss by > {wrong_by}: {got:?} vs {want:?}");
        }
        // Co-rotation has no relative rotation: the couple is absent in every reading.
        assert!((got[1] / want[1] - 1.0).abs() < 5e-3, "{reading:?}: {got:?} vs {want:?}");
    }
    // Tangential translation of 1 (U = z, n = x): force −6πηa Y^A₁₁ U along z, and a
    // torque of magnitude 4πηa² |Y^B₁₁| along n × U = −y.
    p.couples = Couples::of(R::Exact, T::Eq9);
    let (_, fz) = log_slope(&p, &slide);
    assert!((fz / (-6.0 * PI * jo.ya11) - 1.0).abs() < 5e-3, "force {fz} vs {}", -6.0 * PI * jo.ya11);
    let ty = |h: f64| {
        let gm = PairGeom { n: V3::x(), gap: h, r1: 1.0, r2: 1.0 };
        let mut hist = PairHistory { u: h, initialised: true, ..PairHistory::new() };
        interact(&gm, &slide, &mut hist, &p, 1e-6).t1.y
    };
    let slope = (ty(1e-4) - ty(1e-3)) / 10f64.ln();
    assert!((slope.abs() / (4.0 * PI * jo.yb11.abs()) - 1.0).abs() < 5e-3, "torque {slope} vs {}", 4.0 * PI * jo.yb11);
    // The Goldman–Cox–Brenner wall limit (λ → ∞) of the same functions: 8πηa³ (2/5) ln(1/ξ).
    assert!((JeffreyOnishi::log_coefficients(1e9).yc11 - 0.4).abs() < 1e-8);
}

/// `stick_lubrication = false` removes Eq. 7 from a contact while its spring is
/// below the Coulomb cap, and only then: out of contact, and once the contact
/// slides, the shear lubrication is the same as with the default.
#[test]
fn stick_lubrication_off_only_while_sticking() {
    let on = params(1e4);
    let off = LawParams { stick_lubrication: false, ..on };
    let gm = PairGeom { n: V3::x(), gap: 0.0, r1: 1.0, r2: 1.0 };
    let (mut h_on, mut h_off) = (relaxed(&gm, &on), relaxed(&gm, &on));
    let kin = PairKin { v2: V3::new(0.0, 0.0, 0.1), ..at_rest() };
    let (mut stuck, mut slid) = (0, 0);
    for _ in 0..300 {
        let a = interact(&gm, &kin, &mut h_on, &on, 1e-3);
        let b = interact(&gm, &kin, &mut h_off, &off, 1e-3);
        assert!(a.in_contact && b.in_contact);
        assert_eq!(a.f_ct, b.f_ct, "the spring does not depend on the lubrication");
        assert!(a.f_ls.norm() > 0.0);
        if a.f_ct.norm() < on.mu_m * a.f_cn.norm() * (1.0 - 1e-9) {
            stuck += 1;
            assert_eq!(b.f_ls, V3::zeros());
        } else {
            slid += 1;
            assert_eq!(a.f_ls, b.f_ls);
        }
    }
    assert!(stuck > 10 && slid > 10, "stuck {stuck}, slid {slid}");
    let apart = PairGeom { gap: 0.1, ..gm };
    let (mut h1, mut h2) = (PairHistory::new(), PairHistory::new());
    let a = interact(&apart, &kin, &mut h1, &on, 1e-3);
    let b = interact(&apart, &kin, &mut h2, &off, 1e-3);
    assert!(!a.in_contact && a.f_ls.norm() > 0.0 && a.f_ls == b.f_ls);
}

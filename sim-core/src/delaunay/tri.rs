//! The incremental regular triangulation (Bowyer–Watson with exact predicates).
//!
//! Input points 0..n are inserted in Hilbert-curve order into a bounding
//! tetrahedron of four zero-weight *dummy* vertices (ids n..n+4) far outside
//! the points' bounding box. Each insertion walks (visibility walk, which
//! terminates in a regular triangulation by Edelsbrunner's acyclicity theorem)
//! from the last created tetrahedron to one containing the point; a point not in
//! conflict with it is hidden (redundant) and is not a vertex. Otherwise the
//! conflict region (the tetrahedra whose orthogonal sphere the point violates,
//! connected through faces) is removed and its boundary faces are coned to the
//! point; vertices inside the region become hidden. The new tetrahedra are never
//! flat: a point coplanar with a boundary face would have the same power test in
//! both tetrahedra of that face.
//!
//! Tetrahedra touching a dummy are kept; the others are regular tetrahedra of
//! the input (empty power sphere with respect to every input point). Near the
//! convex hull a few tetrahedra of the input's own regular triangulation may be
//! replaced by dummy tetrahedra; the periodic layer discards that region.

use super::predicates::{exact_conflict, in_conflict, orient, power_filter_packed, P3};
use super::DelaunayError;

const NONE: u32 = u32::MAX;

/// One tetrahedron: vertices (positively oriented) and the neighbour opposite each vertex.
#[derive(Clone, Copy, Debug)]
struct Tet {
    v: [u32; 4],
    n: [u32; 4],
    /// 2 × the insertion during which it was last visited, plus 1 if it was
    /// in conflict then (next to the vertices: a visit reads both).
    stamp: u32,
}

/// A face of the conflict region's boundary: the new tetrahedron's vertices,
/// the face slot opposite the new point, and the outer neighbour and its slot.
#[derive(Clone, Copy, Debug)]
struct Boundary {
    v: [u32; 4],
    slot: u8,
    outer: u32,
    outer_slot: u8,
}

/// A tetrahedron's vertices and its four neighbours' vertices (`None` on the hull).
pub type Adjacent = ([u32; 4], [Option<[u32; 4]>; 4]);

/// A regular (weighted Delaunay) triangulation of weighted points in 3D.
#[derive(Clone, Debug)]
pub struct Regular {
    pts: Vec<P3>,
    w: Vec<f64>,
    key: Vec<u64>,
    n: usize,
    tets: Vec<Tet>,
    free: Vec<u32>,
    hidden: Vec<bool>,
    /// Position and weight of each point, packed for the power tests.
    pw: Vec<[f64; 4]>,
    vstamp: Vec<u32>,
    round: u32,
    last: u32,
    rng: u64,
    // Scratch of one insertion.
    stack: Vec<u32>,
    cavity: Vec<u32>,
    boundary: Vec<Boundary>,
    table: Vec<(u64, u32, u32)>,
    /// Power tests evaluated and orientation tests of the walks (counters).
    pub stats: Stats,
}

/// Work counters of a build.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stats {
    /// Orientation tests in the point-location walks.
    pub walk_orients: u64,
    /// Power tests.
    pub power_tests: u64,
    /// Power tests the floating-point filter left to the exact arithmetic.
    pub exact_tests: u64,
}

impl Regular {
    /// Triangulates `points` with weights `weights` (w = r² for spheres).
    /// `keys` order the symbolic perturbation (distinct; default: the index).
    pub fn new(points: &[P3], weights: &[f64], keys: Option<&[u64]>) -> Result<Regular, DelaunayError> {
        let n = points.len();
        if weights.len() != n || keys.is_some_and(|k| k.len() != n) {
            return Err(DelaunayError::Length { points: n, other: weights.len() });
        }
        if n >= (u32::MAX / 2) as usize {
            return Err(DelaunayError::TooMany(n));
        }
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        let mut wmax = 0.0f64;
        for (i, p) in points.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) || !weights[i].is_finite() {
                return Err(DelaunayError::NotFinite(i));
            }
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            wmax = wmax.max(weights[i].abs());
        }
        if n == 0 {
            (lo, hi) = ([0.0; 3], [1.0; 3]);
        }
        let c: P3 = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        let ext = (0..3).map(|k| hi[k] - lo[k]).fold(1.0, f64::max) + wmax.sqrt();
        // A regular tetrahedron (±1, ±1, ±1 with an even number of minus signs)
        // scaled by s contains the ball of radius s/√3 ≫ the box.
        let s = 1e3 * ext;
        let mut pts = points.to_vec();
        for d in [[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]] {
            pts.push([c[0] + s * d[0], c[1] + s * d[1], c[2] + s * d[2]]);
        }
        let mut w = weights.to_vec();
        w.extend([0.0; 4]);
        let mut key: Vec<u64> = match keys {
            Some(k) => k.to_vec(),
            None => (0..n as u64).collect(),
        };
        key.extend((0..4).map(|k| u64::MAX - 3 + k));
        let pw = pts.iter().zip(&w).map(|(p, &w)| [p[0], p[1], p[2], w]).collect();
        let mut t = Regular {
            pts,
            w,
            pw,
            key,
            n,
            tets: Vec::with_capacity(7 * n + 16),
            free: vec![],
            hidden: vec![false; n + 4],
            vstamp: vec![0; n + 4],
            round: 0,
            last: 0,
            rng: 0x9E37_79B9_7F4A_7C15,
            stack: vec![],
            cavity: vec![],
            boundary: vec![],
            table: vec![],
            stats: Stats::default(),
        };
        let (a, b, cc, d) = (n as u32, n as u32 + 1, n as u32 + 2, n as u32 + 3);
        let v = if t.orient_ids([a, b, cc, d]) > 0.0 { [a, b, cc, d] } else { [b, a, cc, d] };
        t.tets.push(Tet { v, n: [NONE; 4], stamp: 0 });
        for i in brio_order(points, lo, hi) {
            t.insert(i as u32);
        }
        Ok(t)
    }

    /// Inserts more points (ids n..n + m after the current n input points;
    /// the four dummies move to ids n + m..n + m + 4). The result is the
    /// triangulation that [`Regular::new`] would give for all points with the
    /// same dummies (it does not depend on the insertion order). The dummies
    /// stay where the first points put them, so the new points must lie within
    /// 100 × the first points' extent of their centre.
    pub fn extend(&mut self, points: &[P3], weights: &[f64], keys: Option<&[u64]>) -> Result<(), DelaunayError> {
        let (n0, m) = (self.n, points.len());
        if weights.len() != m || keys.is_some_and(|k| k.len() != m) {
            return Err(DelaunayError::Length { points: m, other: weights.len() });
        }
        if n0 + m >= (u32::MAX / 2) as usize {
            return Err(DelaunayError::TooMany(n0 + m));
        }
        let dummies: Vec<P3> = self.pts[n0..].to_vec();
        let c: P3 = std::array::from_fn(|k| 0.25 * dummies.iter().map(|d| d[k]).sum::<f64>());
        // The dummies are at c + s (±1, ±1, ±1) with s = 10³ × the extent.
        let reach = 0.1 * (0..3).map(|k| (dummies[0][k] - c[k]).abs()).fold(0.0, f64::max);
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        for (i, p) in points.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) || !weights[i].is_finite() {
                return Err(DelaunayError::NotFinite(n0 + i));
            }
            if (0..3).any(|k| (p[k] - c[k]).abs() > reach) {
                return Err(DelaunayError::OutOfReach(n0 + i));
            }
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if m == 0 {
            return Ok(());
        }
        let shift = m as u32;
        for t in self.tets.iter_mut().filter(|t| t.v[0] != NONE) {
            for x in t.v.iter_mut() {
                if *x as usize >= n0 {
                    *x += shift;
                }
            }
        }
        self.pts.truncate(n0);
        self.pts.extend_from_slice(points);
        self.pts.extend(dummies);
        self.w.truncate(n0);
        self.w.extend_from_slice(weights);
        self.w.extend([0.0; 4]);
        self.pw = self.pts.iter().zip(&self.w).map(|(p, &w)| [p[0], p[1], p[2], w]).collect();
        let dkeys: Vec<u64> = self.key[n0..].to_vec();
        self.key.truncate(n0);
        match keys {
            Some(k) => self.key.extend_from_slice(k),
            None => self.key.extend(n0 as u64..(n0 + m) as u64),
        }
        self.key.extend(dkeys);
        self.hidden.truncate(n0);
        self.hidden.resize(n0 + m + 4, false);
        self.vstamp.resize(n0 + m + 4, 0);
        self.n = n0 + m;
        for i in brio_order(points, lo, hi) {
            self.insert((n0 + i) as u32);
        }
        Ok(())
    }

    fn orient_ids(&self, v: [u32; 4]) -> f64 {
        let p = |k: usize| &self.pts[v[k] as usize];
        orient(p(0), p(1), p(2), p(3))
    }

    #[inline]
    fn conflicts(&mut self, t: u32, q: u32) -> bool {
        self.stats.power_tests += 1;
        let v = self.tets[t as usize].v;
        let pw = &self.pw;
        let q = q as usize;
        let (d, bound) = power_filter_packed(std::array::from_fn(|k| &pw[v[k] as usize]), &pw[q]);
        if d > bound {
            return true;
        }
        if d < -bound {
            return false;
        }
        self.stats.exact_tests += 1;
        let (p, w, key) = (&self.pts, &self.w, &self.key);
        let pv = std::array::from_fn(|k| &p[v[k] as usize]);
        let wv = std::array::from_fn(|k| w[v[k] as usize]);
        let keys = [key[v[0] as usize], key[v[1] as usize], key[v[2] as usize], key[v[3] as usize], key[q]];
        exact_conflict(pv, wv, &p[q], w[q], keys)
    }

    /// A tetrahedron whose closure contains point q (visibility walk).
    fn locate(&mut self, q: u32) -> u32 {
        let mut t = self.last;
        let mut from = NONE;
        let pq = self.pts[q as usize];
        'walk: loop {
            self.rng ^= self.rng << 13;
            self.rng ^= self.rng >> 7;
            self.rng ^= self.rng << 17;
            let start = (self.rng >> 40) as usize % 4;
            let tet = self.tets[t as usize];
            for s in 0..4 {
                let i = (start + s) % 4;
                let nb = tet.n[i];
                if nb == from || nb == NONE {
                    continue;
                }
                let mut p: [&P3; 4] = std::array::from_fn(|k| &self.pts[tet.v[k] as usize]);
                p[i] = &pq;
                self.stats.walk_orients += 1;
                if orient(p[0], p[1], p[2], p[3]) < 0.0 {
                    from = t;
                    t = nb;
                    continue 'walk;
                }
            }
            return t;
        }
    }

    fn alloc(&mut self, tet: Tet) -> u32 {
        match self.free.pop() {
            Some(i) => {
                self.tets[i as usize] = tet;
                i
            }
            None => {
                self.tets.push(tet);
                (self.tets.len() - 1) as u32
            }
        }
    }

    fn insert(&mut self, q: u32) {
        self.round += 1;
        let round = self.round;
        let t0 = self.locate(q);
        if !self.conflicts(t0, q) {
            self.hidden[q as usize] = true;
            return;
        }
        self.tets[t0 as usize].stamp = 2 * round + 1;
        self.stack.clear();
        self.cavity.clear();
        self.boundary.clear();
        self.stack.push(t0);
        while let Some(c) = self.stack.pop() {
            self.cavity.push(c);
            let tet = self.tets[c as usize];
            for i in 0..4 {
                let nb = tet.n[i];
                let inside = if nb == NONE {
                    false
                } else if self.tets[nb as usize].stamp >> 1 == round {
                    self.tets[nb as usize].stamp & 1 == 1
                } else {
                    let x = self.conflicts(nb, q);
                    self.tets[nb as usize].stamp = 2 * round + x as u32;
                    if x {
                        self.stack.push(nb);
                    }
                    x
                };
                if !inside {
                    let mut v = tet.v;
                    v[i] = q;
                    let outer_slot = if nb == NONE {
                        0
                    } else {
                        self.tets[nb as usize].n.iter().position(|&m| m == c).expect("neighbours are mutual") as u8
                    };
                    self.boundary.push(Boundary { v, slot: i as u8, outer: nb, outer_slot });
                }
            }
        }
        // Vertices on the boundary stay; the others of the region become hidden.
        for b in &self.boundary {
            for &x in &b.v {
                self.vstamp[x as usize] = round;
            }
        }
        for k in 0..self.cavity.len() {
            let c = self.cavity[k] as usize;
            for x in self.tets[c].v {
                if self.vstamp[x as usize] != round {
                    self.vstamp[x as usize] = round;
                    self.hidden[x as usize] = true;
                }
            }
            self.tets[c].v[0] = NONE;
            self.free.push(c as u32);
        }
        // Cone the boundary to q; link the new tetrahedra through the edges
        // opposite q in their shared faces (open addressing on the edge key).
        let nb_faces = self.boundary.len();
        // 3F/2 distinct edges: load ≤ 3/8.
        let size = (4 * nb_faces).next_power_of_two().max(16);
        self.table.clear();
        self.table.resize(size, (u64::MAX, NONE, 0));
        let mask = size - 1;
        for k in 0..nb_faces {
            let b = self.boundary[k];
            let id = self.alloc(Tet { v: b.v, n: [NONE; 4], stamp: 2 * round });
            self.tets[id as usize].n[b.slot as usize] = b.outer;
            if b.outer != NONE {
                self.tets[b.outer as usize].n[b.outer_slot as usize] = id;
            }
            for j in 0..4 {
                if j == b.slot as usize {
                    continue;
                }
                // The face opposite v_j holds q and the edge of the two other vertices.
                let mut e = [NONE; 2];
                let mut m = 0;
                for (k2, &x) in b.v.iter().enumerate() {
                    if k2 != j && k2 != b.slot as usize {
                        e[m] = x;
                        m += 1;
                    }
                }
                let key = ((e[0].min(e[1]) as u64) << 32) | e[0].max(e[1]) as u64;
                let mut h = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as usize & mask;
                loop {
                    let slot = self.table[h];
                    if slot.0 == u64::MAX {
                        self.table[h] = (key, id, j as u32);
                        break;
                    }
                    if slot.0 == key {
                        self.tets[id as usize].n[j] = slot.1;
                        self.tets[slot.1 as usize].n[slot.2 as usize] = id;
                        break;
                    }
                    h = (h + 1) & mask;
                }
            }
            self.last = id;
        }
    }

    /// Number of input points (dummies excluded).
    pub fn n_points(&self) -> usize {
        self.n
    }

    /// Whether vertex id `v` is one of the four bounding dummies.
    pub fn is_dummy(&self, v: u32) -> bool {
        v as usize >= self.n
    }

    /// Input points that are not vertices (redundant in the power diagram).
    pub fn hidden(&self) -> &[bool] {
        &self.hidden[..self.n]
    }

    /// All live tetrahedra, dummy ones included (positively oriented).
    pub fn all_tets(&self) -> impl Iterator<Item = [u32; 4]> + '_ {
        self.tets.iter().filter(|t| t.v[0] != NONE).map(|t| t.v)
    }

    /// Insertions so far (a mark for [`Regular::tets_visited_since`]).
    pub fn insertions(&self) -> u32 {
        self.round
    }

    /// Live tetrahedra created or tested during an insertion after `mark`
    /// ([`Regular::insertions`]): every tetrahedron created since is among them.
    pub fn tets_visited_since(&self, mark: u32) -> impl Iterator<Item = [u32; 4]> + '_ {
        self.tets.iter().filter(move |t| t.v[0] != NONE && t.stamp >> 1 > mark).map(|t| t.v)
    }

    /// Tetrahedra with four input vertices.
    pub fn finite_tets(&self) -> impl Iterator<Item = [u32; 4]> + '_ {
        self.all_tets().filter(|v| v.iter().all(|&x| (x as usize) < self.n))
    }

    /// Position of vertex `v` (dummies included).
    pub fn point(&self, v: u32) -> &P3 {
        &self.pts[v as usize]
    }

    /// Weight of vertex `v`.
    pub fn weight(&self, v: u32) -> f64 {
        self.w[v as usize]
    }

    /// Perturbation key of vertex `v`.
    pub fn key(&self, v: u32) -> u64 {
        self.key[v as usize]
    }

    /// Edges between input points, (i, j) with i < j, sorted, unique.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut e = Vec::with_capacity(8 * self.n);
        for v in self.all_tets() {
            for a in 0..4 {
                for b in a + 1..4 {
                    let (x, y) = (v[a], v[b]);
                    if !self.is_dummy(x) && !self.is_dummy(y) {
                        e.push((x.min(y), x.max(y)));
                    }
                }
            }
        }
        e.sort_unstable();
        e.dedup();
        e
    }

    /// Exact check that tetrahedron `v` is not in conflict with point `q`
    /// (`true`: q respects its empty power sphere). Vertices of `v` pass.
    pub fn respects(&self, v: [u32; 4], q: u32) -> bool {
        if v.contains(&q) {
            return true;
        }
        let qq = q as usize;
        !in_conflict(
            std::array::from_fn(|k| &self.pts[v[k] as usize]),
            std::array::from_fn(|k| self.w[v[k] as usize]),
            &self.pts[qq],
            self.w[qq],
            [self.key(v[0]), self.key(v[1]), self.key(v[2]), self.key(v[3]), self.key[qq]],
        )
    }

    /// Exact orientation of tetrahedron `v` (> 0 for every live tetrahedron).
    pub fn orientation(&self, v: [u32; 4]) -> f64 {
        self.orient_ids(v)
    }

    /// Neighbour ids of each live tetrahedron's faces, for structural checks:
    /// (tetrahedron vertices, neighbour vertices or `None` on the outer hull).
    pub fn adjacency(&self) -> Vec<Adjacent> {
        self.tets
            .iter()
            .filter(|t| t.v[0] != NONE)
            .map(|t| (t.v, std::array::from_fn(|i| (t.n[i] != NONE).then(|| self.tets[t.n[i] as usize].v))))
            .collect()
    }

    /// Orthogonal (power) sphere of tetrahedron `v`: centre c and squared radius
    /// R² with |p_i − c|² − w_i = R² for its four vertices (floating point).
    pub fn power_sphere(&self, v: [u32; 4]) -> (P3, f64) {
        let p0 = self.pts[v[0] as usize];
        let w0 = self.w[v[0] as usize];
        let mut a = [[0.0; 3]; 3];
        let mut r = [0.0; 3];
        for k in 0..3 {
            let p = self.pts[v[k + 1] as usize];
            let d = [p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]];
            a[k] = d;
            // 2 d·x = |d|² − (w_k − w0), x = c − p0.
            r[k] = 0.5 * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - (self.w[v[k + 1] as usize] - w0));
        }
        let det = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d0 = det(&a);
        let mut x = [0.0; 3];
        for col in 0..3 {
            let mut m = a;
            for row in 0..3 {
                m[row][col] = r[row];
            }
            x[col] = det(&m) / d0;
        }
        let c = [p0[0] + x[0], p0[1] + x[1], p0[2] + x[2]];
        (c, x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - w0)
    }
}

/// Insertion order (BRIO, Amenta, Choi & Rote 2003, as CGAL's `spatial_sort`):
/// the points in a fixed pseudo-random order, then the last 7/8 sorted along a
/// Hilbert curve, and the first 1/8 recursively alike. Each round fills the
/// space evenly, so an insertion does not meet the frontier of the points
/// inserted so far (whose tetrahedra reach the far dummies and are all in
/// conflict with a point just outside it), and within a round consecutive
/// points are close, so the walks are short. The triangulation does not depend
/// on the order (exact predicates with symbolic perturbation).
fn brio_order(points: &[P3], lo: P3, hi: P3) -> Vec<usize> {
    let keys = hilbert_keys(points, lo, hi);
    let mut order: Vec<usize> = (0..points.len()).collect();
    // Fisher–Yates with a fixed xorshift seed.
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    for i in (1..order.len()).rev() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        order.swap(i, (s % (i as u64 + 1)) as usize);
    }
    let mut end = order.len();
    while end > 0 {
        let start = if end > 64 { end / 8 } else { 0 };
        order[start..end].sort_unstable_by_key(|&i| keys[i]);
        end = start;
    }
    order
}

/// Hilbert index of each point on a curve of 2¹⁰ cells per axis over the box.
fn hilbert_keys(points: &[P3], lo: P3, hi: P3) -> Vec<u64> {
    const BITS: u32 = 10;
    let scale: [f64; 3] = std::array::from_fn(|k| {
        let e = hi[k] - lo[k];
        if e > 0.0 {
            ((1u32 << BITS) - 1) as f64 / e
        } else {
            0.0
        }
    });
    points
        .iter()
        .map(|p| {
            let x: [u32; 3] = std::array::from_fn(|k| ((p[k] - lo[k]) * scale[k]) as u32);
            hilbert_index(x, BITS)
        })
        .collect()
}

/// Hilbert index of a 3D cell (Skilling 2004, "Programming the Hilbert curve").
fn hilbert_index(mut x: [u32; 3], bits: u32) -> u64 {
    let m = 1u32 << (bits - 1);
    // Inverse undo.
    let mut q = m;
    while q > 1 {
        let p = q - 1;
        for i in 0..3 {
            if x[i] & q != 0 {
                x[0] ^= p;
            } else {
                let t = (x[0] ^ x[i]) & p;
                x[0] ^= t;
                x[i] ^= t;
            }
        }
        q >>= 1;
    }
    // Gray encode.
    for i in 1..3 {
        x[i] ^= x[i - 1];
    }
    let mut t = 0;
    let mut q = m;
    while q > 1 {
        if x[2] & q != 0 {
            t ^= q - 1;
        }
        q >>= 1;
    }
    for xi in x.iter_mut() {
        *xi ^= t;
    }
    // Interleave the transposed bits.
    let mut h = 0u64;
    for b in (0..bits).rev() {
        for xi in &x {
            h = (h << 1) | ((xi >> b) & 1) as u64;
        }
    }
    h
}

//! The paper's lubrication graph (§II C): a 3D regular triangulation of the
//! spheres (weights w = r², the dual of their power diagram), periodic by ghost
//! copies (Lees–Edwards images shifted by δ in x), and a neighbour finder whose
//! pairs are its edges.
//!
//! **Why our own.** `spade`, the triangulation crate named in the design, is
//! 2D only and has no weights. The Rust 3D crates are slow (pure-Rust
//! `delaunay`, ~100–250 points/s) or bindings without weights (`tritet`) or
//! needing libclang (`qhull`).
//!
//! **Predicates** ([`predicates`]): orientation is Shewchuk's adaptive exact
//! orient3d from the `robust` crate (already a dependency of `spade`); it has no
//! power test, so the power test (orient of the lifted points, h = |x|² − w)
//! is ours: a floating-point filter with a proven error bound and an exact
//! expansion-arithmetic fallback, with symbolic perturbation of the lifts
//! ordered by a per-point key, so that no test ever returns zero. Lattices,
//! cospherical points and duplicated points are handled exactly.
//!
//! **Algorithm** ([`tri`]): incremental Bowyer–Watson in BRIO order (random
//! rounds, each sorted along a Hilbert curve) inside a far bounding tetrahedron, visibility walk from the last created
//! tetrahedron, conflict region grown through faces, hidden (redundant)
//! points detected and kept out of the vertex set.
//!
//! **Periodicity** ([`periodic`]): ghost images in a padded box, keys
//! invariant under the image lattice, and a verified padding (every image
//! inside the grown orthogonal sphere of a tetrahedron touching an original
//! sphere is a vertex; the missing ones are inserted into the triangulation and
//! the check repeated).
//!
//! **Finder** ([`finder`]): edges of the last triangulation ∪ pairs with gap
//! below `sure_gap` (0.75a: for equal spheres every pair with gap < 2(√2 − 1)a
//! ≈ 0.83a is an edge, §9); the triangulation is rebuilt when some pair within
//! the edge length may have moved by `tolerance` (0.3a) relative to the mean
//! shear (the skin bound of [`crate::neighbours::Skin`]) or every `max_calls`
//! calls; the stale edges this leaves are measured and documented there.
//!
//! **Speed** (`cargo run --release -p sim-core --example delaunay_rate`, and
//! `-- phases` for the work counters): about 1.2·10⁵ points/s for the plain
//! triangulation at N = 1000–20 000 on a loaded 2-core host (CGAL's regular
//! triangulation: ≈ 8·10⁴), with 44 power tests and 13 orientation tests per
//! point; the periodic one also triangulates the ghosts (0.35–1.11 per sphere
//! with the default 3a band, 0.6–2.2 with 5a, from N = 20 000 down to 1000).
//! Figures against the earlier code: `docs/benchmarks.md`.
//! Exactly degenerate inputs are slow: on a simple cubic lattice most power
//! tests are exactly zero and go through the expansion arithmetic and the
//! perturbation, ≈ 6·10³ points/s (`-- lattice 17`).

pub mod finder;
pub mod periodic;
pub mod predicates;
pub mod rate;
pub mod tri;

pub use finder::{DelaunayConfig, DelaunayFinder, Stale};
pub use periodic::Periodic;
pub use tri::Regular;

/// Errors of the triangulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error, serde::Serialize, serde::Deserialize)]
pub enum DelaunayError {
    /// Input arrays of different lengths.
    #[error("triangulation input: {points} points but {other} weights/keys/flags")]
    Length {
        /// Number of points.
        points: usize,
        /// Length of the other array.
        other: usize,
    },
    /// More points than the u32 vertex ids allow.
    #[error("triangulation input: {0} points, at most 2^31 allowed")]
    TooMany(usize),
    /// A coordinate or weight is NaN or infinite.
    #[error("triangulation input: point {0} has a non-finite coordinate or radius")]
    NotFinite(usize),
    /// A point added by [`Regular::extend`] is too far from the first points.
    #[error("triangulation input: added point {0} is beyond 100 × the first points' extent")]
    OutOfReach(usize),
    /// The ghost band needed exceeds the images the keys can index.
    #[error(
        "periodic triangulation: ghost band {pad} a exceeds the limit {limit} a (cell too small for its spheres?)"
    )]
    Padding {
        /// Band tried.
        pad: f64,
        /// Largest band allowed.
        limit: f64,
    },
}

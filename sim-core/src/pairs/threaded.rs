//! The threaded form of the pair stage (steps that are not sampling steps):
//! the chunks of the arrays in parallel into per-pair totals (list order),
//! then the smallest gap and the virial sum in list order, then each body
//! sums its pairs in list order through the incidence lists, in parallel
//! over bodies: the serial path's order of additions, hence its bits.

use super::kernel::{lane3, run_chunk, Batch, Bodies, StepLaws};
use super::store::{SoaPairs, CHUNK};
use crate::real::Isa;
use crate::state::V3;
use rayon::prelude::*;

/// What the accumulation needs of one pair: total force on 1, torques on 1
/// and 2, the gap, d_y; `active` false for a pair beyond the cutoff.
#[derive(Clone, Copy, Debug, Default)]
struct Lite {
    tot: V3,
    t1: V3,
    t2: V3,
    gap: f64,
    dy: f64,
    active: bool,
}

/// Scratch of the threaded path, reused between steps.
#[derive(Default)]
pub(super) struct Scratch {
    /// Per-pair totals, in list order.
    lite: Vec<Lite>,
    /// Incidence of the pair list: for body b, `incid[start[b]..start[b+1]]`
    /// are `2·pair + side` (side 0: b is the pair's i, 1: its j) in list order.
    incid: Vec<u32>,
    start: Vec<u32>,
    /// Number of pairs the incidence was built for; `None` when stale.
    incid_pairs: Option<usize>,
    /// One batch per chunk (kept: a fresh batch per task would cost a memset per chunk and step).
    batches: Vec<Batch>,
}

impl Scratch {
    /// The pair list changed: the incidence must be rebuilt.
    pub(super) fn pairs_changed(&mut self) {
        self.incid_pairs = None;
    }

    /// Builds the incidence of the pairs `keys` (bodies i, j, in list order)
    /// over `bodies` bodies (counting sort, so each body's list is in list order).
    fn build_incidence(&mut self, keys: impl Iterator<Item = (u32, u32)>, n_pairs: usize, bodies: usize) {
        self.start.clear();
        self.start.resize(bodies + 1, 0);
        let keys: Vec<(u32, u32)> = keys.collect();
        for &(i, j) in &keys {
            self.start[i as usize + 1] += 1;
            self.start[j as usize + 1] += 1;
        }
        for b in 0..bodies {
            self.start[b + 1] += self.start[b];
        }
        self.incid.clear();
        self.incid.resize(2 * n_pairs, 0);
        let mut next: Vec<u32> = self.start[..bodies].to_vec();
        for (idx, &(i, j)) in keys.iter().enumerate() {
            for (side, body) in [(0, i), (1, j)] {
                let slot = &mut next[body as usize];
                self.incid[*slot as usize] = 2 * idx as u32 + side;
                *slot += 1;
            }
        }
        self.incid_pairs = Some(n_pairs);
    }
}

/// What the threaded path finds besides the forces: the first pair with the
/// smallest gap and the virial sum Σ F_y d_y in list order (`super::PairStats`).
pub(super) struct Totals {
    pub min_gap: f64,
    pub min_pair: (u32, u32),
    pub virial_yy: f64,
}

/// The threaded pair stage on the arrays `soa`.
#[allow(clippy::too_many_arguments)]
pub(super) fn pair_forces(
    pool: &rayon::ThreadPool,
    isa: Isa,
    bodies: &Bodies,
    laws: &StepLaws,
    soa: &mut SoaPairs,
    scratch: &mut Scratch,
    force: &mut [V3],
    torque: &mut [V3],
) -> Totals {
    let mut stats = Totals { min_gap: f64::INFINITY, min_pair: (0, 0), virial_yy: 0.0 };
    const BODY_CHUNK: usize = 256;
    let n = soa.n;
    if scratch.incid_pairs != Some(n) {
        scratch.build_incidence(soa.keys(), n, force.len());
    }
    scratch.batches.resize_with(soa.chunks.len(), Batch::default);
    scratch.lite.resize(n, Lite::default());
    let (lite, batches) = (&mut scratch.lite, &mut scratch.batches);
    let (incid, start) = (&scratch.incid, &scratch.start);
    // One parallel region for both passes (the workers are woken once per step).
    pool.install(|| {
        // Per chunk: the first pair with the smallest gap (as the serial scan finds it).
        let mins: Vec<(f64, usize)> = soa
            .chunks
            .par_iter_mut()
            .zip(lite.par_chunks_mut(CHUNK))
            .zip(batches.par_iter_mut())
            .enumerate()
            .map(|(c, ((chunk, ls), b))| {
                // No clearing pass over all pairs: every chunk marks its entries itself.
                for l in ls.iter_mut() {
                    l.active = false;
                }
                run_chunk(isa, chunk, bodies, laws, b, false, |r, _, _, b: &Batch, l| {
                    ls[r] = Lite {
                        tot: lane3(&b.tot, l),
                        t1: lane3(&b.t1, l),
                        t2: lane3(&b.t2, l),
                        gap: b.gap[l],
                        dy: b.d[1][l],
                        active: true,
                    }
                });
                let mut m = (f64::INFINITY, c * CHUNK);
                for (o, l) in ls.iter().enumerate() {
                    if l.active && l.gap < m.0 {
                        m = (l.gap, c * CHUNK + o);
                    }
                }
                m
            })
            .collect();
        for (gap, idx) in mins {
            if gap < stats.min_gap {
                let c = &soa.chunks[idx / CHUNK];
                let k = c.slot_of[idx % CHUNK] as usize;
                stats.min_gap = gap;
                stats.min_pair = (c.i[k], c.j[k]);
            }
        }
        // In list order, as the serial path adds it.
        for l in lite.iter().filter(|l| l.active) {
            stats.virial_yy += l.tot.y * l.dy;
        }
        let lite = &*lite;
        force.par_chunks_mut(BODY_CHUNK).zip(torque.par_chunks_mut(BODY_CHUNK)).enumerate().for_each(
            |(c, (fs, ts))| {
                for (o, (f, t)) in fs.iter_mut().zip(ts.iter_mut()).enumerate() {
                    let body = c * BODY_CHUNK + o;
                    for &e in &incid[start[body] as usize..start[body + 1] as usize] {
                        let l = &lite[(e >> 1) as usize];
                        if !l.active {
                            continue;
                        }
                        if e & 1 == 0 {
                            *f += l.tot;
                            *t += l.t1;
                        } else {
                            *f -= l.tot;
                            *t += l.t2;
                        }
                    }
                }
            },
        );
    });
    stats
}

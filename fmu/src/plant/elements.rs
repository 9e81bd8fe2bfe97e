//! The net's element loop: each element's internal force (elastic and damping) and its block
//! of the Newton matrix, evaluated in fixed runs of consecutive elements on the plant's
//! threads and summed in run order, so that results do not depend on the thread count.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use nalgebra::{Matrix3, SMatrix};

use super::helpers::Helpers;
use super::{SlotMap, NEWTON_BENDING_TANGENT};
use crate::ancf::element::{
    element_force, with_tangent_pairs, ElementMatrix, ElementVector, MembraneDamping,
    TangentRequest,
};
use crate::ancf::material::NetPlate;
use crate::ancf::mesh::{Mesh, MeshElement};
use crate::ancf::shape::N_GAUSS;
use crate::ancf::tangent_product::TangentPairs;

/// The element loop is cut into this many fixed runs of consecutive elements, evaluated on up
/// to `solver.threads` threads and summed in run order: results do not depend on the thread
/// count (a restored FMU state resumes bit-identically whatever it is). In a residual-only
/// evaluation the threads share the element forces chunk by chunk instead, and the forces are
/// then summed by the same runs in the same order.
pub const ELEMENT_RUNS: usize = 4;

/// Elements a thread takes at a time in a residual-only evaluation ([`NetElements::forces`]).
const FORCE_CHUNK: usize = 8;

/// Matrix values of one element at most: 144 slot pairs of 3 x 3 when all its slots are free
/// (fewer with slave slots, see [`element_entries`]; a capacity hint).
pub(super) const VALUES_PER_ELEMENT: usize = 1296;

/// What one run of elements adds to the net rows.
pub(super) struct ElementPart {
    /// `h Q` over every slot (N s).
    pub(super) impulse: Vec<f64>,
    /// The largest single term (N s).
    pub(super) scale: f64,
}

/// The net's element forces of one residual evaluation: `h Q(x_θ, v_θ)` per slot and, with the
/// slot maps, the values of `G_aᵀ (M + h (h θ² K + θ C)) G_b` per element slot pair (over
/// [`Plant::element_keys`]).
#[derive(Clone)]
pub(super) struct NetElements {
    pub(super) mesh: Arc<Mesh>,
    pub(super) material: NetPlate,
    /// Stiffness-proportional damping `beta` (s).
    pub(super) beta: f64,
    /// Areal density (kg/m^2).
    pub(super) rho: f64,
    /// Step (s).
    pub(super) h: f64,
    pub(super) req: TangentRequest,
    /// The elastic membrane resultants of every element at the step's start (N/m per Gauss
    /// point), for the stress-rate damping.
    pub(super) damping_start: Arc<Vec<[[f64; 3]; N_GAUSS]>>,
    /// The time from the step's start to the θ-point, θ h (s).
    pub(super) damping_elapsed: f64,
}

impl NetElements {
    /// The membrane damping of element `el`: its stress rate over the step to the θ-point.
    fn damping(&self, el: usize) -> MembraneDamping<'_> {
        MembraneDamping::StressRate {
            start: &self.damping_start[el],
            elapsed: self.damping_elapsed,
        }
    }
}

impl NetElements {
    /// The [`ELEMENT_RUNS`] parts, in run order, on `threads` threads (the caller's and
    /// `threads - 1` of `helpers`), and what `meanwhile` returns: the caller runs it once the
    /// helpers have their work, then joins the element loop.
    ///
    /// - With `maps` (a Newton matrix is assembled), thread `w` takes a contiguous share of the
    ///   runs. The caller's matrix values go straight into `values` (when given), the helpers'
    ///   are appended in order.
    /// - Without, [`NetElements::shared_forces`]: the threads take [`FORCE_CHUNK`] elements at
    ///   a time, whichever is free, so that the helpers carry more of the loop while the caller
    ///   is busy with `meanwhile`; the element forces are then summed run by run in mesh order,
    ///   as with the fixed shares.
    pub(super) fn forces<R>(
        &self,
        helpers: &Helpers,
        threads: usize,
        xt: &Arc<Vec<f64>>,
        vt: &Arc<Vec<f64>>,
        maps: Option<&Arc<Vec<SlotMap>>>,
        values: Option<(&mut Vec<f64>, &mut Vec<Vec<f64>>)>,
        meanwhile: impl FnOnce() -> R,
    ) -> (Vec<ElementPart>, R) {
        let n = self.mesh.elements.len();
        let runs: Vec<std::ops::Range<usize>> = (0..ELEMENT_RUNS)
            .map(|k| k * n / ELEMENT_RUNS..(k + 1) * n / ELEMENT_RUNS)
            .collect();
        let workers = threads.clamp(1, ELEMENT_RUNS);
        let Some(maps) = maps else {
            return self.shared_forces(helpers, workers, xt, vt, &runs, meanwhile);
        };
        let share = |w: usize| w * ELEMENT_RUNS / workers..(w + 1) * ELEMENT_RUNS / workers;
        let (mut own, mut own_spare) = (Vec::new(), Vec::new());
        let (first, spare) = values.unwrap_or((&mut own, &mut own_spare));
        spare.resize_with(workers.saturating_sub(1).max(spare.len()), Vec::new);
        let pending: Vec<_> = (1..workers)
            .map(|w| {
                let (net, xt, vt, maps) = (self.clone(), xt.clone(), vt.clone(), maps.clone());
                let runs = runs[share(w)].to_vec();
                let mut vals = std::mem::take(&mut spare[w - 1]);
                helpers.run(w - 1, move || {
                    let elements = runs[runs.len() - 1].end - runs[0].start;
                    vals.clear();
                    vals.reserve(elements * VALUES_PER_ELEMENT);
                    let parts: Vec<ElementPart> = runs
                        .iter()
                        .map(|r| net.run(r.clone(), &xt, &vt, &maps, &mut vals))
                        .collect();
                    (parts, vals)
                })
            })
            .collect();
        let during = meanwhile();
        let mut parts: Vec<ElementPart> = runs[share(0)]
            .iter()
            .map(|r| self.run(r.clone(), xt, vt, maps, first))
            .collect();
        for (w, job) in pending.into_iter().enumerate() {
            let (more, vals) = job.wait();
            parts.extend(more);
            first.extend_from_slice(&vals);
            spare[w] = vals;
        }
        (parts, during)
    }

    /// [`NetElements::forces`] without a matrix on `workers` threads (one: the caller alone):
    /// the elements in chunks of [`FORCE_CHUNK`] taken by whichever thread is free (the caller
    /// once `meanwhile` is done), then the impulses of `runs` summed element by element in mesh
    /// order.
    fn shared_forces<R>(
        &self,
        helpers: &Helpers,
        workers: usize,
        xt: &Arc<Vec<f64>>,
        vt: &Arc<Vec<f64>>,
        runs: &[std::ops::Range<usize>],
        meanwhile: impl FnOnce() -> R,
    ) -> (Vec<ElementPart>, R) {
        let n = self.mesh.elements.len();
        let next = Arc::new(AtomicUsize::new(0));
        let claim = move |next: &AtomicUsize| {
            let start = next.fetch_add(1, Ordering::Relaxed) * FORCE_CHUNK;
            (start < n).then(|| start..(start + FORCE_CHUNK).min(n))
        };
        let pending: Vec<_> = (1..workers)
            .map(|w| {
                let (net, xt, vt, next) = (self.clone(), xt.clone(), vt.clone(), next.clone());
                helpers.run(w - 1, move || {
                    let mut done = Vec::new();
                    while let Some(chunk) = claim(&next) {
                        let mut f = vec![[0.0; 36]; chunk.len()];
                        with_tangent_pairs(|pairs| {
                            element_forces(&net, chunk.clone(), &xt, &vt, &mut f, pairs)
                        });
                        done.push((chunk.start, f));
                    }
                    done
                })
            })
            .collect();
        let during = meanwhile();
        let mut forces: Vec<ElementVector> = vec![[0.0; 36]; n];
        while let Some(chunk) = claim(&next) {
            with_tangent_pairs(|pairs| {
                element_forces(self, chunk.clone(), xt, vt, &mut forces[chunk], pairs)
            });
        }
        for job in pending {
            for (start, f) in job.wait() {
                forces[start..start + f.len()].copy_from_slice(&f);
            }
        }
        let parts = runs
            .iter()
            .map(|r| {
                let mut part = ElementPart {
                    impulse: vec![0.0; xt.len()],
                    scale: 0.0,
                };
                for el in r.clone() {
                    add_impulse(&mut part, &self.mesh.elements[el], self.h, &forces[el]);
                }
                part
            })
            .collect();
        (parts, during)
    }

    /// The elements `els`: internal force (elastic and Kelvin-Voigt) and the matrix values over
    /// the slot maps `maps` with the tangent of [`NEWTON_BENDING_TANGENT`].
    fn run(
        &self,
        els: std::ops::Range<usize>,
        xt: &[f64],
        vt: &[f64],
        maps: &[SlotMap],
        values: &mut Vec<f64>,
    ) -> ElementPart {
        with_tangent_pairs(|pairs| element_run(self, els, xt, vt, maps, values, pairs))
    }
}

/// [`NetElements::run`], compiled also for AVX2 with FMA and chosen at run time (the
/// `multiversion` crate): the same operations in the same order (Rust never fuses a multiply and
/// an add on its own), so both builds give the same bits.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn element_run(
    net: &NetElements,
    els: std::ops::Range<usize>,
    xt: &[f64],
    vt: &[f64],
    maps: &[SlotMap],
    values: &mut Vec<f64>,
    pairs: &mut TangentPairs,
) -> ElementPart {
    let (h, rho) = (net.h, net.rho);
    let mut part = ElementPart {
        impulse: vec![0.0; xt.len()],
        scale: 0.0,
    };
    let mut k: Box<ElementMatrix> = Box::new([[0.0; 36]; 36]);
    for el in els {
        let me = &net.mesh.elements[el];
        let table = &net.mesh.tables[me.table];
        let e = net.mesh.element_coords(xt, el);
        let ed = net.mesh.element_coords(vt, el);
        let mut f: ElementVector = [0.0; 36];
        element_force(
            table,
            &net.mesh.element_references[el],
            &net.material,
            &e,
            Some(&ed),
            net.beta,
            net.damping(el),
            &mut f,
            Some((&mut *k, net.req)),
            NEWTON_BENDING_TANGENT,
            pairs,
        );
        let block = |a: usize, b: usize| {
            let mab = rho * table.unit_mass[a][b];
            let mut blk = Matrix3::zeros();
            for i in 0..3 {
                for j in 0..3 {
                    blk[(i, j)] = h * k[3 * a + i][3 * b + j];
                }
                blk[(i, i)] += mab;
            }
            blk
        };
        element_entries(maps, me, block, |_, _, v| values.push(v));
        add_impulse(&mut part, me, h, &f);
    }
    part
}

/// The internal forces (elastic and Kelvin-Voigt, N) of the elements `els` into `out` (one
/// per element, each overwritten): [`element_run`]'s forces without the matrix, compiled also
/// for AVX2 with FMA. `pairs` is the thread's tangent buffer, taken outside so that no closure
/// of the thread-local's (compiled for the baseline) holds the loop.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn element_forces(
    net: &NetElements,
    els: std::ops::Range<usize>,
    xt: &[f64],
    vt: &[f64],
    out: &mut [ElementVector],
    pairs: &mut TangentPairs,
) {
    for (el, f) in els.zip(out.iter_mut()) {
        *f = [0.0; 36];
        element_force(
            &net.mesh.tables[net.mesh.elements[el].table],
            &net.mesh.element_references[el],
            &net.material,
            &net.mesh.element_coords(xt, el),
            Some(&net.mesh.element_coords(vt, el)),
            net.beta,
            net.damping(el),
            f,
            None,
            NEWTON_BENDING_TANGENT,
            pairs,
        );
    }
}

/// Adds element `me`'s impulse `h f` (N s) into `part`, and its largest term into the scale.
#[inline(always)]
fn add_impulse(part: &mut ElementPart, me: &MeshElement, h: f64, f: &ElementVector) {
    for a in 0..12 {
        let g = 9 * me.nodes[a / 3] + 3 * (a % 3);
        for c in 0..3 {
            part.impulse[g + c] += h * f[3 * a + c];
            part.scale = part.scale.max(h * f[3 * a + c].abs());
        }
    }
}

/// The entries `(row, col, value)` of `Σ_ab G_aᵀ B_ab G_b` over the 12 x 12 slot pairs of element
/// `me` (local slot `a` is coordinate `a % 3` of node `a / 3`; `block(a, b)` is the 3x3 block
/// `B_ab`), in a fixed order that depends only on the slots' roles, which
/// [`Plant::element_keys`] relies on:
///
/// - the blocks between free slots, pair by pair (3 x 3 each);
/// - for each free slot `a`, its coupling to the spacecraft summed over the element's slave
///   slots: the row block `Σ_b B_ab G_b` (3 x 6), then the column block `Σ_b G_bᵀ B_ba` (6 x 3);
/// - the spacecraft's block summed over the slave pairs, `Σ_ab G_aᵀ B_ab G_b` (6 x 6).
///
/// Every slave slot follows the spacecraft, so summing before emitting gives the same matrix
/// as one block per slot pair with fewer entries: at 2 m 138,096 values, 45 % of the 306,576 of
/// the pair by pair form, since 152 of the 504 slots are slaves.
pub(super) fn element_entries(
    maps: &[SlotMap],
    me: &MeshElement,
    block: impl Fn(usize, usize) -> Matrix3<f64>,
    mut put: impl FnMut(usize, usize, f64),
) {
    let map = |a: usize| &maps[3 * me.nodes[a / 3] + a % 3];
    let (mut free, mut slave) = ([0usize; 12], [0usize; 12]);
    let (mut n_free, mut n_slave) = (0, 0);
    for a in 0..12 {
        if map(a).free {
            free[n_free] = a;
            n_free += 1;
        } else {
            slave[n_slave] = a;
            n_slave += 1;
        }
    }
    let (free, slave) = (&free[..n_free], &slave[..n_slave]);
    for &a in free {
        for &b in free {
            let blk = block(a, b);
            let (ca, cb) = (map(a).col, map(b).col);
            for i in 0..3 {
                for j in 0..3 {
                    put(ca + i, cb + j, blk[(i, j)]);
                }
            }
        }
    }
    let Some(&first) = slave.first() else {
        return;
    };
    let isc = map(first).col;
    debug_assert!(
        slave.iter().all(|&b| map(b).col == isc),
        "every slave slot follows the spacecraft"
    );
    for &a in free {
        let ca = map(a).col;
        let mut row = SMatrix::<f64, 3, 6>::zeros();
        let mut col = SMatrix::<f64, 6, 3>::zeros();
        for &b in slave {
            let g = &map(b).g;
            row += block(a, b) * g;
            col += g.transpose() * block(b, a);
        }
        for i in 0..3 {
            for j in 0..6 {
                put(ca + i, isc + j, row[(i, j)]);
            }
        }
        for i in 0..6 {
            for j in 0..3 {
                put(isc + i, ca + j, col[(i, j)]);
            }
        }
    }
    let mut body = SMatrix::<f64, 6, 6>::zeros();
    for &a in slave {
        let mut row = SMatrix::<f64, 3, 6>::zeros();
        for &b in slave {
            row += block(a, b) * map(b).g;
        }
        body += map(a).g.transpose() * row;
    }
    for i in 0..6 {
        for j in 0..6 {
            put(isc + i, isc + j, body[(i, j)]);
        }
    }
}

/// Pushes `G_aᵀ B G_b` for the 3x3 block `B` between slots a and b.
pub(super) fn push_block(
    trip: &mut Vec<(usize, usize, f64)>,
    a: &SlotMap,
    b: &SlotMap,
    blk: &Matrix3<f64>,
) {
    block_entries(a, b, blk, |i, j, v| trip.push((i, j, v)));
}

/// The entries `(row, col, value)` of `G_aᵀ B G_b` for the 3x3 block `B` between slots a and
/// b, in a fixed order that depends only on the slots' columns and widths (3 for a free slot,
/// 6 for a slave one): [`Plant::element_keys`] relies on it.
#[inline]
fn block_entries(
    a: &SlotMap,
    b: &SlotMap,
    blk: &Matrix3<f64>,
    mut put: impl FnMut(usize, usize, f64),
) {
    if a.free && b.free {
        for i in 0..3 {
            for j in 0..3 {
                put(a.col + i, b.col + j, blk[(i, j)]);
            }
        }
        return;
    }
    let full = a.g.transpose() * blk * b.g;
    let (wa, wb) = (if a.free { 3 } else { 6 }, if b.free { 3 } else { 6 });
    for i in 0..wa {
        for j in 0..wb {
            put(a.col + i, b.col + j, full[(i, j)]);
        }
    }
}

//! The sparse linear solve of one Newton iteration: a bordered (Schur complement) factorisation
//! of the coupled matrix, assembled from `(row, col, value)` triplets (duplicates summed).
//!
//! # Why bordered
//! The plant's unknowns are `[v_f (3 per free net slot) | v_sc, w_sc | v_t, w_t]`. The
//! spacecraft's six columns and rows couple to every net slot (each slave slot follows the
//! spacecraft pose), so they are dense. A general sparse LU with partial pivoting bounds its fill
//! by the pattern of `Aᵀ A`, in which one dense row makes every column a neighbour of every other:
//! faer's LU of the whole 2 m matrix (1,068 unknowns) was a dense LU in disguise. Without the
//! trailing [`BORDER`] rigid-body unknowns the net-slot block `A11` is a banded-ish FEM matrix.
//! Measured by `benches/plant_solver.rs` (a factorisation with the symbolic analysis cached, on
//! the Newton matrices at t = 3 s; 2-core machine, 2026-12-17): 2 m mesh (1,068 unknowns)
//! 96-101 ms whole-matrix LU, 7.2-8.1 ms bordered with the Cholesky of the net block; 1 m mesh
//! (4,740 unknowns) 705-734 ms and 34.6-35.6 ms; one solve 1.8-1.9 ms and 0.23-0.30 ms,
//! 7.5-7.7 ms and 1.4-1.8 ms.
//!
//! # The scheme (block Gaussian elimination, exact up to roundoff)
//! With `A = [A11 A12; A21 A22]`, `A22` the `BORDER x BORDER` rigid-body block:
//!
//! - factorisation: sparse factorisation of `A11` (below), `W = A11⁻¹ A12` (one sparse solve
//!   per nonzero column of `A12`), Schur complement `S = A22 - A21 W`, dense LU of `S` with full
//!   pivoting;
//! - solve: `y = A11⁻¹ b1`, `x2 = S⁻¹ (b2 - A21 y)`, `x1 = y - W x2`.
//!
//! `A11` is the net's `Gᵀ (M + hθ C + h²θ² K) G` plus contact terms: structurally symmetric,
//! numerically symmetric up to the roundoff of its assembly except where friction couples the
//! nodes in contact, and positive definite through its mass part. So:
//!
//! - if `A11` is symmetric to roundoff (`max |a_ij - a_ji| <= SYMMETRY_TOL max |a_ij|`), its
//!   symmetric part is factorised by faer's sparse Cholesky `LLᵀ` (AMD ordering; at 1 m a quarter
//!   of `A11`'s LU time, as its fill follows `A11`'s pattern, not `Aᵀ A`'s); the solution is then
//!   that of a matrix within `SYMMETRY_TOL |A|` of `A`, i.e. exact up to roundoff. The
//!   factorisation is always supernodal: faer's automatic choice took the simplicial one for the
//!   2 m mesh's net block, and a whole bordered factorisation (scatter, Cholesky, `W`, Schur
//!   complement) then took 3.05-3.49 ms against 2.06-2.16 ms supernodal
//!   (`benches/plant_solver.rs`, 2-core machine, 2026-12-18; at 1 m both 13-14 ms, faer picks
//!   supernodal there itself);
//! - otherwise (friction in contact), or if `LLᵀ` finds the symmetric part not positive
//!   definite, the LU on the Cholesky's pattern with pivoting inside the supernodes
//!   ([`super::symmetric_lu`]): on the 2 m capture matrices at 7 s and 7.25 s a whole bordered
//!   factorisation took 2.3-2.6 ms against 4.6-5.0 ms with faer's LU (`benches/plant_solver.rs`,
//!   2-core machine, 2026-12-18), whose George-Ng fill bound is that of `Aᵀ A`. Over a 20 s
//!   escape run its pivots stayed above 4.5e-6 times the largest entry and its `L` below 1,930;
//! - if that restricted pivoting is refused (a pivot below its floor, `L` growing beyond its
//!   limit), faer's sparse LU (COLAMD column ordering, partial pivoting).
//!
//! Should `A11` fail both (singular), the whole matrix is factorised by faer's sparse LU instead
//! (the former solver; slower, same result). A matrix of at most `2 BORDER` unknowns is
//! factorised whole.
//!
//! # Symbolic cache
//! The symbolic work (the compressed pattern of `A11`, the position of every triplet in the
//! value buffer and of each entry's transpose, the Cholesky's or LU's symbolic analysis, done
//! when first needed) depends only on the list of `(row, col)` indices, which is the same from
//! step to step while the contact set does not change: it is kept and reused when the next list
//! is identical (compared entry by entry during the value scatter, so a different pattern can
//! never be mistaken for the cached one). A factorisation with a warm cache is one pass over the
//! triplets plus the numeric work. Results do not depend on whether the cache was hit (same
//! pattern, same ordering).
//!
//! The plant's matrix comes as an [`Assembly`]: the net elements' values over a pattern that
//! never changes (shared by [`Arc`], so it is compared by pointer, not entry by entry) and the
//! contact and rigid-body terms as triplets. When the contact set changes, only the triplets
//! are mapped again. On the 2 m escape scenario's 8.0-8.5 s window this took the run from 9.0 s
//! to 6.9 s against plain triplets (same iterations and factorisations): the element part is
//! about 90 % of the 340k entries (306,576 values; 30-40k contact triplets). Since d1ba0e8
//! the element loop sums each element's couplings to the spacecraft before emitting them
//! (`element_entries` in the plant), which leaves 138,096 values at 2 m.

use std::sync::{Arc, Mutex};

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::solvers::{FullPivLu, SolveCore};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par, Side};

use super::symmetric_lu::NumericSymmetricLu;
use super::symmetric_lu::SymbolicSymmetricLu;

// Sequential throughout (faer is built without rayon, see the workspace Cargo.toml): on these
// matrices threads cost more than they bring, and the FMU must not start a pool in its host.

/// Trailing unknowns eliminated by the Schur complement: the spacecraft's and the target's
/// velocities and angular velocities (`v_sc, w_sc, v_t, w_t`), the last 12 of the plant's layout.
pub const BORDER: usize = 12;

/// Largest asymmetry `max |a_ij - a_ji| / max |a_ij|` of the net-slot block for which its
/// symmetric part is factorised by Cholesky (a few hundred ulps: the assembly's roundoff).
pub const SYMMETRY_TOL: f64 = 256.0 * f64::EPSILON;

/// A matrix to factorise, in two parts whose entries are summed:
///
/// - `values` over a fixed `pattern` (`row << 32 | col` per value): the part whose indices are
///   the same at every assembly (the plant's net elements), so that its pattern is checked once
///   per [`Arc`] instead of entry by entry;
/// - `triplets` (`(row, col, value)`): the rest, whose pattern may change from one assembly to
///   the next (contact, the winch line, the rigid bodies).
#[derive(Clone, Copy)]
pub struct Assembly<'a> {
    /// The fixed part's pattern.
    pub pattern: &'a Arc<Vec<u64>>,
    /// Its values, one per pattern entry.
    pub values: &'a [f64],
    /// The free part.
    pub triplets: &'a [(usize, usize, f64)],
}

/// `row << 32 | col`.
pub fn pattern_key(row: usize, col: usize) -> u64 {
    ((row as u64) << 32) | col as u64
}

/// The `(row, col)` of a [`pattern_key`].
pub fn unkey(key: u64) -> (usize, usize) {
    ((key >> 32) as usize, (key & 0xffff_ffff) as usize)
}

impl Assembly<'_> {
    /// Every entry's `(row, col)`: the fixed part, then the triplets.
    fn keys(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.pattern
            .iter()
            .map(|&k| unkey(k))
            .chain(self.triplets.iter().map(|&(i, j, _)| (i, j)))
    }

    /// An error naming the first value that is not finite or triplet outside the `n x n`
    /// matrix (the fixed pattern's indices are checked when a symbolic entry is built for it).
    fn check(&self, n: usize) -> Result<(), String> {
        if self.values.len() != self.pattern.len() {
            return Err(format!(
                "newton matrix: {} values for a pattern of {}",
                self.values.len(),
                self.pattern.len()
            ));
        }
        if !all_finite(self.values) {
            let k = self
                .values
                .iter()
                .position(|v| !v.is_finite())
                .expect("a non-finite value");
            let (i, j) = unkey(self.pattern[k]);
            return Err(format!(
                "newton matrix: entry {k} at ({i}, {j}) is not finite"
            ));
        }
        for (k, &(i, j, v)) in self.triplets.iter().enumerate() {
            let k = k + self.values.len();
            if i >= n || j >= n {
                return Err(format!(
                    "newton matrix: entry {k} at ({i}, {j}) is outside the {n} x {n} matrix"
                ));
            }
            if !v.is_finite() {
                return Err(format!(
                    "newton matrix: entry {k} at ({i}, {j}) is not finite"
                ));
            }
        }
        Ok(())
    }
}

/// Whether every entry of `v` is finite: `x * 0` is NaN exactly for a non-finite `x`, and a
/// NaN stays in its lane's sum (eight independent lanes, so the loop vectorises).
pub(super) fn all_finite(v: &[f64]) -> bool {
    let mut lanes = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (l, x) in lanes.iter_mut().zip(c) {
            *l += x * 0.0;
        }
    }
    lanes.iter().chain(rest).all(|x| x.is_finite())
}

/// `max |v_i|` over the entries of `v` that are not NaN (0 for none), as
/// `v.iter().fold(0.0, |m, x| m.max(x.abs()))` gives it, in eight independent lanes: the max is
/// exact in any order, and one running max over 1e5 values was a chain of dependent steps.
pub(super) fn largest_abs(v: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (l, x) in lanes.iter_mut().zip(c) {
            *l = l.max(x.abs());
        }
    }
    lanes
        .iter()
        .chain(rest.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Where each entry of a pattern goes in the value buffer `[A11 (CSC) | A12 | A21 | A22]`
/// (dense blocks column-major).
struct ValueLayout<'a> {
    n1: usize,
    border: usize,
    nnz11: usize,
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
}

impl ValueLayout<'_> {
    /// The position of `(i, j)`; `None` if it is in `A11` but not in its pattern.
    fn position(&self, i: usize, j: usize) -> Option<usize> {
        let (n1, b, nnz11) = (self.n1, self.border, self.nnz11);
        Some(match (i < n1, j < n1) {
            (true, true) => {
                let col = &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]];
                self.col_ptr[j] + col.binary_search(&i).ok()?
            }
            (true, false) => nnz11 + i + n1 * (j - n1),
            (false, true) => nnz11 + n1 * b + (i - n1) + b * j,
            (false, false) => nnz11 + 2 * n1 * b + (i - n1) + b * (j - n1),
        })
    }
}

/// Symbolic structure of one pattern and one split (`border` trailing unknowns).
struct SymbolicEntry {
    n: usize,
    border: usize,
    /// The fixed part's pattern ([`Assembly::pattern`]).
    pattern: Arc<Vec<u64>>,
    /// Position of each fixed value in the value buffer ([`ValueLayout`]).
    pattern_scatter: Vec<usize>,
    /// Which entries of `A11`'s pattern the fixed part covers, and how many.
    pattern_cover: (Vec<bool>, usize),
    /// The triplets' pattern: `row << 32 | col` per triplet, in the caller's order.
    index: Vec<u64>,
    /// Position of each triplet's value in the value buffer.
    scatter: Vec<usize>,
    /// Nonzeros of `A11`'s compressed pattern.
    nnz11: usize,
    a11: SymbolicSparseColMat<usize>,
    /// Position of `(j, i)` for the entry `(i, j)` of `A11`'s pattern; `None` if the pattern is
    /// not structurally symmetric.
    transpose: Option<Vec<usize>>,
    /// Cholesky analysis, supernodal (on first use).
    llt: Option<Arc<SymbolicCholesky<usize>>>,
    /// LU analysis (on first use).
    lu: Option<Arc<SymbolicLu<usize>>>,
    /// The LU on the Cholesky's pattern (on first use; structurally symmetric patterns only).
    symmetric_lu: Option<Arc<SymbolicSymmetricLu>>,
    /// The numeric factorisations' workspace (LU or Cholesky) and the requirement it was sized
    /// for, kept across the factorisations of one analysis: allocated fresh (several MB at
    /// 2 m) it cost fresh pages at every factorisation.
    scratch: Option<(StackReq, MemBuffer)>,
    /// Numeric LU storage of dropped factorisations, reused by the next ones ([`LuPool`]).
    lu_pool: LuPool,
}

/// Numeric LU factors given back by dropped factorisations (at most [`LU_POOL_SIZE`]), so that
/// the next factorisation of the same analysis writes into storage of the right size instead of
/// growing fresh vectors.
type LuPool = Arc<Mutex<Vec<Box<NumericLu<usize, f64>>>>>;

/// Numeric LUs kept in a [`LuPool`]: the plant holds one factorisation and builds the next.
const LU_POOL_SIZE: usize = 2;

impl SymbolicEntry {
    /// The entry of `asm`'s pattern (checked by the caller: inside the matrix); the analyses
    /// of `previous` (transpose map, Cholesky, LU) are kept if it has the same fixed pattern
    /// and the same `A11` pattern (a changed contact set often changes only the border's
    /// couplings): only the triplets are then mapped.
    fn new(
        n: usize,
        border: usize,
        asm: &Assembly<'_>,
        previous: Option<SymbolicEntry>,
    ) -> Result<Self, String> {
        if n > u32::MAX as usize {
            return Err(format!(
                "newton matrix: n = {n} unknowns exceed the index range"
            ));
        }
        let index: Vec<u64> = asm
            .triplets
            .iter()
            .map(|&(i, j, _)| pattern_key(i, j))
            .collect();
        if let Some(p) = previous
            .filter(|p| p.n == n && p.border == border && same_pattern(&p.pattern, asm.pattern))
        {
            if let Some(scatter) = p.map_onto(asm.triplets) {
                return Ok(Self {
                    index,
                    scatter,
                    ..p
                });
            }
        }
        if let Some(k) = asm.pattern.iter().position(|&k| {
            let (i, j) = unkey(k);
            i >= n || j >= n
        }) {
            let (i, j) = unkey(asm.pattern[k]);
            return Err(format!(
                "newton matrix: entry {k} at ({i}, {j}) is outside the {n} x {n} matrix"
            ));
        }
        let n1 = n - border;
        // Rows of A11 per column (counting sort), then sorted and deduplicated.
        let mut count = vec![0usize; n1 + 1];
        for (i, j) in asm.keys() {
            if i < n1 && j < n1 {
                count[j + 1] += 1;
            }
        }
        for j in 0..n1 {
            count[j + 1] += count[j];
        }
        let mut rows = vec![0usize; count[n1]];
        let mut fill = count.clone();
        for (i, j) in asm.keys() {
            if i < n1 && j < n1 {
                rows[fill[j]] = i;
                fill[j] += 1;
            }
        }
        let mut col_ptr = vec![0usize; n1 + 1];
        let mut row_idx = Vec::with_capacity(rows.len());
        for j in 0..n1 {
            let col = &mut rows[count[j]..count[j + 1]];
            col.sort_unstable();
            let start = row_idx.len();
            for &i in col.iter() {
                if row_idx.len() == start || *row_idx.last().expect("nonempty") != i {
                    row_idx.push(i);
                }
            }
            col_ptr[j + 1] = row_idx.len();
        }
        let nnz11 = row_idx.len();
        let layout = ValueLayout {
            n1,
            border,
            nnz11,
            col_ptr: &col_ptr,
            row_idx: &row_idx,
        };
        let place = |(i, j): (usize, usize)| {
            layout
                .position(i, j)
                .expect("every entry is in the pattern built from it")
        };
        let pattern_scatter: Vec<usize> = asm.pattern.iter().map(|&k| place(unkey(k))).collect();
        let scatter = asm
            .triplets
            .iter()
            .map(|&(i, j, _)| place((i, j)))
            .collect();
        let mut cover = vec![false; nnz11];
        let mut covered = 0;
        for &q in &pattern_scatter {
            if q < nnz11 && !cover[q] {
                cover[q] = true;
                covered += 1;
            }
        }
        let transpose: Option<Vec<usize>> = (0..n1)
            .flat_map(|j| {
                let (col_ptr, row_idx) = (&col_ptr, &row_idx);
                row_idx[col_ptr[j]..col_ptr[j + 1]].iter().map(move |&i| {
                    let col = &row_idx[col_ptr[i]..col_ptr[i + 1]];
                    col.binary_search(&j).ok().map(|q| col_ptr[i] + q)
                })
            })
            .collect();
        let a11 = SymbolicSparseColMat::new_checked(n1, n1, col_ptr, None, row_idx);
        Ok(Self {
            n,
            border,
            pattern: asm.pattern.clone(),
            pattern_scatter,
            pattern_cover: (cover, covered),
            index,
            scatter,
            nnz11,
            a11,
            transpose,
            llt: None,
            lu: None,
            symmetric_lu: None,
            scratch: None,
            lu_pool: LuPool::default(),
        })
    }

    fn layout(&self) -> ValueLayout<'_> {
        ValueLayout {
            n1: self.n - self.border,
            border: self.border,
            nnz11: self.nnz11,
            col_ptr: self.a11.col_ptr(),
            row_idx: self.a11.row_idx(),
        }
    }

    /// The value positions of `triplets` if, with this entry's fixed part, their `A11` pattern
    /// is exactly this entry's (every entry of `A11` inside this pattern and every entry of
    /// this pattern present), else `None`.
    fn map_onto(&self, triplets: &[(usize, usize, f64)]) -> Option<Vec<usize>> {
        let layout = self.layout();
        let (mut covered, mut n_covered) = self.pattern_cover.clone();
        let mut scatter = Vec::with_capacity(triplets.len());
        for &(i, j, _) in triplets {
            let q = layout.position(i, j)?;
            if q < self.nnz11 && !covered[q] {
                covered[q] = true;
                n_covered += 1;
            }
            scatter.push(q);
        }
        (n_covered == self.nnz11).then_some(scatter)
    }

    /// The LU analysis of `A11`'s pattern, computed on first use.
    fn symbolic_lu(&mut self) -> Result<Arc<SymbolicLu<usize>>, String> {
        if self.lu.is_none() {
            let lu = factorize_symbolic_lu(self.a11.as_ref(), Default::default())
                .map_err(|e| format!("newton matrix: symbolic LU failed ({e:?})"))?;
            self.lu = Some(Arc::new(lu));
        }
        Ok(self.lu.clone().expect("set above"))
    }

    /// The supernodal Cholesky analysis of `A11`'s pattern (AMD ordering), computed on first use.
    fn llt_symbolic(&mut self) -> Result<Arc<SymbolicCholesky<usize>>, String> {
        if self.llt.is_none() {
            // Supernodal whatever faer's flop-ratio heuristic says (see the module docs).
            let params = CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            };
            let s = factorize_symbolic_cholesky(
                self.a11.as_ref(),
                Side::Lower,
                SymmetricOrdering::Amd,
                params,
            )
            .map_err(|e| format!("newton matrix: symbolic Cholesky failed ({e:?})"))?;
            self.llt = Some(Arc::new(s));
        }
        Ok(self.llt.clone().expect("set above"))
    }

    /// The LU of `A11` on its Cholesky pattern ([`symmetric_lu`]) if its pattern is
    /// structurally symmetric and the restricted pivoting is accepted; `None` otherwise.
    fn try_symmetric_lu(&mut self, a11: &[f64]) -> Result<Option<NetBlock>, String> {
        if self.transpose.is_none() {
            return Ok(None);
        }
        if self.symmetric_lu.is_none() {
            let llt = self.llt_symbolic()?;
            self.symmetric_lu = Some(Arc::new(SymbolicSymmetricLu::new(self.a11.as_ref(), &llt)?));
        }
        let symbolic = self.symmetric_lu.clone().expect("set above");
        Ok(symbolic
            .factorise(a11)?
            .map(|numeric| NetBlock::SymmetricLu(symbolic, numeric)))
    }

    /// The Cholesky factor of the symmetric part of `A11` if `A11` is symmetric to roundoff
    /// and that part positive definite; `None` otherwise.
    fn try_llt(&mut self, a11: &[f64]) -> Result<Option<NetBlock>, String> {
        let Some(tr) = &self.transpose else {
            return Ok(None);
        };
        let scale = largest_abs(a11);
        // Stops at the first asymmetric pair (friction's, in contact).
        let tol = SYMMETRY_TOL * scale;
        if a11.iter().zip(tr).any(|(v, &q)| (v - a11[q]).abs() > tol) {
            return Ok(None);
        }
        let sym: Vec<f64> = a11
            .iter()
            .zip(tr)
            .map(|(v, &q)| 0.5 * (v + a11[q]))
            .collect();
        let symbolic = self.llt_symbolic()?;
        let m = SparseColMatRef::new(self.a11.as_ref(), &sym);
        let par = Par::Seq;
        let mut values = vec![0.0; symbolic.len_val()];
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut mem = workspace(&mut self.scratch, req)?;
        // Not positive definite: `None`, the LU serves (tried again at every factorisation, so
        // that the choice depends on this matrix only, not on the cache's history).
        let ok = symbolic
            .factorize_numeric_llt(
                &mut values,
                m,
                Side::Lower,
                Default::default(),
                par,
                MemStack::new(&mut mem.1),
                Default::default(),
            )
            .is_ok();
        self.scratch = Some(mem);
        Ok(ok.then_some(NetBlock::Llt(symbolic, values)))
    }

    fn value_len(&self) -> usize {
        let n1 = self.n - self.border;
        self.nnz11 + 2 * n1 * self.border + self.border * self.border
    }

    /// The value buffer of `asm` if its pattern is this entry's, else `None`. Entries are summed
    /// in a fixed order (the fixed part, then the triplets), whether or not the cache was hit.
    fn scatter_values(&self, n: usize, asm: &Assembly<'_>) -> Option<Vec<f64>> {
        if n != self.n
            || asm.triplets.len() != self.index.len()
            || !same_pattern(&self.pattern, asm.pattern)
        {
            return None;
        }
        let mut vals = vec![0.0; self.value_len()];
        for (&v, &pos) in asm.values.iter().zip(&self.pattern_scatter) {
            vals[pos] += v;
        }
        for ((&(i, j, v), &key), &pos) in asm.triplets.iter().zip(&self.index).zip(&self.scatter) {
            if pattern_key(i, j) != key {
                return None;
            }
            vals[pos] += v;
        }
        Some(vals)
    }
}

/// The workspace kept in `slot` if it is large enough for `req`, else a new one.
fn workspace(
    slot: &mut Option<(StackReq, MemBuffer)>,
    req: StackReq,
) -> Result<(StackReq, MemBuffer), String> {
    match slot.take() {
        Some((have, mem))
            if have.size_bytes() >= req.size_bytes() && have.align_bytes() >= req.align_bytes() =>
        {
            Ok((have, mem))
        }
        _ => Ok((
            req,
            MemBuffer::try_new(req)
                .map_err(|_| "newton matrix: out of memory for the factorisation".to_string())?,
        )),
    }
}

/// Whether two fixed patterns are the same (the same allocation, or equal entries).
fn same_pattern(a: &Arc<Vec<u64>>, b: &Arc<Vec<u64>>) -> bool {
    Arc::ptr_eq(a, b) || **a == **b
}

/// The last patterns' symbolic structures (interior mutability: the plant's step is `&self`):
/// the bordered split and, only if it ever failed for the current pattern, the whole-matrix LU.
/// Cloning gives an empty cache.
#[derive(Default)]
pub struct SymbolicCache(Mutex<CacheSlots>);

#[derive(Default)]
struct CacheSlots {
    bordered: Option<SymbolicEntry>,
    whole: Option<SymbolicEntry>,
}

impl Clone for SymbolicCache {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for SymbolicCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SymbolicCache")
    }
}

/// The factorisation of the net-slot block `A11`.
enum NetBlock {
    /// Cholesky of its symmetric part.
    Llt(Arc<SymbolicCholesky<usize>>, Vec<f64>),
    /// LU on the Cholesky's pattern, pivoting within the supernodes.
    SymmetricLu(Arc<SymbolicSymmetricLu>, NumericSymmetricLu),
    /// LU with partial pivoting; its numeric storage goes back to the pool when dropped.
    Lu(Arc<SymbolicLu<usize>>, Box<NumericLu<usize, f64>>, LuPool),
}

impl Drop for NetBlock {
    fn drop(&mut self) {
        if let NetBlock::Lu(_, numeric, pool) = self {
            if let Ok(mut spare) = pool.lock() {
                if spare.len() < LU_POOL_SIZE {
                    spare.push(std::mem::take(numeric));
                }
            }
        }
    }
}

impl NetBlock {
    /// `rhs <- A11⁻¹ rhs`.
    fn solve_in_place(&self, rhs: MatMut<'_, f64>) -> Result<(), String> {
        let par = Par::Seq;
        let workspace = |req: StackReq| {
            MemBuffer::try_new(req)
                .map_err(|_| "newton matrix: out of memory for the solve".to_string())
        };
        match self {
            NetBlock::SymmetricLu(symbolic, numeric) => symbolic.solve_in_place(numeric, rhs),
            NetBlock::Llt(symbolic, values) => {
                let mut mem = workspace(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par))?;
                LltRef::new(symbolic, values).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    par,
                    MemStack::new(&mut mem),
                )
            }
            NetBlock::Lu(symbolic, numeric, _) => {
                let mut mem = workspace(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par))?;
                LuRef::new_unchecked(symbolic, numeric).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    par,
                    MemStack::new(&mut mem),
                )
            }
        }
        Ok(())
    }
}

/// A factorised coupled matrix.
pub struct Factorised {
    n: usize,
    border: usize,
    net: NetBlock,
    /// `A11⁻¹ A12` (`n - border` x `border`; zero columns where `A12` is zero).
    w: Mat<f64>,
    /// `A21ᵀ` (`n - border` x `border`: column `i` is row `i` of `A21`).
    a21t: Mat<f64>,
    /// LU of the Schur complement `A22 - A21 W` (`None` when `border = 0`).
    schur: Option<FullPivLu<f64>>,
}

impl std::fmt::Debug for Factorised {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Factorised({} x {}, border {}, {})",
            self.n,
            self.n,
            self.border,
            match self.net {
                NetBlock::Llt(..) => "Cholesky",
                NetBlock::SymmetricLu(..) => "LU on the Cholesky pattern",
                NetBlock::Lu(..) => "LU",
            }
        )
    }
}

impl Factorised {
    /// Factorises the `n x n` matrix given by `(row, col, value)` triplets (summed); the last
    /// [`BORDER`] unknowns are eliminated by a Schur complement when `n > 2 BORDER`.
    pub fn new(
        n: usize,
        triplets: &[(usize, usize, f64)],
        cache: &SymbolicCache,
    ) -> Result<Self, String> {
        let none = Arc::new(Vec::new());
        Self::assembled(
            n,
            &Assembly {
                pattern: &none,
                values: &[],
                triplets,
            },
            cache,
        )
    }

    /// Factorises the `n x n` matrix `asm` (its two parts summed), as [`Factorised::new`].
    pub fn assembled(n: usize, asm: &Assembly<'_>, cache: &SymbolicCache) -> Result<Self, String> {
        asm.check(n)?;
        let mut slots = cache
            .0
            .lock()
            .map_err(|_| "newton matrix: symbolic cache poisoned".to_string())?;
        let border = if n > 2 * BORDER { BORDER } else { 0 };
        let first = Self::with_slot(&mut slots.bordered, n, border, asm);
        if border == 0 || first.is_ok() {
            return first;
        }
        // A11 singular (or the Schur complement not finite): the whole matrix at once.
        Self::with_slot(&mut slots.whole, n, 0, asm)
            .map_err(|e| format!("{e} (bordered: {})", first.err().unwrap_or_default()))
    }

    fn with_slot(
        slot: &mut Option<SymbolicEntry>,
        n: usize,
        border: usize,
        asm: &Assembly<'_>,
    ) -> Result<Self, String> {
        let cached = slot
            .as_ref()
            .filter(|e| e.border == border)
            .and_then(|e| e.scatter_values(n, asm));
        let vals = match cached {
            Some(v) => v,
            None => {
                let e = SymbolicEntry::new(n, border, asm, slot.take())?;
                let v = e
                    .scatter_values(n, asm)
                    .expect("the pattern it was built from");
                *slot = Some(e);
                v
            }
        };
        Self::numeric(slot.as_mut().expect("set above"), &vals)
    }

    fn numeric(e: &mut SymbolicEntry, vals: &[f64]) -> Result<Self, String> {
        let (n, b) = (e.n, e.border);
        let n1 = n - b;
        let a11_vals = &vals[..e.nnz11];
        let block = match e.try_llt(a11_vals)? {
            Some(block) => Some(block),
            None => e.try_symmetric_lu(a11_vals)?,
        };
        let net = match block {
            Some(block) => block,
            None => {
                let symbolic = e.symbolic_lu()?;
                let par = Par::Seq;
                let req = symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default());
                let mut mem = workspace(&mut e.scratch, req)?;
                let spare = e.lu_pool.lock().ok().and_then(|mut pool| pool.pop());
                let mut lu = spare.unwrap_or_default();
                let a11 = SparseColMatRef::new(e.a11.as_ref(), a11_vals);
                symbolic
                    .factorize_numeric_lu(
                        &mut lu,
                        a11,
                        par,
                        MemStack::new(&mut mem.1),
                        Default::default(),
                    )
                    .map_err(|err| format!("newton matrix: LU failed ({err:?})"))?;
                e.scratch = Some(mem);
                NetBlock::Lu(symbolic, lu, e.lu_pool.clone())
            }
        };
        let (off12, off21, off22) = (e.nnz11, e.nnz11 + n1 * b, e.nnz11 + 2 * n1 * b);
        let a12 = |j: usize| &vals[off12 + n1 * j..off12 + n1 * (j + 1)];
        let a21t = Mat::from_fn(n1, b, |j, i| vals[off21 + i + b * j]);
        // W = A11⁻¹ A12 for the nonzero columns of A12 (the target's are zero out of contact).
        let live: Vec<usize> = (0..b)
            .filter(|&j| a12(j).iter().any(|&v| v != 0.0))
            .collect();
        let mut w_live = Mat::from_fn(n1, live.len(), |i, k| a12(live[k])[i]);
        net.solve_in_place(w_live.as_mut())?;
        let mut w = Mat::<f64>::zeros(n1, b);
        for (k, &j) in live.iter().enumerate() {
            w.col_as_slice_mut(j)
                .copy_from_slice(w_live.col_as_slice(k));
        }
        let schur = if b > 0 {
            let a22 = Mat::from_fn(b, b, |i, j| vals[off22 + i + b * j]);
            let s = &a22 - a21t.transpose() * &w;
            let finite = (0..b).all(|j| (0..b).all(|i| s[(i, j)].is_finite()));
            if !finite {
                return Err("newton matrix: Schur complement not finite (A11 singular)".into());
            }
            Some(FullPivLu::new(s.as_ref()))
        } else {
            None
        };
        Ok(Self {
            n,
            border: b,
            net,
            w,
            a21t,
            schur,
        })
    }

    /// Solves `A x = b` in place; an error if `b` has the wrong length or the result is not
    /// finite (a singular matrix).
    pub fn solve(&self, b: &mut [f64]) -> Result<(), String> {
        if b.len() != self.n {
            return Err(format!(
                "newton matrix: right-hand side b has {} entries, the matrix {}",
                b.len(),
                self.n
            ));
        }
        let n1 = self.n - self.border;
        let (b1, b2) = b.split_at_mut(n1);
        self.net
            .solve_in_place(MatMut::from_column_major_slice_mut(b1, n1, 1))?;
        if let Some(schur) = &self.schur {
            // b2 - A21 y, then x2 = S⁻¹ (b2 - A21 y), x1 = y - W x2.
            for (i, r) in b2.iter_mut().enumerate() {
                let row = self.a21t.col_as_slice(i);
                *r -= row.iter().zip(b1.iter()).map(|(a, y)| a * y).sum::<f64>();
            }
            schur.solve_in_place_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(b2, self.border, 1),
            );
            for (j, &xj) in b2.iter().enumerate() {
                if xj != 0.0 {
                    let col = self.w.col_as_slice(j);
                    for (x, wij) in b1.iter_mut().zip(col) {
                        *x -= wij * xj;
                    }
                }
            }
        }
        if b.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err("newton matrix: singular (non-finite solution)".into())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::Solve;
    use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;

    /// Values in [-1, 1] from a fixed linear congruential sequence.
    fn sequence(seed: u64, len: usize) -> Vec<f64> {
        let mut s = seed;
        (0..len)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }

    fn apply(n: usize, t: &[(usize, usize, f64)], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; n];
        for &(i, j, v) in t {
            y[i] += v * x[j];
        }
        y
    }

    fn inf_norm(x: &[f64]) -> f64 {
        x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// `|A x - b|_inf / (|A|_inf |x|_inf)`.
    fn relative_residual(n: usize, t: &[(usize, usize, f64)], x: &[f64], b: &[f64]) -> f64 {
        let ax = apply(n, t, x);
        let r: Vec<f64> = ax.iter().zip(b).map(|(a, b)| a - b).collect();
        let mut row_sum = vec![0.0; n];
        for &(i, _, v) in t {
            row_sum[i] += v.abs();
        }
        inf_norm(&r) / (inf_norm(&row_sum) * inf_norm(x))
    }

    /// Componentwise backward error `max_i |A x - b|_i / (|A| |x| + |b|)_i` (Oettli-Prager):
    /// the smallest relative change of each entry of `A` and `b` that makes `x` exact.
    fn componentwise_backward_error(
        n: usize,
        t: &[(usize, usize, f64)],
        x: &[f64],
        b: &[f64],
    ) -> f64 {
        let ax = apply(n, t, x);
        let mut scale: Vec<f64> = b.iter().map(|v| v.abs()).collect();
        for &(i, j, v) in t {
            scale[i] += (v * x[j]).abs();
        }
        (0..n).fold(0.0f64, |m, i| m.max((ax[i] - b[i]).abs() / scale[i]))
    }

    /// The solution by faer's dense LU with full pivoting of the assembled matrix (independent
    /// of the sparse code paths).
    /// `|x - x_dense| / |x_dense|` (inf-norms), `x_dense` a dense LU's solution of `t x = b`.
    fn error_against_dense(n: usize, t: &[(usize, usize, f64)], b: &[f64], x: &[f64]) -> f64 {
        let x_ref = dense_solution(n, t, b);
        let diff: Vec<f64> = x.iter().zip(&x_ref).map(|(a, r)| a - r).collect();
        inf_norm(&diff) / inf_norm(&x_ref)
    }

    fn dense_solution(n: usize, t: &[(usize, usize, f64)], b: &[f64]) -> Vec<f64> {
        let mut a = Mat::<f64>::zeros(n, n);
        for &(i, j, v) in t {
            a[(i, j)] += v;
        }
        let mut x = b.to_vec();
        FullPivLu::new(a.as_ref())
            .solve_in_place(MatMut::from_column_major_slice_mut(&mut x, n, 1));
        x
    }

    #[test]
    fn solves_a_small_system_with_summed_duplicates_and_reuses_the_pattern() {
        let cache = SymbolicCache::default();
        // [[4, 1], [2, 3]] with the 4 given as 1 + 3.
        let t = [
            (0, 0, 1.0),
            (0, 0, 3.0),
            (0, 1, 1.0),
            (1, 0, 2.0),
            (1, 1, 3.0),
        ];
        let f = Factorised::new(2, &t, &cache).unwrap();
        let mut b = [1.0, 2.0];
        f.solve(&mut b).unwrap();
        // Closed form: det 10, x = (3 - 2, 8 - 2) / 10.
        assert!((b[0] - 0.1).abs() < 1e-15 && (b[1] - 0.6).abs() < 1e-15);
        // Same pattern, new values ([[2, 1], [2, 3]]): the cached symbolic structure serves.
        let t2 = [
            (0, 0, 1.0),
            (0, 0, 1.0),
            (0, 1, 1.0),
            (1, 0, 2.0),
            (1, 1, 3.0),
        ];
        let f = Factorised::new(2, &t2, &cache).unwrap();
        let mut b = [1.0, 2.0];
        f.solve(&mut b).unwrap();
        // det 4: x = (3 - 2, 4 - 2) / 4.
        assert!((b[0] - 0.25).abs() < 1e-15 && (b[1] - 0.5).abs() < 1e-15);
    }

    /// A nonsymmetric banded `n x n` matrix whose last `BORDER` rows and columns are dense, like
    /// the plant's rigid-body unknowns, as triplets with duplicates.
    fn bordered_matrix(n: usize, seed: u64) -> Vec<(usize, usize, f64)> {
        let r = sequence(seed, 4 * n * n);
        let mut k = 0;
        let mut next = || {
            k += 1;
            r[k - 1]
        };
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 4.0 + next()));
            t.push((i, i, 1.0));
            for j in 0..n {
                let near = i.abs_diff(j) <= 3 && i != j;
                let border = i >= n - BORDER || j >= n - BORDER;
                if near || (border && i != j) {
                    t.push((i, j, 0.5 * next()));
                }
            }
        }
        t
    }

    /// The address of the LU analysis `entry` holds (the LU on the Cholesky pattern's, or
    /// faer's): equal addresses, the same analysis.
    fn lu_analysis_of(entry: &SymbolicEntry) -> usize {
        match (&entry.symmetric_lu, &entry.lu) {
            (Some(s), _) => Arc::as_ptr(s) as usize,
            (None, Some(l)) => Arc::as_ptr(l) as usize,
            (None, None) => panic!("no LU analysis"),
        }
    }

    #[test]
    fn bordered_solve_matches_a_dense_lu_and_follows_a_pattern_change() {
        let n = 40;
        let cache = SymbolicCache::default();
        let mut t = bordered_matrix(n, 7);
        let b = sequence(11, n);
        let mut lu_analysis = None;
        for round in 0..5 {
            if round == 2 {
                // A new pattern (one more coupling inside A11) with the same triplet count.
                let last = t.len() - 1;
                t[last] = (0, 20, 0.3);
            }
            if round == 3 {
                // A new triplet list with the same A11 pattern (a duplicate): the analysis stays.
                t.push((2, 2, 0.5));
            }
            if round == 4 {
                // A strict subset of the A11 pattern: a new analysis (not the superset's).
                t.retain(|e| *e != (0, 20, 0.3));
            }
            let f = Factorised::new(n, &t, &cache).unwrap();
            assert_eq!(f.border, BORDER);
            // Rounds 2 and 3 couple (0, 20) one way only: not structurally symmetric.
            let symmetric_pattern = !(2..=3).contains(&round);
            assert_eq!(
                matches!(f.net, NetBlock::SymmetricLu(..)),
                symmetric_pattern,
                "round {round}: {f:?}"
            );
            assert_eq!(matches!(f.net, NetBlock::Lu(..)), !symmetric_pattern);
            let mut x = b.clone();
            f.solve(&mut x).unwrap();
            let err = error_against_dense(n, &t, &b, &x);
            assert!(
                err < 1e-13,
                "round {round}: |x - x_dense| / |x_dense| = {err:e}"
            );
            assert!(relative_residual(n, &t, &x, &b) < 1e-15);
            let slots = cache.0.lock().unwrap();
            let lu = lu_analysis_of(slots.bordered.as_ref().unwrap());
            if round >= 2 {
                let kept = Some(lu) == lu_analysis;
                assert_eq!(kept, round == 3, "round {round}: analysis kept {kept}");
            }
            lu_analysis = Some(lu);
        }
    }

    #[test]
    fn reused_lu_storage_and_workspace_give_the_bits_of_a_fresh_factorisation() {
        let n = 40;
        let cache = SymbolicCache::default();
        // One coupling without its transpose: not structurally symmetric, so faer's LU serves.
        let mut first = bordered_matrix(n, 7);
        first.push((0, 10, 0.2));
        // The same pattern with other values.
        let second: Vec<(usize, usize, f64)> = first
            .iter()
            .enumerate()
            .map(|(k, &(i, j, v))| (i, j, v * (1.0 + 0.1 * ((k % 7) as f64))))
            .collect();
        let pool_len = |cache: &SymbolicCache| {
            let slots = cache.0.lock().unwrap();
            let pool = slots.bordered.as_ref().unwrap().lu_pool.clone();
            let len = pool.lock().unwrap().len();
            len
        };
        let f = Factorised::new(n, &first, &cache).unwrap();
        assert!(matches!(f.net, NetBlock::Lu(..)));
        assert_eq!(pool_len(&cache), 0);
        drop(f);
        assert_eq!(pool_len(&cache), 1, "the dropped LU's storage is kept");
        let b = sequence(5, n);
        let mut x = b.clone();
        let reused = Factorised::new(n, &second, &cache).unwrap();
        assert_eq!(pool_len(&cache), 0, "and taken by the next factorisation");
        reused.solve(&mut x).unwrap();
        let mut y = b.clone();
        Factorised::new(n, &second, &SymbolicCache::default())
            .unwrap()
            .solve(&mut y)
            .unwrap();
        assert_eq!(x, y);
        assert!(relative_residual(n, &second, &x, &b) < 1e-15);
    }

    #[test]
    fn a_fixed_pattern_with_free_triplets_solves_as_the_same_triplets_and_keeps_its_analysis() {
        let n = 40;
        let cache = SymbolicCache::default();
        let all = bordered_matrix(n, 5);
        // The first two thirds as values over a fixed pattern, the rest as free triplets.
        let split = 2 * all.len() / 3;
        let pattern = Arc::new(
            all[..split]
                .iter()
                .map(|&(i, j, _)| pattern_key(i, j))
                .collect::<Vec<u64>>(),
        );
        let values: Vec<f64> = all[..split].iter().map(|t| t.2).collect();
        let b = sequence(3, n);
        let mut free = all[split..].to_vec();
        let mut lu_analysis = None;
        for round in 0..3 {
            if round == 1 {
                // One more free triplet, a duplicate inside the A11 pattern: analysis kept.
                free.push((1, 1, 0.25));
            }
            if round == 2 {
                // A free coupling outside the fixed part's pattern: a new analysis.
                free.push((0, 25, 0.2));
            }
            let asm = Assembly {
                pattern: &pattern,
                values: &values,
                triplets: &free,
            };
            let f = Factorised::assembled(n, &asm, &cache).unwrap();
            let mut x = b.clone();
            f.solve(&mut x).unwrap();
            let whole: Vec<(usize, usize, f64)> =
                all[..split].iter().chain(&free).copied().collect();
            let err = error_against_dense(n, &whole, &b, &x);
            assert!(
                err < 1e-13,
                "round {round}: |x - x_dense| / |x_dense| = {err:e}"
            );
            // The same matrix as plain triplets gives the very same numbers (same summation
            // order: the fixed part first).
            let mut y = b.clone();
            Factorised::new(n, &whole, &SymbolicCache::default())
                .unwrap()
                .solve(&mut y)
                .unwrap();
            assert_eq!(x, y, "round {round}");
            let slots = cache.0.lock().unwrap();
            let lu = lu_analysis_of(slots.bordered.as_ref().unwrap());
            if let Some(prev) = lu_analysis {
                assert_eq!(lu == prev, round == 1, "round {round}");
            }
            lu_analysis = Some(lu);
        }
        // A bad fixed value or pattern entry is named.
        let mut bad = values.clone();
        bad[7] = f64::INFINITY;
        let asm = Assembly {
            pattern: &pattern,
            values: &bad,
            triplets: &free,
        };
        let e = Factorised::assembled(n, &asm, &cache).unwrap_err();
        let (i, j) = unkey(pattern[7]);
        assert!(
            e.contains(&format!("entry 7 at ({i}, {j}) is not finite")),
            "{e}"
        );
        let outside = Arc::new(vec![pattern_key(0, n)]);
        let asm = Assembly {
            pattern: &outside,
            values: &[1.0],
            triplets: &[],
        };
        let e = Factorised::assembled(n, &asm, &SymbolicCache::default()).unwrap_err();
        assert!(e.contains(&format!("(0, {n}) is outside")), "{e}");
    }

    #[test]
    fn symmetric_positive_definite_net_block_takes_cholesky_and_matches_a_dense_lu() {
        let n = 40;
        let t0 = bordered_matrix(n, 9);
        // A11 <- A11 + A11ᵀ (diagonally dominant: positive definite); the border stays
        // nonsymmetric.
        let n1 = n - BORDER;
        let mut t: Vec<(usize, usize, f64)> = Vec::new();
        for &(i, j, v) in &t0 {
            if i < n1 && j < n1 {
                t.push((i, j, v));
                t.push((j, i, v));
            } else {
                t.push((i, j, v));
            }
        }
        let cache = SymbolicCache::default();
        let f = Factorised::new(n, &t, &cache).unwrap();
        assert!(matches!(f.net, NetBlock::Llt(..)), "{f:?}");
        // Supernodal, although faer's own choice for so small and banded a block is the
        // simplicial factorisation (the module docs: 1.5x slower on the 2 m mesh's block).
        let NetBlock::Llt(symbolic, _) = &f.net else {
            unreachable!()
        };
        assert!(matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)));
        let slots = cache.0.lock().unwrap();
        let pattern = &slots.bordered.as_ref().expect("cached").a11;
        let auto = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .unwrap();
        assert!(matches!(auto.raw(), SymbolicCholeskyRaw::Simplicial(_)));
        drop(slots);
        let b = sequence(13, n);
        let mut x = b.clone();
        f.solve(&mut x).unwrap();
        assert!(error_against_dense(n, &t, &b, &x) < 1e-13);
        assert!(relative_residual(n, &t, &x, &b) < 1e-15);
        // Symmetric but indefinite A11 (one diagonal entry negated): LLᵀ refuses, an LU serves,
        // and the answer is still the dense one.
        let mut t_ind = t.clone();
        t_ind.push((5, 5, -20.0));
        let f = Factorised::new(n, &t_ind, &cache).unwrap();
        assert!(!matches!(f.net, NetBlock::Llt(..)), "{f:?}");
        let mut x = b.clone();
        f.solve(&mut x).unwrap();
        assert!(error_against_dense(n, &t_ind, &b, &x) < 1e-12);
    }

    #[test]
    fn a_singular_net_block_falls_back_to_the_whole_matrix() {
        // A11 = I except a zero first row and column, which couple only to the last unknown:
        // A11 is singular, A (a permutation of a nonsingular matrix) is not.
        let n = 30;
        let mut t: Vec<(usize, usize, f64)> = (1..n - 1).map(|i| (i, i, 2.0)).collect();
        t.push((0, n - 1, 1.0));
        t.push((n - 1, 0, 1.0));
        t.push((n - 1, n - 1, 1.0));
        let cache = SymbolicCache::default();
        let f = Factorised::new(n, &t, &cache).unwrap();
        assert_eq!(f.border, 0, "the bordered split cannot work here");
        let b = sequence(3, n);
        let mut x = b.clone();
        f.solve(&mut x).unwrap();
        // Closed form: x_i = b_i / 2 inside; x_last = b_0, x_0 = b_last - b_0.
        assert!((x[n - 1] - b[0]).abs() < 1e-15);
        assert!((x[0] - (b[n - 1] - b[0])).abs() < 1e-15);
        assert!((1..n - 1).all(|i| (x[i] - b[i] / 2.0).abs() < 1e-15));
    }

    #[test]
    fn largest_abs_is_the_running_max_of_the_magnitudes() {
        let fold = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let mut v: Vec<f64> = (0..37)
            .map(|i| ((i as f64) * 1.7).sin() * (i as f64))
            .collect();
        for len in [0, 1, 7, 8, 9, 16, 37] {
            assert_eq!(largest_abs(&v[..len]).to_bits(), fold(&v[..len]).to_bits());
        }
        // A NaN is passed over as f64::max does; an infinity wins.
        v[3] = f64::NAN;
        v[35] = f64::NAN;
        assert_eq!(largest_abs(&v), fold(&v));
        assert!(largest_abs(&v).is_finite());
        v[20] = f64::NEG_INFINITY;
        assert_eq!(largest_abs(&v), f64::INFINITY);
    }

    #[test]
    fn all_finite_finds_a_non_finite_value_in_any_lane_and_the_remainder() {
        for len in 0..20 {
            let v: Vec<f64> = (0..len).map(|k| 1e300 * (k as f64 - 7.5)).collect();
            assert!(all_finite(&v), "len {len}");
            for k in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut w = v.clone();
                    w[k] = bad;
                    assert!(!all_finite(&w), "len {len}, {bad} at {k}");
                }
            }
        }
    }

    #[test]
    fn bad_input_is_an_error_naming_it() {
        let cache = SymbolicCache::default();
        let e = Factorised::new(2, &[(0, 0, 1.0), (1, 2, 1.0)], &cache).unwrap_err();
        assert!(e.contains("(1, 2)"), "{e}");
        let e = Factorised::new(2, &[(0, 0, f64::NAN), (1, 1, 1.0)], &cache).unwrap_err();
        assert!(e.contains("not finite"), "{e}");
        let f = Factorised::new(2, &[(0, 0, 1.0), (1, 1, 1.0)], &cache).unwrap();
        let e = f.solve(&mut [1.0; 3]).unwrap_err();
        assert!(e.contains("right-hand side b"), "{e}");
    }

    #[test]
    fn plant_matrix_solve_is_at_roundoff_and_matches_the_whole_sparse_lu() {
        use crate::capture::params::{NetParams, PlantParams};
        use faer::sparse::linalg::solvers::Lu;
        use faer::sparse::{SparseColMat, Triplet};
        let mut plant = crate::plant::Plant::new(PlantParams {
            net: NetParams::with_element_size(2.0),
            ..Default::default()
        })
        .unwrap();
        plant.step_to(1.0).unwrap();
        let (n, t) = plant.newton_matrix();
        assert!(n > 2 * BORDER);
        // The same matrix with a friction-like nonsymmetric 3 x 3 block on two net slots (the
        // velocity of slot 1 pushes slot 0 and not the reverse), which sends A11 to the LU.
        let scale = t.iter().fold(0.0f64, |m, e| m.max(e.2.abs()));
        let mut t_friction = t.clone();
        for a in 0..3 {
            for c in 0..3 {
                t_friction.push((a, 3 + c, 0.05 * scale * (1.0 + (a * 3 + c) as f64 / 9.0)));
            }
        }
        let b = sequence(5, n);
        for (case, t, cholesky) in [
            ("plant", &t, true),
            ("plant + friction", &t_friction, false),
        ] {
            let cache = SymbolicCache::default();
            let f = Factorised::new(n, t, &cache).unwrap();
            assert_eq!(f.border, BORDER);
            assert_eq!(
                matches!(f.net, NetBlock::Llt(..)),
                cholesky,
                "{case}: {f:?}"
            );
            assert_eq!(
                matches!(f.net, NetBlock::SymmetricLu(..)),
                !cholesky,
                "{case}: {f:?}"
            );
            let mut x = b.clone();
            f.solve(&mut x).unwrap();
            let res = relative_residual(n, t, &x, &b);
            assert!(res < 1e-12, "{case}: relative residual {res:e}");
            let berr = componentwise_backward_error(n, t, &x, &b);
            assert!(
                berr < 1e-12,
                "{case}: componentwise backward error {berr:e}"
            );
            eprintln!("{case}: n {n}, residual {res:.1e}, componentwise backward error {berr:.1e}");
            // Reference: faer's sparse LU of the whole matrix (the former solver).
            let trip: Vec<Triplet<usize, usize, f64>> =
                t.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
            let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip).unwrap();
            let lu = Lu::try_new_with_symbolic(
                faer::sparse::linalg::solvers::SymbolicLu::try_new(a.symbolic()).unwrap(),
                a.as_ref(),
            )
            .unwrap();
            let mut x_ref = b.clone();
            lu.solve_in_place(MatMut::from_column_major_slice_mut(&mut x_ref, n, 1));
            let diff: Vec<f64> = x.iter().zip(&x_ref).map(|(a, r)| a - r).collect();
            let rel = inf_norm(&diff) / inf_norm(&x_ref);
            assert!(rel < 1e-10, "{case}: |x - x_ref| / |x_ref| = {rel:e}");
            // A second factorisation through the warm cache gives the same numbers bit for bit.
            let g = Factorised::new(n, t, &cache).unwrap();
            let mut y = b.clone();
            g.solve(&mut y).unwrap();
            assert_eq!(x, y, "{case}");
        }
    }
}

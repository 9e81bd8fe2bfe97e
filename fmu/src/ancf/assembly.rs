//! The fixed sparsity pattern, matrix values scattered on it, and the sparse factorisation that
//! reuses its symbolic analysis.
//!
//! The pattern is built once ([`PatternBuilder`] -> [`SparsePattern`], full storage: both
//! triangles, compressed sparse columns). Contributors precompute their slot indices
//! ([`SparsePattern::slot`], [`SparsePattern::block_slots`]) and scatter values into a
//! [`MatrixValues`] without searching. [`SparseFactor`] runs faer's symbolic Cholesky once,
//! then numeric `L Lᵀ` factorisations of each new matrix (reading the lower triangle); if the
//! Cholesky fails (not positive definite) or the system says its matrix is not symmetric, it uses
//! faer's sparse LU, whose symbolic analysis is also done once.

use super::error::AncfError;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};

/// Collects the (row, column) entries that may ever be non-zero.
#[derive(Clone, Debug)]
pub struct PatternBuilder {
    dim: usize,
    columns: Vec<Vec<usize>>,
}

impl PatternBuilder {
    /// An empty pattern of a `dim x dim` matrix. The diagonal is always included.
    pub fn new(dim: usize) -> Self {
        Self {
            dim,
            columns: (0..dim).map(|j| vec![j]).collect(),
        }
    }

    /// Dimension of the matrix.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Adds entry `(row, col)`; an error if out of range.
    pub fn add(&mut self, row: usize, col: usize) -> Result<(), AncfError> {
        if row >= self.dim || col >= self.dim {
            return Err(AncfError::invalid(
                "pattern entry",
                format!("({row}, {col}) outside a {0}x{0} matrix", self.dim),
            ));
        }
        self.columns[col].push(row);
        Ok(())
    }

    /// Adds the dense coupling of all pairs of `dofs` (a full block).
    pub fn add_block(&mut self, dofs: &[usize]) -> Result<(), AncfError> {
        for &c in dofs {
            for &r in dofs {
                self.add(r, c)?;
            }
        }
        Ok(())
    }

    /// Sorts, removes duplicates and freezes the pattern.
    pub fn build(mut self) -> SparsePattern {
        let mut col_ptr = Vec::with_capacity(self.dim + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0usize);
        for col in self.columns.iter_mut() {
            col.sort_unstable();
            col.dedup();
            row_idx.extend_from_slice(col);
            col_ptr.push(row_idx.len());
        }
        let symbolic = SymbolicSparseColMat::new_checked(
            self.dim,
            self.dim,
            col_ptr.clone(),
            None,
            row_idx.clone(),
        );
        SparsePattern {
            dim: self.dim,
            col_ptr,
            row_idx,
            symbolic,
        }
    }
}

/// A frozen sparsity pattern (compressed sparse columns, both triangles).
#[derive(Clone, Debug)]
pub struct SparsePattern {
    dim: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicSparseColMat<usize>,
}

impl SparsePattern {
    /// Dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The storage index of `(row, col)`, if it is in the pattern.
    pub fn slot(&self, row: usize, col: usize) -> Option<usize> {
        if col >= self.dim {
            return None;
        }
        let (s, e) = (self.col_ptr[col], self.col_ptr[col + 1]);
        self.row_idx[s..e].binary_search(&row).ok().map(|k| s + k)
    }

    /// Slots of the dense block `dofs x dofs`, row-major (`out[i * n + j]` is `(dofs[i], dofs[j])`);
    /// an error if an entry is missing.
    pub fn block_slots(&self, dofs: &[usize], out: &mut Vec<u32>) -> Result<(), AncfError> {
        for &r in dofs {
            for &c in dofs {
                let s = self.slot(r, c).ok_or_else(|| {
                    AncfError::invalid("pattern", format!("entry ({r}, {c}) missing"))
                })?;
                out.push(s as u32);
            }
        }
        Ok(())
    }

    /// Row index of each slot, by column (CSC).
    pub fn row_indices(&self) -> &[usize] {
        &self.row_idx
    }

    /// Column pointers (CSC).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }
}

/// Matrix values on a [`SparsePattern`], for contributors to add into.
#[derive(Debug)]
pub struct MatrixValues<'a> {
    pattern: &'a SparsePattern,
    values: &'a mut [f64],
}

impl<'a> MatrixValues<'a> {
    /// Wraps `values` (length `pattern.nnz()`).
    pub fn new(pattern: &'a SparsePattern, values: &'a mut [f64]) -> Self {
        debug_assert_eq!(values.len(), pattern.nnz());
        Self { pattern, values }
    }

    /// The pattern.
    pub fn pattern(&self) -> &SparsePattern {
        self.pattern
    }

    /// Adds `v` at `(row, col)` (binary search); an error if the entry is not in the pattern.
    pub fn add(&mut self, row: usize, col: usize, v: f64) -> Result<(), AncfError> {
        let s = self.pattern.slot(row, col).ok_or_else(|| {
            AncfError::invalid(
                "matrix entry",
                format!("({row}, {col}) is not in the sparsity pattern"),
            )
        })?;
        self.values[s] += v;
        Ok(())
    }

    /// Adds `v` at a precomputed slot.
    #[inline]
    pub fn add_at_slot(&mut self, slot: usize, v: f64) {
        self.values[slot] += v;
    }

    /// The raw values (CSC order of the pattern).
    pub fn values_mut(&mut self) -> &mut [f64] {
        self.values
    }
}

enum Numeric {
    Llt(Llt<usize, f64>),
    Lu(Box<Lu<usize, f64>>),
}

/// Which factorisation [`SparseFactor::factorize`] produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FactorKind {
    /// Sparse Cholesky `L Lᵀ`.
    Cholesky,
    /// Sparse LU (fallback).
    Lu,
}

/// A sparse matrix on a fixed pattern with its reusable factorisation.
pub struct SparseFactor {
    pattern: SparsePattern,
    matrix: SparseColMat<usize, f64>,
    symbolic_llt: Option<SymbolicLlt<usize>>,
    symbolic_lu: Option<SymbolicLu<usize>>,
    numeric: Option<Numeric>,
}

impl std::fmt::Debug for SparseFactor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseFactor")
            .field("dim", &self.pattern.dim)
            .field("nnz", &self.pattern.nnz())
            .field("factorized", &self.numeric.is_some())
            .finish()
    }
}

impl SparseFactor {
    /// A zero matrix on `pattern`; no factorisation yet.
    pub fn new(pattern: SparsePattern) -> Self {
        let matrix = SparseColMat::new(pattern.symbolic.clone(), vec![0.0; pattern.nnz()]);
        Self {
            pattern,
            matrix,
            symbolic_llt: None,
            symbolic_lu: None,
            numeric: None,
        }
    }

    /// The pattern.
    pub fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }

    /// The pattern and the values to fill (zero them first with [`SparseFactor::clear`]).
    pub fn parts_mut(&mut self) -> (&SparsePattern, &mut [f64]) {
        (&self.pattern, self.matrix.val_mut())
    }

    /// Sets every value to zero (the factorisation is kept).
    pub fn clear(&mut self) {
        self.matrix.val_mut().iter_mut().for_each(|v| *v = 0.0);
    }

    /// Whether a factorisation is available.
    pub fn is_factorized(&self) -> bool {
        self.numeric.is_some()
    }

    /// Forgets the factorisation.
    pub fn invalidate(&mut self) {
        self.numeric = None;
    }

    /// Factorises the current values: Cholesky if `symmetric` (falls back to LU if it fails).
    pub fn factorize(&mut self, symmetric: bool) -> Result<FactorKind, AncfError> {
        self.numeric = None;
        if self.matrix.val().iter().any(|v| !v.is_finite()) {
            return Err(AncfError::NonFinite {
                what: "iteration matrix",
            });
        }
        if symmetric {
            if self.symbolic_llt.is_none() {
                self.symbolic_llt = Some(
                    SymbolicLlt::try_new(self.matrix.symbolic(), Side::Lower).map_err(|e| {
                        AncfError::Factorization {
                            reason: format!("symbolic Cholesky: {e:?}"),
                        }
                    })?,
                );
            }
            let sym = self.symbolic_llt.clone().expect("set above");
            if let Ok(llt) = Llt::try_new_with_symbolic(sym, self.matrix.as_ref(), Side::Lower) {
                self.numeric = Some(Numeric::Llt(llt));
                return Ok(FactorKind::Cholesky);
            }
        }
        if self.symbolic_lu.is_none() {
            self.symbolic_lu = Some(SymbolicLu::try_new(self.matrix.symbolic()).map_err(|e| {
                AncfError::Factorization {
                    reason: format!("symbolic LU: {e:?}"),
                }
            })?);
        }
        let sym = self.symbolic_lu.clone().expect("set above");
        let lu = Lu::try_new_with_symbolic(sym, self.matrix.as_ref()).map_err(|e| {
            AncfError::Factorization {
                reason: format!("LU: {e:?}"),
            }
        })?;
        self.numeric = Some(Numeric::Lu(Box::new(lu)));
        Ok(FactorKind::Lu)
    }

    /// Solves in place `A x = rhs` with the last factorisation; checks the result is finite.
    pub fn solve_in_place(&self, rhs: &mut [f64]) -> Result<(), AncfError> {
        let n = self.pattern.dim;
        let x = MatMut::from_column_major_slice_mut(rhs, n, 1);
        match &self.numeric {
            Some(Numeric::Llt(f)) => f.solve_in_place(x),
            Some(Numeric::Lu(f)) => f.solve_in_place(x),
            None => {
                return Err(AncfError::Factorization {
                    reason: "solve requested before any factorisation".into(),
                })
            }
        }
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(AncfError::NonFinite {
                what: "linear solve (singular matrix?)",
            });
        }
        Ok(())
    }

    /// `y = A x` with the current values (full storage).
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let vals = self.matrix.val();
        for j in 0..self.pattern.dim {
            for s in self.pattern.col_ptr[j]..self.pattern.col_ptr[j + 1] {
                y[self.pattern.row_idx[s]] += vals[s] * x[j];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn laplacian(n: usize, shift: f64) -> SparseFactor {
        let mut b = PatternBuilder::new(n);
        for i in 0..n - 1 {
            b.add_block(&[i, i + 1]).unwrap();
        }
        let mut f = SparseFactor::new(b.build());
        let (p, v) = f.parts_mut();
        let mut m = MatrixValues::new(p, v);
        for i in 0..n {
            m.add(i, i, 2.0 + shift).unwrap();
            if i + 1 < n {
                m.add(i, i + 1, -1.0).unwrap();
                m.add(i + 1, i, -1.0).unwrap();
            }
        }
        f
    }

    #[test]
    fn cholesky_and_lu_solve_against_the_product() {
        for (shift, kind) in [(0.1, FactorKind::Cholesky), (-2.5, FactorKind::Lu)] {
            let mut f = laplacian(50, shift);
            assert_eq!(f.factorize(true).map_err(|e| e.to_string()), Ok(kind));
            let x: Vec<f64> = (0..50).map(|i| (i as f64 * 0.3).sin()).collect();
            let mut b = vec![0.0; 50];
            f.multiply(&x, &mut b);
            f.solve_in_place(&mut b)
                .map_err(|e| format!("{shift}: {e}"))
                .unwrap();
            for i in 0..50 {
                assert!((b[i] - x[i]).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn missing_entries_are_errors() {
        let mut f = laplacian(5, 0.0);
        let (p, v) = f.parts_mut();
        let mut m = MatrixValues::new(p, v);
        assert!(m.add(0, 4, 1.0).is_err());
        assert!(PatternBuilder::new(3).add(3, 0).is_err());
    }
}

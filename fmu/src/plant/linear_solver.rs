//! The sparse linear solve of one Newton iteration: faer's sparse LU of the coupled matrix,
//! assembled from triplets (duplicates summed). The symbolic work (the compressed pattern, its
//! value order and the LU's symbolic analysis) depends only on the list of (row, col) indices,
//! which is the same from step to step while the contact set does not change: it is cached by a
//! hash of that list and reused, so a factorisation is one value scatter plus a numeric LU.
//! Numeric results do not depend on whether the cache was hit (same pattern, same ordering).

use std::sync::Mutex;

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};

/// Symbolic structure of one pattern.
pub struct SymbolicEntry {
    key: u64,
    len: usize,
    n: usize,
    symbolic: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    lu: SymbolicLu<usize>,
}

/// A cache of the last pattern's symbolic structure (interior mutability: the plant's step is
/// `&self`). Cloning gives an empty cache.
#[derive(Default)]
pub struct SymbolicCache(Mutex<Option<SymbolicEntry>>);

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

/// A factorised coupled matrix.
pub struct Factorised {
    lu: Lu<usize, f64>,
    n: usize,
}

impl std::fmt::Debug for Factorised {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Factorised({} x {})", self.n, self.n)
    }
}

fn pattern_key(n: usize, triplets: &[(usize, usize, f64)]) -> u64 {
    // FNV-1a over the index list.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ n as u64;
    for &(i, j, _) in triplets {
        h = (h ^ i as u64).wrapping_mul(0x0000_0100_0000_01b3);
        h = (h ^ j as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl Factorised {
    /// Factorises the `n x n` matrix given by `(row, col, value)` triplets (summed).
    pub fn new(
        n: usize,
        triplets: &[(usize, usize, f64)],
        cache: &SymbolicCache,
    ) -> Result<Self, String> {
        let key = pattern_key(n, triplets);
        let mut guard = cache
            .0
            .lock()
            .map_err(|_| "newton matrix: symbolic cache poisoned".to_string())?;
        let hit = matches!(&*guard, Some(e) if e.key == key && e.len == triplets.len() && e.n == n);
        if !hit {
            let idx: Vec<Pair<usize, usize>> = triplets
                .iter()
                .map(|&(row, col, _)| Pair { row, col })
                .collect();
            let (symbolic, argsort) = SymbolicSparseColMat::try_new_from_indices(n, n, &idx)
                .map_err(|e| format!("newton matrix: cannot assemble ({e:?})"))?;
            let lu = SymbolicLu::try_new(symbolic.as_ref())
                .map_err(|e| format!("newton matrix: symbolic LU failed ({e:?})"))?;
            *guard = Some(SymbolicEntry {
                key,
                len: triplets.len(),
                n,
                symbolic,
                argsort,
                lu,
            });
        }
        let e = guard.as_ref().expect("set above");
        let vals: Vec<f64> = triplets.iter().map(|t| t.2).collect();
        let m = SparseColMat::<usize, f64>::new_from_argsort(e.symbolic.clone(), &e.argsort, &vals)
            .map_err(|err| format!("newton matrix: cannot assemble ({err:?})"))?;
        let lu = Lu::try_new_with_symbolic(e.lu.clone(), m.as_ref())
            .map_err(|err| format!("newton matrix: LU failed ({err:?})"))?;
        Ok(Self { lu, n })
    }

    /// Solves `A x = b` in place; an error if the result is not finite (a singular matrix).
    pub fn solve(&self, b: &mut [f64]) -> Result<(), String> {
        let mut rhs = faer::MatMut::from_column_major_slice_mut(b, self.n, 1);
        self.lu.solve_in_place(rhs.as_mut());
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
}

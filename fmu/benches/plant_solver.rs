//! Bench binary: the plant's coupled linear solve ([`netpocket::plant::linear_solver`]) on the
//! real Newton matrices of the 2 m and 1 m meshes (0.5 m on request).
//!
//! `cargo bench -p netpocket --bench plant_solver [-- 2 1 0.5] [--t=3]`: element sizes in m
//! (default 2 1); the plant is stepped to `t` (s, default 3) so the net is deformed and the rods
//! partly closed, then [`Plant::newton_matrix`] gives the matrix of the next step. For each
//! mesh it prints the unknowns `n`, the triplet count and the assembled nonzeros, then the time
//! of one factorisation with the symbolic analysis cached (numeric only) and of one solve for:
//!
//! - `reference`: faer's general sparse LU of the whole matrix (COLAMD ordering, the solver the
//!   plant used before the bordered scheme), assembled from the triplets by a cached argsort;
//! - `Factorised`: the plant's solver ([`Factorised::new`] with a warm [`SymbolicCache`],
//!   [`Factorised::solve`]), its first factorisation (with the symbolic analysis) and one with
//!   a new triplet list of the same net-block pattern (a contact-set change),
//!
//! and the relative residual `|A x - b|_inf / (|A|_inf |x|_inf)` of both and their relative
//! difference; then the same for the matrix with a friction-like nonsymmetric coupling added
//! (the solver's LU path). `NETPOCKET_SOLVER_MATRIX_DIR=<dir>` stores each stepped matrix there and reuses
//! it on the next run (stepping the 1 m plant to 3 s takes a while).

use std::time::Instant;

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{Pair, SparseColMat, SymbolicSparseColMat};
use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::plant::linear_solver::{Factorised, SymbolicCache};
use netpocket::plant::Plant;

type Triplets = Vec<(usize, usize, f64)>;

fn matrix_file(dir: &str, size: f64, t: f64) -> std::path::PathBuf {
    std::path::Path::new(dir).join(format!("plant_matrix_{size}m_{t}s.bin"))
}

fn load(path: &std::path::Path) -> Option<(usize, Triplets)> {
    let bytes = std::fs::read(path).ok()?;
    let word = |k: usize| u64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().unwrap());
    let n = word(0) as usize;
    let len = word(1) as usize;
    if bytes.len() != 8 * (2 + 3 * len) {
        return None;
    }
    let t = (0..len)
        .map(|k| {
            let b = 2 + 3 * k;
            (
                word(b) as usize,
                word(b + 1) as usize,
                f64::from_bits(word(b + 2)),
            )
        })
        .collect();
    Some((n, t))
}

fn store(path: &std::path::Path, n: usize, t: &Triplets) {
    let mut bytes = Vec::with_capacity(8 * (2 + 3 * t.len()));
    bytes.extend_from_slice(&(n as u64).to_le_bytes());
    bytes.extend_from_slice(&(t.len() as u64).to_le_bytes());
    for &(i, j, v) in t {
        bytes.extend_from_slice(&(i as u64).to_le_bytes());
        bytes.extend_from_slice(&(j as u64).to_le_bytes());
        bytes.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    if let Err(e) = std::fs::write(path, bytes) {
        println!("  (cannot store the matrix in {}: {e})", path.display());
    }
}

fn plant_matrix(size: f64, t: f64) -> Result<(usize, Triplets), String> {
    let dir = std::env::var("NETPOCKET_SOLVER_MATRIX_DIR").ok();
    if let Some(d) = &dir {
        if let Some(m) = load(&matrix_file(d, size, t)) {
            return Ok(m);
        }
    }
    let clock = Instant::now();
    let mut plant = Plant::new(PlantParams {
        net: NetParams::with_element_size(size),
        ..Default::default()
    })
    .map_err(|e| format!("plant refused: {e}"))?;
    plant
        .step_to(t)
        .map_err(|e| format!("plant stopped before {t} s: {e}"))?;
    let m = plant.newton_matrix();
    println!(
        "  (plant stepped to {t} s in {:.1} s)",
        clock.elapsed().as_secs_f64()
    );
    if let Some(d) = &dir {
        store(&matrix_file(d, size, t), m.0, &m.1);
    }
    Ok(m)
}

/// `y = A x` from the triplets (duplicates summed).
fn apply(t: &[(usize, usize, f64)], x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; x.len()];
    for &(i, j, v) in t {
        y[i] += v * x[j];
    }
    y
}

/// `|A x - b|_inf / (|A|_inf |x|_inf)`.
fn relative_residual(n: usize, t: &[(usize, usize, f64)], x: &[f64], b: &[f64]) -> f64 {
    let ax = apply(t, x);
    let r = ax
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let mut row_sum = vec![0.0; n];
    for &(i, _, v) in t {
        row_sum[i] += v.abs();
    }
    let a_norm = row_sum.iter().fold(0.0f64, |m, &s| m.max(s));
    let x_norm = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    r / (a_norm * x_norm)
}

/// Median wall time (ms) of `reps` calls.
fn time_ms<R>(reps: usize, mut f: impl FnMut() -> R) -> f64 {
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let c = Instant::now();
            std::hint::black_box(f());
            c.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(|a, b| a.total_cmp(b));
    times[reps / 2]
}

/// The matrix with a friction-like nonsymmetric 3 x 3 coupling between the first two net slots
/// (slot 1's velocity pushes slot 0, not the reverse): the net block is no longer symmetric, so
/// the plant's solver takes its LU path, as in contact with friction.
fn with_friction(t: &Triplets) -> Triplets {
    let scale = t.iter().fold(0.0f64, |m, e| m.max(e.2.abs()));
    let mut out = t.clone();
    for a in 0..3 {
        for c in 0..3 {
            out.push((a, 3 + c, 0.05 * scale * (1.0 + (a * 3 + c) as f64 / 9.0)));
        }
    }
    out
}

fn bench(size: f64, t_step: f64) -> Result<(), String> {
    let (n, t) = plant_matrix(size, t_step)?;
    bench_matrix(size, t_step, "", n, &t)?;
    bench_matrix(size, t_step, " + friction", n, &with_friction(&t))
}

fn bench_matrix(size: f64, t_step: f64, case: &str, n: usize, t: &Triplets) -> Result<(), String> {
    let t = t.clone();
    let idx: Vec<Pair<usize, usize>> = t.iter().map(|&(row, col, _)| Pair { row, col }).collect();
    let (symbolic, argsort) = SymbolicSparseColMat::try_new_from_indices(n, n, &idx)
        .map_err(|e| format!("assembly: {e:?}"))?;
    println!(
        "mesh {size} m at t = {t_step} s{case}: n = {n}, triplets = {}, nnz = {}",
        t.len(),
        symbolic.compute_nnz()
    );
    // A right-hand side with entries in [-1, 1] (a fixed linear congruential sequence).
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let b: Vec<f64> = (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect();
    let reps = if n > 3000 { 5 } else { 15 };

    // Reference: faer's general sparse LU of the whole matrix.
    let clock = Instant::now();
    let slu = SymbolicLu::try_new(symbolic.as_ref()).map_err(|e| format!("{e:?}"))?;
    let sym_ms = clock.elapsed().as_secs_f64() * 1e3;
    let vals: Vec<f64> = t.iter().map(|x| x.2).collect();
    let factor_ref = || {
        let m = SparseColMat::<usize, f64>::new_from_argsort(symbolic.clone(), &argsort, &vals)
            .expect("same pattern");
        Lu::try_new_with_symbolic(slu.clone(), m.as_ref()).expect("nonsingular")
    };
    let ref_ms = time_ms(reps, factor_ref);
    let lu = factor_ref();
    let mut x_ref = b.clone();
    let ref_solve_ms = time_ms(reps, || {
        x_ref.copy_from_slice(&b);
        lu.solve_in_place(faer::MatMut::from_column_major_slice_mut(&mut x_ref, n, 1));
    });
    println!(
        "  reference faer LU: symbolic {sym_ms:.2} ms, factorisation {ref_ms:.2} ms, solve {ref_solve_ms:.3} ms, residual {:.1e}",
        relative_residual(n, &t, &x_ref, &b)
    );

    // The plant's solver.
    let cache = SymbolicCache::default();
    let clock = Instant::now();
    Factorised::new(n, &t, &cache)?;
    let first_ms = clock.elapsed().as_secs_f64() * 1e3;
    let new_ms = time_ms(reps, || Factorised::new(n, &t, &cache).expect("factorises"));
    let f = Factorised::new(n, &t, &cache)?;
    let mut x = b.clone();
    let solve_ms = time_ms(reps, || {
        x.copy_from_slice(&b);
        f.solve(&mut x).expect("solves");
    });
    // A new triplet list with the same net-block pattern at every call (what a change of the
    // contact set that only touches the rigid-body couplings costs): alternate between the
    // list and the list with one more (zero) duplicate of its last entry.
    let mut t_alt = t.clone();
    t_alt.push((t[t.len() - 1].0, t[t.len() - 1].1, 0.0));
    let mut flip = false;
    let relist_ms = time_ms(reps, || {
        flip = !flip;
        Factorised::new(n, if flip { &t_alt } else { &t }, &cache).expect("factorises")
    });
    let diff = x
        .iter()
        .zip(&x_ref)
        .fold(0.0f64, |m, (a, r)| m.max((a - r).abs()))
        / x_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!(
        "  {f:?}: first (with symbolic) {first_ms:.2} ms, factorisation {new_ms:.2} ms, new triplet list with the same net-block pattern {relist_ms:.2} ms, solve {solve_ms:.3} ms, residual {:.1e}, |x - x_ref| / |x_ref| {diff:.1e}",
        relative_residual(n, &t, &x, &b)
    );
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let t_step = args
        .iter()
        .find_map(|a| a.strip_prefix("--t=").and_then(|v| v.parse::<f64>().ok()))
        .unwrap_or(3.0);
    let sizes: Vec<f64> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() {
        vec![2.0, 1.0]
    } else {
        sizes
    };
    for size in sizes {
        if let Err(e) = bench(size, t_step) {
            println!("mesh {size} m: {e}");
        }
    }
}

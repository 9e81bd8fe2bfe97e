//! Newton's method on an [`ImplicitSystem`] with a fixed pattern and factorisation reuse: the part
//! shared by the static and the dynamic solver.
//!
//! Prescribed DOFs are removed by replacing their rows and columns of the iteration matrix with
//! the identity and their residual entries with zero (their increments are then exactly zero);
//! the residual removed from those rows is the reaction.
//!
//! Modified-Newton policy ([`NewtonOptions`]): a factorisation is reused across iterations and
//! steps; it is refreshed when
//! 1. there is none, or `full_newton` is set (every iteration);
//! 2. the residual contraction ratio `|r_k| / |r_(k-1)|` exceeded `refactor_ratio` (0.5), i.e. the
//!    stale matrix no longer converges fast;
//! 3. `max_iterations_per_factorization` iterations have used it;
//! 4. the solver's step size (hence the matrix coefficients) changed.
//!
//! Convergence: `|r|_inf <= residual_tolerance`, or
//! `|dx|_inf <= increment_tolerance + relative_increment_tolerance |d|_inf` (d: the displacement
//! of the step / static solve). A step that fails with a reused matrix is retried once with full
//! Newton; a failure after that is an [`AncfError::NewtonFailed`] with the iterations and residual.
//! A step whose residual grows after an iteration with a fresh matrix is backtracked (the last
//! increment halved, at most 4 times per step).
//!
//! Measured (bench profile, `examples/pocket_drop.rs`, held pocket under 0.5 m/s^2 axial
//! acceleration, 5 ms steps, rho_inf 0.8): 2 m mesh 4.1 iterations and 0.26 factorisations per step,
//! 5.3 ms per step; 1 m mesh 4.0 and 0.30, 36 ms per step.

use super::assembly::{FactorKind, MatrixValues, PatternBuilder, SparseFactor};
use super::error::AncfError;
use super::system::{Evaluation, ImplicitSystem, IterationCoefficients};

/// Newton iteration settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonOptions {
    /// Maximum iterations per step (or per load step).
    pub max_iterations: usize,
    /// Absolute residual tolerance (infinity norm, the system's force unit, N).
    pub residual_tolerance: f64,
    /// Absolute increment tolerance (infinity norm, m for the net).
    pub increment_tolerance: f64,
    /// Increment tolerance relative to the infinity norm of the step displacement.
    pub relative_increment_tolerance: f64,
    /// Refactor when the residual contraction ratio exceeds this (0 < ratio <= 1).
    pub refactor_ratio: f64,
    /// Refactor after this many iterations on one factorisation.
    pub max_iterations_per_factorization: usize,
    /// Refactor at every iteration (full Newton).
    pub full_newton: bool,
    /// When a step converges on the increment, evaluate the residual once more so that the
    /// reactions belong to the final state (costs one residual evaluation per such step; without
    /// it the reactions lag by the last increment).
    pub exact_reactions: bool,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            residual_tolerance: 1e-6,
            increment_tolerance: 1e-12,
            relative_increment_tolerance: 1e-6,
            refactor_ratio: 0.5,
            max_iterations_per_factorization: 20,
            full_newton: false,
            exact_reactions: true,
        }
    }
}

impl NewtonOptions {
    /// Checks the settings; an error names the bad field.
    pub fn validate(&self) -> Result<(), AncfError> {
        if self.max_iterations == 0 {
            return Err(AncfError::invalid("max_iterations", "must be >= 1"));
        }
        for (name, v) in [
            ("residual_tolerance", self.residual_tolerance),
            ("increment_tolerance", self.increment_tolerance),
            (
                "relative_increment_tolerance",
                self.relative_increment_tolerance,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(AncfError::invalid(
                    name,
                    format!("must be finite and >= 0, got {v}"),
                ));
            }
        }
        if !(self.refactor_ratio > 0.0 && self.refactor_ratio <= 1.0) {
            return Err(AncfError::invalid("refactor_ratio", "must be in (0, 1]"));
        }
        if self.max_iterations_per_factorization == 0 {
            return Err(AncfError::invalid(
                "max_iterations_per_factorization",
                "must be >= 1",
            ));
        }
        Ok(())
    }
}

/// Counters of the solver's work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverStats {
    /// Converged steps (or load steps).
    pub steps: usize,
    /// Newton iterations (linear solves).
    pub iterations: usize,
    /// Numeric factorisations.
    pub factorizations: usize,
    /// Factorisations that fell back to LU.
    pub lu_factorizations: usize,
    /// Residual evaluations.
    pub residual_evaluations: usize,
    /// Steps retried with full Newton.
    pub retries: usize,
}

/// Pattern, factorisation, constraint bookkeeping and work vectors.
pub(crate) struct NewtonCore {
    pub factor: SparseFactor,
    pub prescribed: Vec<usize>,
    constrained_slots: Vec<usize>,
    diagonal_slots: Vec<usize>,
    pub residual: Vec<f64>,
    pub dx: Vec<f64>,
    pub reactions: Vec<f64>,
    pub since_factor: usize,
    pub symmetric: bool,
    pub stats: SolverStats,
    pub coefficients: Option<IterationCoefficients>,
}

impl NewtonCore {
    pub fn new<S: ImplicitSystem + ?Sized>(system: &mut S) -> Result<Self, AncfError> {
        let n = system.dof_count();
        let mut builder = PatternBuilder::new(n);
        system.add_pattern(&mut builder)?;
        let pattern = builder.build();
        system.bind_pattern(&pattern)?;
        let prescribed = system.prescribed_dofs();
        if prescribed.windows(2).any(|w| w[0] >= w[1]) || prescribed.last().is_some_and(|&d| d >= n)
        {
            return Err(AncfError::invalid(
                "prescribed_dofs",
                "must be sorted, unique and < dof_count",
            ));
        }
        let mut is_p = vec![false; n];
        for &d in &prescribed {
            is_p[d] = true;
        }
        let mut constrained_slots = Vec::new();
        let mut diagonal_slots = Vec::new();
        let (cp, ri) = (pattern.col_ptr(), pattern.row_indices());
        for j in 0..n {
            for s in cp[j]..cp[j + 1] {
                let i = ri[s];
                if is_p[i] || is_p[j] {
                    if i == j {
                        diagonal_slots.push(s);
                    } else {
                        constrained_slots.push(s);
                    }
                }
            }
        }
        let symmetric = system.is_symmetric();
        Ok(Self {
            factor: SparseFactor::new(pattern),
            reactions: vec![0.0; prescribed.len()],
            prescribed,
            constrained_slots,
            diagonal_slots,
            residual: vec![0.0; n],
            dx: vec![0.0; n],
            since_factor: 0,
            symmetric,
            stats: SolverStats::default(),
            coefficients: None,
        })
    }

    /// Evaluates the residual (and, with `coefficients`, the matrix, then factorises it).
    /// Returns the infinity norm of the free residual.
    pub fn evaluate<S: ImplicitSystem + ?Sized>(
        &mut self,
        system: &mut S,
        time: f64,
        load_factor: f64,
        velocity: &[f64],
        acceleration: &[f64],
        coefficients: Option<IterationCoefficients>,
    ) -> Result<f64, AncfError> {
        self.residual.iter_mut().for_each(|r| *r = 0.0);
        if coefficients.is_some() {
            self.factor.clear();
        }
        {
            let (pattern, values) = self.factor.parts_mut();
            let mut ev = Evaluation {
                time,
                load_factor,
                velocity,
                acceleration,
                residual: &mut self.residual,
                matrix: coefficients.map(|c| (MatrixValues::new(pattern, values), c)),
            };
            system.evaluate(&mut ev)?;
        }
        self.stats.residual_evaluations += 1;
        for (k, &d) in self.prescribed.iter().enumerate() {
            self.reactions[k] = self.residual[d];
            self.residual[d] = 0.0;
        }
        let norm = self.residual.iter().fold(0.0f64, |m, r| m.max(r.abs()));
        if !norm.is_finite() {
            return Err(AncfError::NonFinite { what: "residual" });
        }
        if let Some(c) = coefficients {
            let (_, values) = self.factor.parts_mut();
            for &s in &self.constrained_slots {
                values[s] = 0.0;
            }
            for &s in &self.diagonal_slots {
                values[s] = 1.0;
            }
            let kind = self.factor.factorize(self.symmetric)?;
            self.stats.factorizations += 1;
            if kind == FactorKind::Lu {
                self.stats.lu_factorizations += 1;
            }
            self.since_factor = 0;
            self.coefficients = Some(c);
        }
        Ok(norm)
    }

    /// `dx = -S⁻¹ r` with the current factorisation; returns `|dx|_inf`.
    pub fn solve(&mut self) -> Result<f64, AncfError> {
        for (d, r) in self.dx.iter_mut().zip(&self.residual) {
            *d = -r;
        }
        self.factor.solve_in_place(&mut self.dx)?;
        for &d in &self.prescribed {
            self.dx[d] = 0.0;
        }
        self.since_factor += 1;
        self.stats.iterations += 1;
        Ok(self.dx.iter().fold(0.0f64, |m, r| m.max(r.abs())))
    }
}

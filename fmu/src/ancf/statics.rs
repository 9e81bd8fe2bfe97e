//! Static equilibrium `g(q, 0, t) = 0` of an [`ImplicitSystem`] by Newton's method with load
//! stepping: the loads are scaled by `lambda = i / n` (the evaluation's `load_factor`) and the
//! prescribed displacements likewise, `i = 1..=n`, each load step solved by Newton from the
//! previous one. Newton policy: [`crate::ancf::newton`] (full Newton by default here).

use super::error::AncfError;
use super::newton::{NewtonCore, NewtonOptions, SolverStats};
use super::system::{ImplicitSystem, IterationCoefficients, PrescribedMotion};

/// What a static solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticReport {
    /// Load steps taken.
    pub load_steps: usize,
    /// Total Newton iterations.
    pub iterations: usize,
    /// Final residual infinity norm.
    pub residual: f64,
}

/// A static solver owning its system (pattern and symbolic factorisation built once).
pub struct StaticSolver<S: ImplicitSystem> {
    system: S,
    core: NewtonCore,
    options: NewtonOptions,
}

impl<S: ImplicitSystem> std::fmt::Debug for StaticSolver<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StaticSolver")
            .field("stats", &self.core.stats)
            .finish()
    }
}

impl<S: ImplicitSystem> StaticSolver<S> {
    /// Builds the solver; `options.full_newton` is forced on unless `modified` is true.
    pub fn new(mut system: S, options: NewtonOptions) -> Result<Self, AncfError> {
        options.validate()?;
        let core = NewtonCore::new(&mut system)?;
        Ok(Self {
            system,
            core,
            options,
        })
    }

    /// The system.
    pub fn system(&self) -> &S {
        &self.system
    }
    /// The system, mutably.
    pub fn system_mut(&mut self) -> &mut S {
        &mut self.system
    }
    /// Gives the system back.
    pub fn into_system(self) -> S {
        self.system
    }
    /// Reactions at the prescribed DOFs after the last solve.
    pub fn reactions(&self) -> &[f64] {
        &self.core.reactions
    }
    /// The prescribed DOFs.
    pub fn prescribed_dofs(&self) -> &[usize] {
        &self.core.prescribed
    }
    /// Work counters.
    pub fn stats(&self) -> SolverStats {
        self.core.stats
    }

    /// Solves for equilibrium at `time` (prescribed values at `time`) in `load_steps` >= 1 equal
    /// load increments. On failure the configuration is restored.
    pub fn solve(&mut self, time: f64, load_steps: usize) -> Result<StaticReport, AncfError> {
        if load_steps == 0 {
            return Err(AncfError::invalid("load_steps", "must be >= 1"));
        }
        let n = self.system.dof_count();
        let zero = vec![0.0; n];
        let mut d = vec![0.0; n];
        self.system.begin_step();
        let mut motion = vec![PrescribedMotion::default(); self.core.prescribed.len()];
        self.system.prescribed_motion(time, &mut motion)?;
        let coef = IterationCoefficients {
            mass: 0.0,
            damping: 0.0,
            stiffness: 1.0,
        };
        self.core.factor.invalidate();
        let opts = self.options;
        let mut total_it = 0;
        let mut res = f64::INFINITY;
        for step in 1..=load_steps {
            let lambda = step as f64 / load_steps as f64;
            for (k, &dof) in self.core.prescribed.iter().enumerate() {
                d[dof] = lambda * motion[k].displacement;
            }
            self.system.set_displacement(&d);
            let mut converged = false;
            let mut prev: Option<f64> = None;
            let mut inc = f64::INFINITY;
            for _ in 0..opts.max_iterations {
                let refactor = opts.full_newton
                    || !self.core.factor.is_factorized()
                    || self.core.since_factor >= opts.max_iterations_per_factorization
                    || prev.is_some_and(|r| r > 0.0 && res > opts.refactor_ratio * r);
                res = match self.core.evaluate(
                    &mut self.system,
                    time,
                    lambda,
                    &zero,
                    &zero,
                    refactor.then_some(coef),
                ) {
                    Ok(r) => r,
                    Err(e) => {
                        self.system.set_displacement(&zero);
                        return Err(e);
                    }
                };
                if res <= opts.residual_tolerance {
                    converged = true;
                    break;
                }
                inc = match self.core.solve() {
                    Ok(v) => v,
                    Err(e) => {
                        self.system.set_displacement(&zero);
                        return Err(e);
                    }
                };
                total_it += 1;
                let mut dmax = 0.0f64;
                for i in 0..n {
                    d[i] += self.core.dx[i];
                    dmax = dmax.max(d[i].abs());
                }
                self.system.set_displacement(&d);
                prev = Some(res);
                if inc <= opts.increment_tolerance + opts.relative_increment_tolerance * dmax {
                    // one more residual for exact reactions
                    res = self
                        .core
                        .evaluate(&mut self.system, time, lambda, &zero, &zero, None)?;
                    converged = true;
                    break;
                }
            }
            if !converged {
                self.system.set_displacement(&zero);
                return Err(AncfError::NewtonFailed {
                    iterations: opts.max_iterations,
                    residual: res,
                    increment: inc,
                    reason: "static load step did not converge",
                });
            }
            self.core.stats.steps += 1;
        }
        self.system.store_reactions(&self.core.reactions);
        Ok(StaticReport {
            load_steps,
            iterations: total_it,
            residual: res,
        })
    }
}

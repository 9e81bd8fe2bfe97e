//! Generalized-alpha time integration (Chung and Hulbert 1993) of an [`ImplicitSystem`], in the
//! form of Arnold and Brüls 2007 (equilibrium at `t_(n+1)`, algorithmic acceleration `a`), which
//! is also the Lie-group form of Brüls and Cardona 2010 when the system's retraction is an
//! exponential map:
//!
//! ```text
//! (1 - alpha_m) a_(n+1) + alpha_m a_n = (1 - alpha_f) u''_(n+1) + alpha_f u''_n
//! d       = h v_n + h^2 (1/2 - beta) a_n + h^2 beta a_(n+1),   q_(n+1) = q_n ⊕ d
//! v_(n+1) = v_n + h (1 - gamma) a_n + h gamma a_(n+1)
//! M u''_(n+1) + g(q_(n+1), v_(n+1), t_(n+1)) = 0
//! alpha_m = (2 rho - 1)/(rho + 1), alpha_f = rho/(rho + 1), gamma = 1/2 + alpha_f - alpha_m,
//! beta = (gamma + 1/2)^2 / 4
//! ```
//!
//! with `rho = rho_inf` in [0, 1] (1: no numerical dissipation, trapezoidal rule). Newton unknown:
//! the displacement `d`; `du'' = beta' dd`, `dv = gamma' dd`, iteration matrix
//! `beta' M + gamma' C + K`, `beta' = (1 - alpha_m)/(beta h^2 (1 - alpha_f))`,
//! `gamma' = gamma/(beta h)`. Newton policy: see [`crate::ancf::newton`].

use super::error::{positive, AncfError};
use super::newton::{NewtonCore, NewtonOptions, SolverStats};
use super::system::{ImplicitSystem, IterationCoefficients, PrescribedMotion};

/// The generalized-alpha parameters for a spectral radius at infinity `rho_inf`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneralizedAlpha {
    /// Spectral radius at infinite frequency (0..=1).
    pub rho_inf: f64,
    /// `alpha_m`.
    pub alpha_m: f64,
    /// `alpha_f`.
    pub alpha_f: f64,
    /// `gamma`.
    pub gamma: f64,
    /// `beta`.
    pub beta: f64,
}

impl GeneralizedAlpha {
    /// Chung-Hulbert parameters; an error unless `0 <= rho_inf <= 1`.
    pub fn new(rho_inf: f64) -> Result<Self, AncfError> {
        if !(0.0..=1.0).contains(&rho_inf) {
            return Err(AncfError::invalid(
                "rho_inf",
                format!("must be in [0, 1], got {rho_inf}"),
            ));
        }
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let gamma = 0.5 + alpha_f - alpha_m;
        let beta = 0.25 * (gamma + 0.5).powi(2);
        Ok(Self {
            rho_inf,
            alpha_m,
            alpha_f,
            gamma,
            beta,
        })
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Time at the end of the step (s).
    pub time: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// Final residual infinity norm.
    pub residual: f64,
    /// Whether it was retried with full Newton.
    pub retried: bool,
}

/// A generalized-alpha integrator owning its system.
pub struct DynamicSolver<S: ImplicitSystem> {
    system: S,
    core: NewtonCore,
    params: GeneralizedAlpha,
    options: NewtonOptions,
    step_size: f64,
    time: f64,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    algorithmic: Vec<f64>,
    displacement: Vec<f64>,
    motion: Vec<PrescribedMotion>,
    saved: [Vec<f64>; 3],
}

impl<S: ImplicitSystem> std::fmt::Debug for DynamicSolver<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DynamicSolver")
            .field("time", &self.time)
            .field("step_size", &self.step_size)
            .field("params", &self.params)
            .field("stats", &self.core.stats)
            .finish()
    }
}

impl<S: ImplicitSystem> DynamicSolver<S> {
    /// Builds the pattern and the symbolic factorisation, starts at `time` (s) at rest (zero
    /// velocities), and computes consistent initial accelerations `M a0 = -g(q0, 0, t0)`.
    pub fn new(
        system: S,
        time: f64,
        step_size: f64,
        params: GeneralizedAlpha,
        options: NewtonOptions,
    ) -> Result<Self, AncfError> {
        Self::with_velocity(system, time, step_size, params, options, None)
    }

    /// As [`DynamicSolver::new`] with initial velocities `velocity` (length `dof_count`; at the
    /// prescribed DOFs the prescribed velocity wins after the first step).
    pub fn with_velocity(
        mut system: S,
        time: f64,
        step_size: f64,
        params: GeneralizedAlpha,
        options: NewtonOptions,
        velocity: Option<&[f64]>,
    ) -> Result<Self, AncfError> {
        positive("step_size", step_size)?;
        if !time.is_finite() {
            return Err(AncfError::invalid("time", "must be finite"));
        }
        options.validate()?;
        let n = system.dof_count();
        let core = NewtonCore::new(&mut system)?;
        let v = match velocity {
            Some(v) if v.len() != n => {
                return Err(AncfError::invalid(
                    "velocity",
                    format!("length {} != {n}", v.len()),
                ))
            }
            Some(v) if v.iter().any(|x| !x.is_finite()) => {
                return Err(AncfError::invalid("velocity", "non-finite"))
            }
            Some(v) => v.to_vec(),
            None => vec![0.0; n],
        };
        let motion = vec![PrescribedMotion::default(); core.prescribed.len()];
        let mut s = Self {
            system,
            core,
            params,
            options,
            step_size,
            time,
            velocity: v,
            acceleration: vec![0.0; n],
            algorithmic: vec![0.0; n],
            displacement: vec![0.0; n],
            motion,
            saved: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        };
        s.initialize_acceleration()?;
        Ok(s)
    }

    /// Recomputes `a = -M⁻¹ g(q, v, t)` at the free DOFs (prescribed DOFs: their prescribed
    /// acceleration at `t`), and sets the algorithmic acceleration equal to it.
    pub fn initialize_acceleration(&mut self) -> Result<(), AncfError> {
        let zero = vec![0.0; self.velocity.len()];
        self.system.begin_step();
        self.system.prescribed_motion(self.time, &mut self.motion)?;
        let mass_only = IterationCoefficients {
            mass: 1.0,
            damping: 0.0,
            stiffness: 0.0,
        };
        for (k, &d) in self.core.prescribed.iter().enumerate() {
            self.velocity[d] = self.motion[k].velocity;
        }
        self.core.evaluate(
            &mut self.system,
            self.time,
            1.0,
            &self.velocity,
            &zero,
            Some(mass_only),
        )?;
        self.core.solve()?;
        self.acceleration.copy_from_slice(&self.core.dx);
        for (k, &d) in self.core.prescribed.iter().enumerate() {
            self.acceleration[d] = self.motion[k].acceleration;
        }
        self.algorithmic.copy_from_slice(&self.acceleration);
        self.core.factor.invalidate();
        self.core.coefficients = None;
        Ok(())
    }

    /// The system.
    pub fn system(&self) -> &S {
        &self.system
    }
    /// The system, mutably (e.g. to update prescribed values between steps). Changing its DOFs,
    /// pattern or prescribed set needs a new solver.
    pub fn system_mut(&mut self) -> &mut S {
        &mut self.system
    }
    /// Gives the system back.
    pub fn into_system(self) -> S {
        self.system
    }
    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Step size (s).
    pub fn step_size(&self) -> f64 {
        self.step_size
    }
    /// Changes the step size (the next step refactors).
    pub fn set_step_size(&mut self, h: f64) -> Result<(), AncfError> {
        positive("step_size", h)?;
        if h != self.step_size {
            self.step_size = h;
            self.core.factor.invalidate();
        }
        Ok(())
    }
    /// Velocities (velocity space).
    pub fn velocity(&self) -> &[f64] {
        &self.velocity
    }
    /// Physical accelerations.
    pub fn acceleration(&self) -> &[f64] {
        &self.acceleration
    }
    /// The prescribed DOFs (order of [`DynamicSolver::reactions`]).
    pub fn prescribed_dofs(&self) -> &[usize] {
        &self.core.prescribed
    }
    /// Reactions at the prescribed DOFs after the last step: the generalised force the
    /// constraints apply to the system.
    pub fn reactions(&self) -> &[f64] {
        &self.core.reactions
    }
    /// Work counters.
    pub fn stats(&self) -> SolverStats {
        self.core.stats
    }
    /// Newton options.
    pub fn options_mut(&mut self) -> &mut NewtonOptions {
        &mut self.options
    }

    fn coefficients(&self) -> IterationCoefficients {
        let p = &self.params;
        let h = self.step_size;
        IterationCoefficients {
            mass: (1.0 - p.alpha_m) / (p.beta * h * h * (1.0 - p.alpha_f)),
            damping: p.gamma / (p.beta * h),
            stiffness: 1.0,
        }
    }

    /// Advances one step of `step_size`. On failure the state is left at the step start and the
    /// error says why.
    pub fn step(&mut self) -> Result<StepReport, AncfError> {
        self.saved[0].copy_from_slice(&self.velocity);
        self.saved[1].copy_from_slice(&self.acceleration);
        self.saved[2].copy_from_slice(&self.algorithmic);
        self.system.begin_step();
        match self.attempt(self.options.full_newton) {
            Ok(r) => Ok(r),
            Err(AncfError::NewtonFailed { .. })
            | Err(AncfError::NonFinite { .. })
            | Err(AncfError::Factorization { .. })
                if !self.options.full_newton =>
            {
                self.restore();
                self.core.stats.retries += 1;
                self.core.factor.invalidate();
                let mut r = self.attempt(true).inspect_err(|_| self.restore())?;
                r.retried = true;
                Ok(r)
            }
            Err(e) => {
                self.restore();
                Err(e)
            }
        }
    }

    fn restore(&mut self) {
        self.velocity.copy_from_slice(&self.saved[0]);
        self.acceleration.copy_from_slice(&self.saved[1]);
        self.algorithmic.copy_from_slice(&self.saved[2]);
        self.displacement.iter_mut().for_each(|d| *d = 0.0);
        self.system.set_displacement(&self.displacement);
    }

    fn attempt(&mut self, full_newton: bool) -> Result<StepReport, AncfError> {
        let p = self.params;
        let h = self.step_size;
        let t1 = self.time + h;
        let coef = self.coefficients();
        if self.core.coefficients != Some(coef) {
            self.core.factor.invalidate();
        }
        let da = (1.0 - p.alpha_f) / (1.0 - p.alpha_m);
        // predictor: constant physical acceleration
        for i in 0..self.velocity.len() {
            let (v, udd, a) = (self.velocity[i], self.acceleration[i], self.algorithmic[i]);
            let a1 =
                ((1.0 - p.alpha_f) * udd + p.alpha_f * udd - p.alpha_m * a) / (1.0 - p.alpha_m);
            self.displacement[i] = h * v + h * h * ((0.5 - p.beta) * a + p.beta * a1);
            self.velocity[i] = v + h * ((1.0 - p.gamma) * a + p.gamma * a1);
            self.algorithmic[i] = a1;
        }
        self.system.prescribed_motion(t1, &mut self.motion)?;
        for (k, &d) in self.core.prescribed.iter().enumerate() {
            let m = self.motion[k];
            self.displacement[d] = m.displacement;
            self.velocity[d] = m.velocity;
            self.algorithmic[d] = ((1.0 - p.alpha_f) * m.acceleration
                + p.alpha_f * self.saved[1][d]
                - p.alpha_m * self.saved[2][d])
                / (1.0 - p.alpha_m);
            self.acceleration[d] = m.acceleration;
        }
        self.system.set_displacement(&self.displacement);
        let opts = self.options;
        let mut prev: Option<f64> = None;
        let (mut res, mut inc) = (f64::INFINITY, f64::INFINITY);
        for it in 0..opts.max_iterations {
            let refactor = full_newton
                || !self.core.factor.is_factorized()
                || self.core.since_factor >= opts.max_iterations_per_factorization;
            res = self.core.evaluate(
                &mut self.system,
                t1,
                1.0,
                &self.velocity,
                &self.acceleration,
                refactor.then_some(coef),
            )?;
            if res <= opts.residual_tolerance {
                return Ok(self.finish(t1, it, res));
            }
            if !refactor && prev.is_some_and(|r| res > opts.refactor_ratio * r) {
                res = self.core.evaluate(
                    &mut self.system,
                    t1,
                    1.0,
                    &self.velocity,
                    &self.acceleration,
                    Some(coef),
                )?;
            }
            inc = self.core.solve()?;
            let mut dmax = 0.0f64;
            for i in 0..self.displacement.len() {
                let dx = self.core.dx[i];
                self.displacement[i] += dx;
                self.velocity[i] += coef.damping * dx;
                self.acceleration[i] += coef.mass * dx;
                self.algorithmic[i] += da * coef.mass * dx;
                dmax = dmax.max(self.displacement[i].abs());
            }
            self.system.set_displacement(&self.displacement);
            if inc <= opts.increment_tolerance + opts.relative_increment_tolerance * dmax {
                return Ok(self.finish(t1, it + 1, res));
            }
            prev = Some(res);
        }
        Err(AncfError::NewtonFailed {
            iterations: opts.max_iterations,
            residual: res,
            increment: inc,
            reason: "no convergence within max_iterations",
        })
    }

    fn finish(&mut self, t1: f64, iterations: usize, residual: f64) -> StepReport {
        self.time = t1;
        self.core.stats.steps += 1;
        self.system.store_reactions(&self.core.reactions);
        StepReport {
            time: t1,
            iterations,
            residual,
            retried: false,
        }
    }
}

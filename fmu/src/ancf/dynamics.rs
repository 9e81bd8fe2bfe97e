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
    /// Builds the pattern and the symbolic factorisation, starts at `time` (s) with the
    /// system's own initial velocities ([`ImplicitSystem::initial_velocity`]: at rest for a
    /// net, the target's velocity and rates for a net and a target), and computes consistent
    /// initial accelerations `M a0 = -g(q0, v0, t0)`.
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
    /// prescribed DOFs the prescribed velocity wins after the first step) instead of the
    /// system's; `None` takes the system's.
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
            None => system.initial_velocity(),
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
        let mut fresh_step = false;
        let mut backtracks = 0;
        let mut it = 0;
        while it < opts.max_iterations {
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
            // Backtracking: a step computed with a fresh matrix that increased the residual is
            // halved (at most 4 times per step; the residual is re-evaluated, not refactored).
            if let Some(r0) = prev {
                if fresh_step && res > r0 && backtracks < 4 {
                    backtracks += 1;
                    self.apply_increment(-0.5, da, coef);
                    self.core.dx.iter_mut().for_each(|x| *x *= 0.5);
                    continue;
                }
            }
            let stale = !refactor && prev.is_some_and(|r| res > opts.refactor_ratio * r);
            if stale {
                res = self.core.evaluate(
                    &mut self.system,
                    t1,
                    1.0,
                    &self.velocity,
                    &self.acceleration,
                    Some(coef),
                )?;
            }
            fresh_step = refactor || stale;
            inc = self.core.solve()?;
            let dmax = self.apply_increment(1.0, da, coef);
            it += 1;
            if inc <= opts.increment_tolerance + opts.relative_increment_tolerance * dmax {
                if opts.exact_reactions {
                    res = self.core.evaluate(
                        &mut self.system,
                        t1,
                        1.0,
                        &self.velocity,
                        &self.acceleration,
                        None,
                    )?;
                }
                return Ok(self.finish(t1, it, res));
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

    /// Adds `scale * dx` to the displacement and the consistent velocity and accelerations;
    /// returns `|d|_inf`.
    fn apply_increment(&mut self, scale: f64, da: f64, coef: IterationCoefficients) -> f64 {
        let mut dmax = 0.0f64;
        for i in 0..self.displacement.len() {
            let dx = scale * self.core.dx[i];
            self.displacement[i] += dx;
            self.velocity[i] += coef.damping * dx;
            self.acceleration[i] += coef.mass * dx;
            self.algorithmic[i] += da * coef.mass * dx;
            dmax = dmax.max(self.displacement[i].abs());
        }
        self.system.set_displacement(&self.displacement);
        dmax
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::constraints::NodeCoordinates;
    use crate::ancf::loads::{Loads, Pressure, PressureDirection};
    use crate::ancf::material::NetPlate;
    use crate::ancf::mesh::{Mesh, PocketGeometry};
    use crate::ancf::net::NetSystem;
    use crate::ancf::statics::tests::square_plate;
    use crate::ancf::statics::StaticSolver;
    use std::sync::Arc;

    #[test]
    fn undamped_plate_vibration_keeps_its_energy_for_10_s() {
        let (mut net, _) = square_plate(4, false);
        net.set_loads(Loads {
            pressure: Some(Pressure {
                value: 1000.0,
                direction: PressureDirection::Fixed([0.0, 0.0, 1.0]),
            }),
            ..Loads::default()
        })
        .unwrap();
        let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
        s.solve(0.0, 1).unwrap();
        let mut net = s.into_system();
        net.set_loads(Loads::default()).unwrap();
        let e0 = net.strain_energy();
        let opts = NewtonOptions {
            residual_tolerance: 1e-9,
            ..NewtonOptions::default()
        };
        let mut dynsolver =
            DynamicSolver::new(net, 0.0, 1e-3, GeneralizedAlpha::new(1.0).unwrap(), opts).unwrap();
        let mut worst = 0.0f64;
        let mut min_strain = f64::INFINITY;
        for _ in 0..10_000 {
            dynsolver.step().unwrap();
            let sys = dynsolver.system();
            let u = sys.strain_energy();
            let e = sys.kinetic_energy(dynsolver.velocity()) + u;
            worst = worst.max((e - e0).abs() / e0);
            min_strain = min_strain.min(u / e0);
        }
        let st = dynsolver.stats();
        eprintln!("plate energy drift over 10 s: {worst:e}; min U/E0 {min_strain}; {st:?}");
        assert!(min_strain < 0.05, "the plate must actually vibrate");
        assert!(worst < 1e-3, "energy drift {worst}");
        assert!(
            st.factorizations < st.iterations / 10,
            "the factorisation must be reused"
        );
    }

    #[test]
    fn stiffness_proportional_damping_decays_the_first_mode_at_beta_omega_squared() {
        // Kelvin-Voigt damping beta K: modal damping ratio beta omega / 2, so the energy of the
        // first mode decays as exp(-beta omega_1^2 t) (omega_1 of this mesh, from inverse iteration).
        let (mut net, _) = square_plate(4, false);
        let omega = crate::ancf::modal::lowest_mode(&mut net, 0.0, 40)
            .unwrap()
            .omega;
        net.set_loads(Loads {
            pressure: Some(Pressure {
                value: 1000.0,
                direction: PressureDirection::Fixed([0.0, 0.0, 1.0]),
            }),
            ..Loads::default()
        })
        .unwrap();
        let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
        s.solve(0.0, 1).unwrap();
        let mut net = s.into_system();
        net.set_loads(Loads::default()).unwrap();
        let beta = 1e-5;
        net.set_damping(crate::ancf::net::StructuralDamping {
            stiffness_proportional: beta,
            mass_proportional: 0.0,
        })
        .unwrap();
        let opts = NewtonOptions {
            residual_tolerance: 1e-9,
            ..NewtonOptions::default()
        };
        let mut d =
            DynamicSolver::new(net, 0.0, 5e-4, GeneralizedAlpha::new(1.0).unwrap(), opts).unwrap();
        let energy = |d: &DynamicSolver<NetSystem>| {
            d.system().kinetic_energy(d.velocity()) + d.system().strain_energy()
        };
        // average the energy over one period around t1 and t2 (it oscillates slightly with the
        // damping force's phase)
        let period = 2.0 * std::f64::consts::PI / omega;
        let mean_energy = |d: &mut DynamicSolver<NetSystem>, until: f64| {
            while d.time() < until - period {
                d.step().unwrap();
            }
            let (mut acc, mut n) = (0.0, 0);
            while d.time() < until {
                d.step().unwrap();
                acc += energy(d);
                n += 1;
            }
            acc / n as f64
        };
        let e1 = mean_energy(&mut d, 0.2);
        let e2 = mean_energy(&mut d, 0.7);
        let rate = -(e2 / e1).ln() / 0.5;
        let expected = beta * omega * omega;
        eprintln!("energy decay rate {rate} 1/s, beta omega^2 = {expected} 1/s");
        // measured: 0.87070 vs 0.87065 1/s
        assert!(
            (rate - expected).abs() < 0.01 * expected,
            "{rate} vs {expected}"
        );
    }

    fn spinning_pocket(rho_inf: f64, h: f64, steps: usize) -> (f64, f64, f64) {
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        let v = net.rigid_velocity([0.01, -0.02, 0.0], [0.0, 0.3, 0.0]);
        let p0 = net.linear_momentum(&v);
        let l0 = net.angular_momentum(&v);
        let mut s = DynamicSolver::with_velocity(
            net,
            0.0,
            h,
            GeneralizedAlpha::new(rho_inf).unwrap(),
            NewtonOptions::default(),
            Some(&v),
        )
        .unwrap();
        let (mut dp, mut dl) = (0.0f64, 0.0f64);
        for _ in 0..steps {
            s.step().unwrap();
            let p = s.system().linear_momentum(s.velocity());
            let l = s.system().angular_momentum(s.velocity());
            for i in 0..3 {
                dp = dp.max((p[i] - p0[i]).abs());
                dl = dl.max((l[i] - l0[i]).abs());
            }
        }
        let pn = (p0[0].powi(2) + p0[1].powi(2) + p0[2].powi(2)).sqrt();
        let ln = (l0[0].powi(2) + l0[1].powi(2) + l0[2].powi(2)).sqrt();
        let stretch = s.system().strain_energy();
        (dp / pn, dl / ln, stretch)
    }

    #[test]
    fn free_spinning_pocket_keeps_linear_and_angular_momentum() {
        let mut errors = Vec::new();
        for (rho, h, steps) in [(0.8, 5e-3, 60), (0.8, 2.5e-3, 120), (1.0, 5e-3, 60)] {
            let (dp, dl, u) = spinning_pocket(rho, h, steps);
            errors.push(dl);
            eprintln!(
                "pocket spin rho_inf {rho}: relative momentum errors P {dp:e}, L {dl:e}; U = {u} J"
            );
            assert!(u > 0.0, "the spin must load the hoop threads");
            assert!(dp < 1e-9, "linear momentum {dp}");
            // generalized-alpha conserves P exactly; L to its accuracy (measured 2.3e-7, 7e-8
            // and 6e-7 over 0.3 s)
            assert!(dl < 1e-5, "angular momentum {dl}");
        }
        assert!(
            errors[1] < errors[0],
            "L error must shrink with the step: {errors:?}"
        );
    }

    #[test]
    fn hanging_pocket_reactions_carry_its_weight() {
        // Rods and root ring held (position and slope along the rod), body force along the axis:
        // the reactions at the prescribed positions sum to the weight; dynamic run with damping
        // settles towards it too.
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let mut net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        for k in 0..8 {
            net.fix_node_set(&format!("rod_{k}"), NodeCoordinates::PositionAndSlopeY)
                .unwrap();
        }
        net.fix_node_set("root_ring", NodeCoordinates::Position)
            .unwrap();
        let g = [0.0, -2.0, 0.0];
        net.set_loads(Loads {
            body_acceleration: g,
            ..Loads::default()
        })
        .unwrap();
        let weight = net.total_mass() * 2.0;
        let mut s = DynamicSolver::new(
            net,
            0.0,
            5e-3,
            GeneralizedAlpha::new(0.7).unwrap(),
            NewtonOptions::default(),
        )
        .unwrap();
        for _ in 0..20 {
            s.step().unwrap();
        }
        // reactions balance weight plus inertia: sum_y R = -F_body_y + (M a)_y total
        let dofs = s.prescribed_dofs().to_vec();
        let ry: f64 = dofs
            .iter()
            .zip(s.reactions())
            .filter(|(&d, _)| d % 9 == 1)
            .map(|(_, r)| *r)
            .sum();
        let sys = s.system();
        let a = s.acceleration();
        let inertia_y = sys.linear_momentum(a)[1]; // Σ M a (y) over the whole net
                                                   // Newton: Σ_free r = 0 and Σ_prescribed r = R, so Σ (M a)_y - m g_y = R_y
        assert!(
            (ry - (inertia_y + weight)).abs() < 1e-6 * weight,
            "R_y {ry} vs M a {inertia_y} + weight {weight}"
        );
        // reading the constraint reactions from the system gives the same numbers
        assert_eq!(sys.constraints().reactions(), s.reactions());
    }

    fn held_pocket(full_newton: bool) -> DynamicSolver<NetSystem> {
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let mut net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        for k in 0..8 {
            net.fix_node_set(&format!("rod_{k}"), NodeCoordinates::PositionAndSlopeY)
                .unwrap();
        }
        net.set_loads(Loads {
            body_acceleration: [0.3, -1.0, 0.0],
            ..Loads::default()
        })
        .unwrap();
        let opts = NewtonOptions {
            full_newton,
            ..NewtonOptions::default()
        };
        DynamicSolver::new(net, 0.0, 5e-3, GeneralizedAlpha::new(0.8).unwrap(), opts).unwrap()
    }

    #[test]
    fn modified_newton_reuses_factorisations_and_matches_full_newton() {
        let (mut a, mut b) = (held_pocket(false), held_pocket(true));
        for _ in 0..15 {
            a.step().unwrap();
            b.step().unwrap();
        }
        let (sa, sb) = (a.stats(), b.stats());
        let diff = a
            .system()
            .q()
            .iter()
            .zip(b.system().q())
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let moved = a
            .system()
            .q()
            .iter()
            .zip(a.system().mesh().reference_vector())
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        eprintln!(
            "modified {sa:?}\nfull {sb:?}\nmax |q_mod - q_full| = {diff:e} (motion {moved:e})"
        );
        assert!(diff < 1e-6 * moved.max(1e-6), "{diff} vs {moved}");
        // measured over 15 steps: modified 40 factorisations / 187 iterations, full 93 / 78
        assert!(sa.factorizations * 2 < sb.factorizations);
        assert!(sb.factorizations >= sb.iterations);
    }

    #[test]
    fn prescribed_motion_closure_drives_a_rigidly_moving_pocket_without_reactions() {
        // Rods and root follow a closure: constant-velocity translation. The free net starting with
        // the same velocity must move rigidly: no strain, no reaction.
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let mut net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        for k in 0..8 {
            net.fix_node_set(&format!("rod_{k}"), NodeCoordinates::PositionAndSlopeY)
                .unwrap();
        }
        net.fix_node_set("root_ring", NodeCoordinates::Position)
            .unwrap();
        let v0 = [0.2, -0.1, 0.05];
        let q0 = net.q().to_vec();
        net.constraints_mut()
            .set_motion(Box::new(move |t, dofs, out| {
                for (o, &d) in out.iter_mut().zip(dofs) {
                    let c = d % 9;
                    let vel = if c < 3 { v0[c] } else { 0.0 };
                    o.value = q0[d] + vel * t;
                    o.velocity = vel;
                    o.acceleration = 0.0;
                }
            }));
        let v = net.rigid_velocity(v0, [0.0; 3]);
        let mut s = DynamicSolver::with_velocity(
            net,
            0.0,
            5e-3,
            GeneralizedAlpha::new(0.8).unwrap(),
            NewtonOptions::default(),
            Some(&v),
        )
        .unwrap();
        for _ in 0..20 {
            s.step().unwrap();
        }
        let t = s.time();
        let sys = s.system();
        for n in 0..sys.mesh().node_count() {
            let p = sys.node_position(n);
            for c in 0..3 {
                let expected = sys.mesh().reference[n][c] + v0[c] * t;
                assert!((p[c] - expected).abs() < 1e-9, "node {n}: {p:?}");
            }
        }
        let rmax = s.reactions().iter().fold(0.0f64, |m, r| m.max(r.abs()));
        assert!(rmax < 1e-6, "reaction {rmax}");
        assert!(sys.strain_energy() < 1e-12);
    }

    #[test]
    fn bad_parameters_and_failures_are_errors() {
        assert!(matches!(
            GeneralizedAlpha::new(1.5),
            Err(AncfError::InvalidParameter {
                name: "rho_inf",
                ..
            })
        ));
        let mesh = Mesh::rectangular_plate(1.0, 1.0, 2, 2).unwrap();
        let net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        let r = DynamicSolver::new(
            net,
            0.0,
            -1.0,
            GeneralizedAlpha::new(0.8).unwrap(),
            NewtonOptions::default(),
        );
        assert!(matches!(
            r,
            Err(AncfError::InvalidParameter {
                name: "step_size",
                ..
            })
        ));
        // one Newton iteration allowed and a tolerance nobody meets: a NewtonFailed error, state kept
        let mesh = Mesh::rectangular_plate(1.0, 1.0, 2, 2).unwrap();
        let mut net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        net.set_loads(Loads {
            point_forces: vec![(4, [0.0, 0.0, 50.0])],
            ..Loads::default()
        })
        .unwrap();
        let opts = NewtonOptions {
            max_iterations: 1,
            residual_tolerance: 0.0,
            increment_tolerance: 0.0,
            relative_increment_tolerance: 0.0,
            ..NewtonOptions::default()
        };
        let mut s =
            DynamicSolver::new(net, 0.0, 1e-2, GeneralizedAlpha::new(0.8).unwrap(), opts).unwrap();
        let q0 = s.system().q().to_vec();
        match s.step() {
            Err(AncfError::NewtonFailed {
                iterations,
                residual,
                ..
            }) => {
                assert_eq!(iterations, 1);
                assert!(residual.is_finite());
            }
            other => panic!("expected NewtonFailed, got {other:?}"),
        }
        assert_eq!(s.system().q(), &q0[..]);
        assert_eq!(s.time(), 0.0);
    }
}

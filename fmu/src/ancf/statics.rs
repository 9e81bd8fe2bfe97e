//! Static equilibrium `g(q, 0, t) = 0` of an [`ImplicitSystem`] by Newton's method with load
//! stepping: the loads are scaled by `lambda = i / n` (the evaluation's `load_factor`) and the
//! prescribed displacements likewise, `i = 1..=n`, each load step solved by Newton from the
//! previous one. Newton policy: [`crate::ancf::newton`] (modified Newton unless
//! `full_newton` is set); a converged load step ends with one more residual evaluation, so the
//! reactions belong to the final state.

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
    /// Builds the solver: the pattern, its slot maps and (at the first factorisation) the
    /// symbolic analysis, once.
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::ancf::constraints::NodeCoordinates;
    use crate::ancf::loads::{Loads, Pressure, PressureDirection};
    use crate::ancf::material::{IsotropicPlate, NetPlate, PlateMaterial};
    use crate::ancf::mesh::Mesh;
    use crate::ancf::net::NetSystem;
    use std::sync::Arc;

    /// A unit square plate with in-plane DOFs held (pure bending) and edge conditions:
    /// simple support fixes w and the slope along the edge, clamping also the normal slope.
    pub(crate) fn square_plate(n: usize, clamped: bool) -> (NetSystem, f64) {
        let plate = IsotropicPlate::new(70e9, 0.3, 0.01, 2700.0).unwrap();
        let d = plate.flexural_rigidity();
        let mesh = Mesh::rectangular_plate(1.0, 1.0, n, n).unwrap();
        let mut net = NetSystem::new(mesh, Arc::new(plate));
        for node in 0..net.mesh().node_count() {
            for off in [0, 1, 3, 4, 6, 7] {
                net.fix_dof(9 * node + off).unwrap();
            }
        }
        for (set, along) in [
            ("edge_x0", 8),
            ("edge_x1", 8),
            ("edge_y0", 5),
            ("edge_y1", 5),
        ] {
            for &node in net.mesh().node_set(set).unwrap().to_vec().iter() {
                net.fix_dof(9 * node + 2).unwrap();
                net.fix_dof(9 * node + along).unwrap();
                if clamped {
                    net.fix_dof(9 * node + 5).unwrap();
                    net.fix_dof(9 * node + 8).unwrap();
                }
            }
        }
        (net, d)
    }

    fn centre_deflection(n: usize, clamped: bool, q: f64) -> f64 {
        let (mut net, _) = square_plate(n, clamped);
        net.set_loads(Loads {
            pressure: Some(Pressure {
                value: q,
                direction: PressureDirection::Fixed([0.0, 0.0, 1.0]),
            }),
            ..Loads::default()
        })
        .unwrap();
        let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
        s.solve(0.0, 1).unwrap();
        let c = n / 2 + (n + 1) * (n / 2);
        s.system().node_position(c)[2]
    }

    #[test]
    fn plate_centre_deflection_converges_to_kirchhoff() {
        let q = 100.0;
        let (_, d) = square_plate(2, false);
        for (clamped, coef) in [(false, 0.00406), (true, 0.00126)] {
            let exact = coef * q / d;
            let errs: Vec<f64> = [4, 8, 16]
                .iter()
                .map(|&n| (centre_deflection(n, clamped, q) - exact).abs() / exact)
                .collect();
            eprintln!("clamped {clamped}: relative errors at 4, 8, 16 elements per side {errs:?}");
            assert!(errs[1] < errs[0] && errs[2] <= errs[1] + 1e-3);
            // measured: SS 6.6 %, 1.7 %, 0.46 %; clamped 11.4 %, 3.5 %, 1.2 % (O(h^2));
            // Timoshenko's coefficients carry 3 figures (0.1-0.4 %). Within 2 %: SS from 8x8,
            // clamped at 16x16.
            assert!(errs[2] < 0.02, "{errs:?}");
            if !clamped {
                assert!(errs[1] < 0.02, "{errs:?}");
            }
            // second-order convergence: halving h divides the error by about 3-4
            assert!(
                errs[0] / errs[1] > 2.5 && errs[1] / errs[2] > 2.5,
                "{errs:?}"
            );
        }
    }

    #[test]
    fn strip_stretch_matches_green_lagrange_closed_form_and_ea() {
        let net_m = NetPlate::kevlar_default();
        let a11 = net_m.membrane_stiffness();
        let (l, w) = (4.0, 1.0);
        let force = |lambda: f64| -> f64 {
            let mesh = Mesh::rectangular_plate(l, w, 8, 2).unwrap();
            let mut net = NetSystem::new(mesh, Arc::new(net_m.clone()));
            for node in 0..net.mesh().node_count() {
                for off in [2, 5, 8] {
                    net.fix_dof(9 * node + off).unwrap();
                }
            }
            net.fix_node_set("edge_x0", NodeCoordinates::All).unwrap();
            net.fix_node_set("edge_x1", NodeCoordinates::All).unwrap();
            let dofs = net.constraints().dofs().to_vec();
            let x1 = net.mesh().node_set("edge_x1").unwrap().to_vec();
            for (k, &dof) in dofs.iter().enumerate() {
                let (node, off) = (dof / 9, dof % 9);
                let v = &mut net.constraints_mut().values_mut()[k];
                if off == 3 {
                    v.value = lambda; // r_x = (lambda, 0, 0)
                } else if off == 0 && x1.contains(&node) {
                    v.value = lambda * l;
                }
            }
            let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
            s.solve(0.0, 2).unwrap();
            let r = s.system().constraints().reactions();
            // total x force the support applies at the x = l edge (positions)
            dofs.iter()
                .zip(r)
                .filter(|(&d, _)| d % 9 == 0 && x1.contains(&(d / 9)))
                .map(|(_, f)| *f)
                .sum()
        };
        for lambda in [1.001, 1.01] {
            let eps = 0.5 * (lambda * lambda - 1.0);
            let (n, _) = net_m.membrane(&[eps, 0.0, 0.0]);
            let exact = w * lambda * n[0];
            let f = force(lambda);
            assert!((f - exact).abs() < 1e-6 * exact, "F {f} vs {exact}");
            let linear = a11 * w * (lambda - 1.0);
            // the smoothed switch lowers N by A11 delta / 2: 5 % at 0.1 % strain, 0.5 % at 1 %
            if lambda > 1.005 {
                assert!(
                    (f - linear).abs() < 0.02 * linear,
                    "F {f} vs EA eps {linear}"
                );
            }
        }
        // compression: the threads carry (almost) nothing
        let ft = force(1.01);
        let fc = force(0.99);
        assert!(
            fc < 0.0 && fc.abs() < 1.1 * net_m.compression_fraction * ft,
            "compressive {fc} vs tensile {ft}"
        );
    }

    #[test]
    fn follower_pressure_uses_lu_and_matches_the_dead_load_at_small_deflection() {
        let solve = |direction: PressureDirection| {
            let (mut net, _) = square_plate(8, true);
            net.set_loads(Loads {
                pressure: Some(Pressure {
                    value: 100.0,
                    direction,
                }),
                ..Loads::default()
            })
            .unwrap();
            let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
            s.solve(0.0, 2).unwrap();
            let stats = s.stats();
            (s.system().node_position(4 + 9 * 4)[2], stats)
        };
        let (w_dead, st_dead) = solve(PressureDirection::Fixed([0.0, 0.0, 1.0]));
        let (w_follow, st_follow) = solve(PressureDirection::Follower);
        assert_eq!(st_dead.lu_factorizations, 0);
        assert!(st_follow.lu_factorizations > 0, "{st_follow:?}");
        // the normal tilts by the slope (~3e-4 rad): the two loads agree to ~1e-7
        assert!(
            (w_follow - w_dead).abs() < 1e-5 * w_dead.abs(),
            "{w_follow} vs {w_dead}"
        );
        // strains of the bent plate: curvature at a centre-side Gauss point
        let (mut net, _) = square_plate(8, true);
        net.set_loads(Loads {
            pressure: Some(Pressure {
                value: 100.0,
                direction: PressureDirection::Follower,
            }),
            ..Loads::default()
        })
        .unwrap();
        let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
        s.solve(0.0, 1).unwrap();
        let (_, kappa) = s.system().gauss_point_strains(27, 8).unwrap();
        assert!(
            kappa[0] < 0.0 && kappa[1] < 0.0,
            "a plate pushed up is curved down: {kappa:?}"
        );
        assert!(s.system().gauss_point_strains(64, 0).is_err());
    }

    #[test]
    fn bad_load_steps_and_singular_systems_are_errors() {
        let mesh = Mesh::rectangular_plate(1.0, 1.0, 2, 2).unwrap();
        let net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
        assert!(matches!(
            s.solve(0.0, 0),
            Err(AncfError::InvalidParameter {
                name: "load_steps",
                ..
            })
        ));
        // an unconstrained net under a point load has no static equilibrium
        s.system_mut()
            .set_loads(Loads {
                point_forces: vec![(0, [0.0, 0.0, 1.0])],
                ..Loads::default()
            })
            .unwrap();
        let before = s.system().q().to_vec();
        assert!(s.solve(0.0, 1).is_err());
        assert_eq!(s.system().q(), &before[..]);
    }
}

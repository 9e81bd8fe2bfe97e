//! The lowest natural frequency of a system linearised at its current configuration
//! (`K x = omega^2 M x` with prescribed DOFs held), by inverse iteration with the Rayleigh
//! quotient, on the system's own pattern and factorisation.

use super::error::AncfError;
use super::newton::NewtonCore;
use super::system::{ImplicitSystem, IterationCoefficients};

/// The lowest eigenpair: `omega` (rad/s) and the mode (mass-normalised, velocity space).
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// Circular frequency (rad/s).
    pub omega: f64,
    /// Mode shape, `xᵀ M x = 1`.
    pub shape: Vec<f64>,
}

/// Inverse iteration (`iterations` >= 1) for the lowest mode of `system` at time `time`.
/// An error if `K` is singular or not positive definite at the free DOFs.
pub fn lowest_mode<S: ImplicitSystem>(
    system: &mut S,
    time: f64,
    iterations: usize,
) -> Result<Mode, AncfError> {
    if iterations == 0 {
        return Err(AncfError::invalid("iterations", "must be >= 1"));
    }
    let n = system.dof_count();
    let mut core = NewtonCore::new(system)?;
    let zero = vec![0.0; n];
    let c = |mass: f64, stiffness: f64| IterationCoefficients {
        mass,
        damping: 0.0,
        stiffness,
    };
    core.evaluate(system, time, 0.0, &zero, &zero, Some(c(1.0, 0.0)))?;
    let mut mass_values = core.factor.parts_mut().1.to_vec();
    // zero the identity rows of the constrained DOFs in M
    let prescribed = core.prescribed.clone();
    core.evaluate(system, time, 0.0, &zero, &zero, Some(c(0.0, 1.0)))?;
    let pattern = core.factor.pattern().clone();
    let mut is_p = vec![false; n];
    for &d in &prescribed {
        is_p[d] = true;
    }
    let (cp, ri) = (pattern.col_ptr(), pattern.row_indices());
    for j in 0..n {
        for s in cp[j]..cp[j + 1] {
            if is_p[j] || is_p[ri[s]] {
                mass_values[s] = 0.0;
            }
        }
    }
    let mass_mul = |x: &[f64], y: &mut [f64]| {
        y.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..n {
            for s in cp[j]..cp[j + 1] {
                y[ri[s]] += mass_values[s] * x[j];
            }
        }
    };
    let mut x: Vec<f64> = (0..n)
        .map(|i| {
            if is_p[i] {
                0.0
            } else {
                1.0 + 0.1 * ((i as f64) * 0.7).sin()
            }
        })
        .collect();
    let mut y = vec![0.0; n];
    let mut omega2 = f64::NAN;
    for _ in 0..iterations {
        mass_mul(&x, &mut y);
        let xmx: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        let mut z = y.clone();
        core.factor.solve_in_place(&mut z)?;
        for &d in &prescribed {
            z[d] = 0.0;
        }
        let xmz: f64 = z.iter().zip(&y).map(|(a, b)| a * b).sum();
        omega2 = xmx / xmz;
        x = z;
        mass_mul(&x, &mut y);
        let norm = x.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(AncfError::NonFinite {
                what: "inverse iteration",
            });
        }
        x.iter_mut().for_each(|v| *v /= norm);
    }
    if !(omega2.is_finite() && omega2 > 0.0) {
        return Err(AncfError::invalid(
            "stiffness",
            format!("not positive definite at the free DOFs (omega^2 = {omega2})"),
        ));
    }
    Ok(Mode {
        omega: omega2.sqrt(),
        shape: x,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::material::{NetPlate, PlateMaterial};
    use crate::ancf::mesh::Mesh;
    use crate::ancf::net::NetSystem;
    use crate::ancf::newton::NewtonOptions;
    use crate::ancf::statics::tests::square_plate;
    use crate::ancf::statics::StaticSolver;
    use std::sync::Arc;

    #[test]
    fn simply_supported_plate_first_frequency() {
        // omega = 2 pi^2 sqrt(D / (rho h)) / a^2 (Kirchhoff, mode (1,1))
        let mut errs = Vec::new();
        for n in [4, 8] {
            let (mut net, d) = square_plate(n, false);
            let rho_h = net.material().areal_density();
            let exact = 2.0 * std::f64::consts::PI.powi(2) * (d / rho_h).sqrt();
            let mode = lowest_mode(&mut net, 0.0, 40).unwrap();
            errs.push((mode.omega - exact).abs() / exact);
        }
        eprintln!("SS plate omega_1 relative errors at 4x4, 8x8: {errs:?}");
        assert!(errs[1] < errs[0] && errs[1] < 0.01, "{errs:?}");
    }

    #[test]
    fn net_strip_longitudinal_wave_speed() {
        // A prestretched strip clamped at both ends, only x motions free: the lowest mode is the
        // first longitudinal one, omega = pi c / L with c^2 = (dP/dlambda) / rho_A,
        // dP/dlambda = N + lambda^2 dN/deps (first Piola-Kirchhoff, Green-Lagrange), which tends
        // to A11 / rho_A = E / (2 rho) as the prestretch vanishes.
        let m = NetPlate::kevlar_default();
        let (l, w, lambda) = (10.0, 1.0, 1.0005);
        let mesh = Mesh::rectangular_plate(l, w, 20, 1).unwrap();
        let mut net = NetSystem::new(mesh, Arc::new(m.clone()));
        for node in 0..net.mesh().node_count() {
            for off in [1, 2, 4, 5, 6, 7, 8] {
                net.fix_dof(9 * node + off).unwrap();
            }
        }
        for set in ["edge_x0", "edge_x1"] {
            for &node in net.mesh().node_set(set).unwrap().to_vec().iter() {
                net.fix_dof(9 * node).unwrap(); // position only: the end strain stays free
            }
        }
        // stretched state: r = (lambda x, y, 0), r_x = (lambda, 0, 0)
        let mut q = net.q().to_vec();
        for node in 0..net.mesh().node_count() {
            q[9 * node] *= lambda;
            q[9 * node + 3] = lambda;
        }
        net.set_configuration(&q).unwrap();
        let dofs = net.constraints().dofs().to_vec();
        for (k, &d) in dofs.iter().enumerate() {
            net.constraints_mut().values_mut()[k].value = q[d];
        }
        let mut s = StaticSolver::new(net, NewtonOptions::default()).unwrap();
        s.solve(0.0, 1).unwrap();
        let mut net = s.into_system();
        let mode = lowest_mode(&mut net, 0.0, 60).unwrap();
        let eps = 0.5 * (lambda * lambda - 1.0);
        let (n, c) = m.membrane(&[eps, 0.0, 0.0]);
        let dp = n[0] + lambda * lambda * c[0][0];
        let c_exact = (dp / m.areal_density()).sqrt();
        let c_fem = mode.omega * l / std::f64::consts::PI;
        let c_design = (NetPlate::KEVLAR_E / (2.0 * NetPlate::KEVLAR_DENSITY)).sqrt();
        eprintln!(
            "wave speed: FEM {c_fem}, prestressed closed form {c_exact}, sqrt(E/2rho) {c_design}"
        );
        assert!((c_fem - c_exact).abs() < 1e-6 * c_exact); // measured 2.5e-10
        assert!((c_fem - c_design).abs() < 2e-3 * c_design);
    }
}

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

//! Regularised Coulomb friction at a contact point.
//!
//! Coulomb's law `|F_t| ≤ μ F_n`, opposing the tangential slip velocity `v_t`, is made a
//! continuous function of `v_t` so the implicit integrator can differentiate it
//! (`docs/design/net-physics.md` §5):
//!
//! - [`Regularisation::Linear`]: `F_t = -μ F_n v_t / max(|v_t|, v_s)`: viscous below the slip
//!   threshold `v_s`, exact Coulomb above it;
//! - [`Regularisation::Tanh`]: `F_t = -μ F_n tanh(|v_t| / v_s) v_t / |v_t|`: smooth everywhere.
//!
//! Both converge to Coulomb as `v_s → 0`; neither can hold a body still on a slope (it creeps at
//! a speed of order `v_s`), the usual price of regularisation.

use super::ContactError;
use nalgebra::{Matrix3, Vector3};

/// Default friction coefficient `μ` (dimensionless).
pub const DEFAULT_FRICTION_COEFFICIENT: f64 = 0.25;
/// Default slip threshold `v_s` (m/s).
pub const DEFAULT_SLIP_SPEED: f64 = 1e-3;

/// How the stick-slip discontinuity of Coulomb's law is smoothed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Regularisation {
    /// `v_t / max(|v_t|, v_s)`: linear below `v_s`, exact Coulomb above.
    #[default]
    Linear,
    /// `tanh(|v_t| / v_s) v_t / |v_t|`.
    Tanh,
}

/// Friction parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Friction {
    /// Coulomb coefficient `μ` (dimensionless, ≥ 0).
    pub coefficient: f64,
    /// Slip threshold `v_s` (m/s, > 0).
    pub slip_speed: f64,
    /// Regularisation of the stick-slip switch.
    pub regularisation: Regularisation,
}

impl Default for Friction {
    fn default() -> Self {
        Self {
            coefficient: DEFAULT_FRICTION_COEFFICIENT,
            slip_speed: DEFAULT_SLIP_SPEED,
            regularisation: Regularisation::default(),
        }
    }
}

/// Friction force and its derivatives at one contact point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionForce {
    /// Tangential force `F_t` (N) on the body whose slip velocity is `v_t`.
    pub force: Vector3<f64>,
    /// `∂F_t/∂F_n` (dimensionless vector).
    pub d_normal_force: Vector3<f64>,
    /// `∂F_t/∂v_t` (N s/m).
    pub d_slip_velocity: Matrix3<f64>,
}

impl Friction {
    /// Checks the parameters; the error names the offending one and why.
    pub fn validate(&self) -> Result<(), ContactError> {
        if !(self.coefficient.is_finite() && self.coefficient >= 0.0) {
            return Err(ContactError::invalid(
                "contact.friction_coefficient",
                format!("must be finite and >= 0, got {}", self.coefficient),
            ));
        }
        if !(self.slip_speed.is_finite() && self.slip_speed > 0.0) {
            return Err(ContactError::invalid(
                "contact.slip_speed",
                format!("must be finite and > 0 m/s, got {}", self.slip_speed),
            ));
        }
        Ok(())
    }

    /// Friction force for normal force `F_n` (N) and tangential slip velocity `v_t` (m/s, the
    /// velocity of the body receiving the force relative to the other, in the tangent plane).
    pub fn force(&self, normal_force: f64, slip_velocity: &Vector3<f64>) -> FrictionForce {
        let (mu, vs) = (self.coefficient, self.slip_speed);
        let s = slip_velocity.norm();
        // g(v_t): the direction-and-magnitude factor, |g| ≤ 1, and its Jacobian.
        let (g, dg) = match self.regularisation {
            Regularisation::Linear => {
                if s <= vs {
                    (slip_velocity / vs, Matrix3::identity() / vs)
                } else {
                    let t = slip_velocity / s;
                    (t, (Matrix3::identity() - t * t.transpose()) / s)
                }
            }
            Regularisation::Tanh => {
                if s <= 1e-9 * vs {
                    (slip_velocity / vs, Matrix3::identity() / vs)
                } else {
                    let t = slip_velocity / s;
                    let th = (s / vs).tanh();
                    let sech2 = 1.0 - th * th;
                    (
                        t * th,
                        t * t.transpose() * (sech2 / vs)
                            + (Matrix3::identity() - t * t.transpose()) * (th / s),
                    )
                }
            }
        };
        FrictionForce {
            force: -mu * normal_force * g,
            d_normal_force: -mu * g,
            d_slip_velocity: -mu * normal_force * dg,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coulomb_magnitude_above_slip_threshold_and_opposes_slip() {
        for regularisation in [Regularisation::Linear, Regularisation::Tanh] {
            let fr = Friction {
                regularisation,
                ..Friction::default()
            };
            let v = Vector3::new(0.3, -0.4, 0.0); // 0.5 m/s = 500 v_s
            let f = fr.force(100.0, &v);
            assert!((f.force.norm() - 25.0).abs() < 1e-9, "{regularisation:?}");
            assert!((f.force.normalize() + v.normalize()).norm() < 1e-12);
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        for regularisation in [Regularisation::Linear, Regularisation::Tanh] {
            let fr = Friction {
                regularisation,
                ..Friction::default()
            };
            for v in [
                Vector3::new(2e-4, -3e-4, 1e-4),
                Vector3::new(0.02, 0.01, -0.03),
            ] {
                let fn0 = 40.0;
                let f = fr.force(fn0, &v);
                let h = 1e-9;
                for j in 0..3 {
                    let mut vp = v;
                    vp[j] += h;
                    let mut vm = v;
                    vm[j] -= h;
                    let col = (fr.force(fn0, &vp).force - fr.force(fn0, &vm).force) / (2.0 * h);
                    let err = (col - f.d_slip_velocity.column(j)).norm();
                    assert!(
                        err < 1e-5 * f.d_slip_velocity.norm(),
                        "{regularisation:?} {err}"
                    );
                }
                let dn = (fr.force(fn0 + 1e-3, &v).force - fr.force(fn0 - 1e-3, &v).force) / 2e-3;
                assert!((dn - f.d_normal_force).norm() < 1e-10);
            }
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = Friction {
            slip_speed: 0.0,
            ..Friction::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("contact.slip_speed"));
        let e = Friction {
            coefficient: -0.1,
            ..Friction::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("contact.friction_coefficient"));
    }
}

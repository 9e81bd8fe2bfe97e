//! The fast terminal sliding surface with singularity avoidance (`docs/design/control.md` §2; paper eqs. 20-27).
//!
//! S = omega_e + 2 phi⁻¹ h(q_v), h = k1 sig^a1(q_v) + k2 beta(q_v), with per element
//! beta_i = sig^a2(q_i) if |q_i| >= psi, else iota1 q_i + iota2 sig²(q_i),
//! iota1 = (2 - a2) psi^(a2-1), iota2 = (a2 - 1) psi^(a2-2): beta is C¹ at psi (the paper's
//! "sig^1.5" and exponent "a2 - 1.5" are extraction losses of this standard form).
//! On S = 0: q̇_v = ½ phi omega_e = -h(q_v), element-wise, which converges in fixed time.
//!
//! Its rate splits into the error acceleration plus a known kinematic part:
//! dS/dt = omegȧ_e + 2 (Ḃ h + phi⁻¹ diag(h') q̇_v), Ḃ = -phi⁻¹ (q̇_e0 I + [q̇_v×]) phi⁻¹.

use nalgebra::{Matrix3, Vector3};

use crate::error::AttitudeError;
use crate::sig::sig;

/// Parameters of the surface (paper Table 1 for k1, k2, a1, a2; psi is not given).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceParams {
    /// k1 > 0, gain of the sig^a1 term (1/s).
    pub k1: f64,
    /// k2 > 0, gain of the sig^a2 term (1/s).
    pub k2: f64,
    /// a1 > 1 (dimensionless).
    pub a1: f64,
    /// 0 < a2 < 1 (dimensionless).
    pub a2: f64,
    /// psi in (0, 1): below |q_i| < psi the a2 term is replaced by its C¹ quadratic.
    pub psi: f64,
    /// Guard on |q_e0| in phi⁻¹ (dimensionless, > 0).
    pub q0_guard: f64,
}

impl SurfaceParams {
    /// iota1 = (2 - a2) psi^(a2-1).
    pub fn iota1(&self) -> f64 {
        (2.0 - self.a2) * self.psi.powf(self.a2 - 1.0)
    }

    /// iota2 = (a2 - 1) psi^(a2-2) (negative, since a2 < 1).
    pub fn iota2(&self) -> f64 {
        (self.a2 - 1.0) * self.psi.powf(self.a2 - 2.0)
    }

    /// beta(x), the singularity-avoiding replacement of sig^a2(x).
    pub fn beta(&self, x: f64) -> f64 {
        if x.abs() >= self.psi {
            sig(x, self.a2)
        } else {
            self.iota1() * x + self.iota2() * sig(x, 2.0)
        }
    }

    /// beta'(x) = dbeta/dx (bounded: iota1 at 0).
    pub fn beta_prime(&self, x: f64) -> f64 {
        if x.abs() >= self.psi {
            self.a2 * x.abs().powf(self.a2 - 1.0)
        } else {
            self.iota1() + 2.0 * self.iota2() * x.abs()
        }
    }

    /// h(q_v) = k1 sig^a1(q_v) + k2 beta(q_v), element-wise (1/s).
    pub fn h(&self, q_v: &Vector3<f64>) -> Vector3<f64> {
        q_v.map(|x| self.k1 * sig(x, self.a1) + self.k2 * self.beta(x))
    }

    /// h'(q_v), the element-wise derivative of h (1/s).
    pub fn h_prime(&self, q_v: &Vector3<f64>) -> Vector3<f64> {
        q_v.map(|x| self.k1 * self.a1 * x.abs().powf(self.a1 - 1.0) + self.k2 * self.beta_prime(x))
    }

    /// The surface S = omega_e + 2 phi⁻¹ h(q_v) (rad/s).
    pub fn surface(&self, e: &AttitudeError) -> Vector3<f64> {
        e.omega_e + phi_inverse(e.q_e0, &e.q_v, self.q0_guard) * self.h(&e.q_v) * 2.0
    }

    /// The known kinematic part of dS/dt: 2 (Ḃ h + phi⁻¹ diag(h') q̇_v) (rad/s²), so that
    /// dS/dt = omegȧ_e + this.
    pub fn surface_rate_kinematic(&self, e: &AttitudeError) -> Vector3<f64> {
        let b = phi_inverse(e.q_e0, &e.q_v, self.q0_guard);
        let phi_dot = Matrix3::identity() * e.q_e0_dot + e.q_v_dot.cross_matrix();
        let b_dot = -(b * phi_dot * b);
        let hp = self.h_prime(&e.q_v);
        (b_dot * self.h(&e.q_v) + b * hp.component_mul(&e.q_v_dot)) * 2.0
    }
}

/// phi(q_e) = q_e0 I + [q_v×] (det phi = q_e0).
pub fn phi(q_e0: f64, q_v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * q_e0 + q_v.cross_matrix()
}

/// phi⁻¹ = q_e0 I - [q_v×] + q_v q_vᵀ / q_e0 in closed form (for a unit quaternion).
///
/// Guard: |q_e0| is raised to `guard` (keeping its sign, +1 for 0) so that phi⁻¹ stays bounded
/// near a 180 deg error, where the surface is singular; above the guard it is exact.
pub fn phi_inverse(q_e0: f64, q_v: &Vector3<f64>, guard: f64) -> Matrix3<f64> {
    let q0 = if q_e0.abs() >= guard {
        q_e0
    } else if q_e0 < 0.0 {
        -guard
    } else {
        guard
    };
    Matrix3::identity() * q0 - q_v.cross_matrix() + q_v * q_v.transpose() / q0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::AttitudeReference;
    use crate::quaternion::Quaternion;

    fn params() -> SurfaceParams {
        SurfaceParams {
            k1: 10.0,
            k2: 2.0,
            a1: 11.0 / 5.0,
            a2: 11.0 / 19.0,
            psi: 0.01,
            q0_guard: 1e-3,
        }
    }

    #[test]
    fn phi_inverse_matches_matrix_inverse() {
        for (axis, angle) in [
            (Vector3::new(1.0, 0.0, 0.0), 0.1),
            (Vector3::new(0.3, -0.8, 0.5), 2.0),
            (Vector3::new(-1.0, 2.0, 3.0), 3.0),
        ] {
            let q = Quaternion::from_axis_angle(&axis, angle);
            let direct = phi(q.w, &q.v).try_inverse().unwrap();
            let closed = phi_inverse(q.w, &q.v, 1e-9);
            let rel = (direct - closed).norm() / direct.norm();
            assert!(rel < 1e-13, "relative error {rel} at angle {angle}");
            assert!((phi(q.w, &q.v).determinant() - q.w).abs() < 1e-14);
        }
    }

    #[test]
    fn beta_is_c1_at_psi() {
        let p = params();
        let below = p.psi * (1.0 - 1e-12);
        let above = p.psi;
        let inner = p.iota1() * below + p.iota2() * below * below;
        assert!((inner - p.psi.powf(p.a2)).abs() < 1e-10);
        assert!((p.beta(below) - p.beta(above)).abs() < 1e-10);
        assert!((p.beta_prime(below) - p.beta_prime(above)).abs() < 1e-8 * p.beta_prime(above));
        assert!(p.iota2() < 0.0);
        // Closed forms at psi exactly.
        assert!((p.iota1() * p.psi + p.iota2() * p.psi * p.psi - p.psi.powf(p.a2)).abs() < 1e-14);
        assert!(
            (p.iota1() + 2.0 * p.iota2() * p.psi - p.a2 * p.psi.powf(p.a2 - 1.0)).abs() < 1e-12
        );
        // beta' against central differences on both sides and across.
        for x in [0.3 * p.psi, p.psi, 3.0 * p.psi, -0.5 * p.psi, 0.4] {
            let d = 1e-7 * p.psi;
            let fd = (p.beta(x + d) - p.beta(x - d)) / (2.0 * d);
            assert!(
                (fd - p.beta_prime(x)).abs() < 1e-5 * p.beta_prime(x).abs().max(1.0),
                "x = {x}"
            );
        }
    }

    /// Integrates a smooth attitude trajectory and compares the finite difference of S with
    /// omegȧ_e + surface_rate_kinematic, omegȧ_e itself taken from the known omegȧ.
    #[test]
    fn surface_rate_matches_finite_differences_along_a_trajectory() {
        let p = params();
        let reference = AttitudeReference {
            q_d: Quaternion::from_axis_angle(&Vector3::new(0.0, 0.0, 1.0), 0.2),
            omega_d: Vector3::new(0.02, 0.01, -0.03),
            omega_d_dot: Vector3::zeros(),
        };
        // omega(t) = omega0 + t alpha (body), q(t) from the kinematics, fine RK4.
        let omega0 = Vector3::new(0.05, -0.04, 0.03);
        let alpha = Vector3::new(0.01, 0.02, -0.015);
        let omega = |t: f64| omega0 + alpha * t;
        let mut q = Quaternion::from_axis_angle(&Vector3::new(1.0, 0.5, -0.2), 0.7);
        let dt = 1e-4;
        let mut t = 0.0;
        let mut max_err: f64 = 0.0;
        let mut samples = Vec::new();
        for _ in 0..2000 {
            samples.push((t, q));
            let k1 = q.derivative(&omega(t));
            let k2 = q.add(&k1.scale(0.5 * dt)).derivative(&omega(t + 0.5 * dt));
            let k3 = q.add(&k2.scale(0.5 * dt)).derivative(&omega(t + 0.5 * dt));
            let k4 = q.add(&k3.scale(dt)).derivative(&omega(t + dt));
            q = q.add(
                &k1.add(&k2.scale(2.0))
                    .add(&k3.scale(2.0))
                    .add(&k4)
                    .scale(dt / 6.0),
            );
            t += dt;
        }
        // q_d moves with constant omega_d: q_d(t) = q_d0 ⊗ exp(omega_d t / 2).
        let reference_at = |t: f64| AttitudeReference {
            q_d: reference.q_d.mul(&Quaternion::from_axis_angle(
                &reference.omega_d,
                reference.omega_d.norm() * t,
            )),
            ..reference
        };
        let surface_at = |i: usize| {
            let (ti, qi) = samples[i];
            p.surface(&AttitudeError::new(&qi, &omega(ti), &reference_at(ti), 1.0))
        };
        for i in (1..samples.len() - 1).step_by(97) {
            let (ti, qi) = samples[i];
            let r = reference_at(ti);
            let e = AttitudeError::new(&qi, &omega(ti), &r, 1.0);
            let fd = (surface_at(i + 1) - surface_at(i - 1)) / (2.0 * dt);
            // omegȧ_e = omegȧ - d/dt(C omega_d) = alpha + [omega_e×] C omega_d - C omegȧ_d.
            let omega_e_dot = alpha + e.reference_acceleration(&r);
            let analytic = omega_e_dot + p.surface_rate_kinematic(&e);
            max_err = max_err.max((fd - analytic).norm() / analytic.norm());
        }
        assert!(max_err < 1e-6, "relative mismatch {max_err}");
    }
}

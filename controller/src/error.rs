//! The attitude tracking error: error quaternion with sign hysteresis, C(q_e), omega_e, and the
//! error kinematics (`docs/design/control.md` §1; paper eqs. 20-21, 31-32).
//!
//! q_e = q_d* ⊗ q; C(q_e) = (q_e0² - q_vᵀq_v) I + 2 q_v q_vᵀ - 2 q_e0 [q_v×] maps desired-frame
//! vectors into the body frame; omega_e = omega - C omega_d; q̇_e0 = -½ q_vᵀ omega_e,
//! q̇_v = ½ phi omega_e with phi = q_e0 I + [q_v×].

use nalgebra::{Matrix3, Vector3};

use crate::quaternion::Quaternion;

/// The desired attitude motion, expressed in the desired frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeReference {
    /// Desired attitude q_d (unit quaternion, desired frame to inertial).
    pub q_d: Quaternion,
    /// Desired angular rate omega_d (rad/s, desired frame).
    pub omega_d: Vector3<f64>,
    /// Desired angular acceleration omegȧ_d (rad/s², desired frame).
    pub omega_d_dot: Vector3<f64>,
}

impl AttitudeReference {
    /// Hold the attitude `q_d` at rest.
    pub fn hold(q_d: Quaternion) -> Self {
        AttitudeReference {
            q_d,
            omega_d: Vector3::zeros(),
            omega_d_dot: Vector3::zeros(),
        }
    }
}

/// The sign convention of the error quaternion, with hysteresis.
///
/// q_e and -q_e are the same rotation; the controller keeps q_e0 >= 0 so that it turns the short
/// way. Flipping exactly at q_e0 = 0 (180 deg) would chatter between the two ways, so the sign is
/// only flipped once sigma * q_e0 < -delta (`docs/design/control.md` §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorSign {
    /// The current sign sigma in {+1, -1}.
    pub sigma: f64,
    /// Hysteresis half-width delta on q_e0 (dimensionless, in [0, 1)).
    pub delta: f64,
}

impl ErrorSign {
    /// Starts with sigma = +1.
    pub fn new(delta: f64) -> Self {
        ErrorSign { sigma: 1.0, delta }
    }

    /// The sign to use for a raw error quaternion scalar part `q_e0_raw`, without committing it.
    pub fn effective(&self, q_e0_raw: f64) -> f64 {
        if self.sigma * q_e0_raw < -self.delta {
            -self.sigma
        } else {
            self.sigma
        }
    }

    /// Commits the sign for `q_e0_raw` (called at communication points and events).
    pub fn update(&mut self, q_e0_raw: f64) {
        self.sigma = self.effective(q_e0_raw);
    }

    /// Initialises the sign to the short way for `q_e0_raw` (sign(0) = +1).
    pub fn initialise(&mut self, q_e0_raw: f64) {
        self.sigma = if q_e0_raw < 0.0 { -1.0 } else { 1.0 };
    }

    /// The event indicator sigma q_e0 + delta: it crosses zero downwards when the sign flips.
    pub fn indicator(&self, q_e0_raw: f64) -> f64 {
        self.sigma * q_e0_raw + self.delta
    }
}

/// The raw error quaternion q_d* ⊗ q (before the sign convention).
pub fn raw_error_quaternion(q: &Quaternion, q_d: &Quaternion) -> Quaternion {
    q_d.conj().mul(q)
}

/// The tracking error state at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeError {
    /// q_e0, scalar part of the signed error quaternion.
    pub q_e0: f64,
    /// q_v, vector part of the signed error quaternion.
    pub q_v: Vector3<f64>,
    /// C(q_e): desired frame to body frame.
    pub c: Matrix3<f64>,
    /// omega_e = omega - C omega_d (rad/s, body).
    pub omega_e: Vector3<f64>,
    /// C omega_d (rad/s, body).
    pub c_omega_d: Vector3<f64>,
    /// q̇_e0 = -½ q_vᵀ omega_e (1/s).
    pub q_e0_dot: f64,
    /// q̇_v = ½ phi omega_e (1/s).
    pub q_v_dot: Vector3<f64>,
}

impl AttitudeError {
    /// The error of the measured attitude `q` and body rate `omega` (rad/s) from `reference`,
    /// with the error quaternion multiplied by `sign` (+1 or -1, see [`ErrorSign`]).
    pub fn new(
        q: &Quaternion,
        omega: &Vector3<f64>,
        reference: &AttitudeReference,
        sign: f64,
    ) -> Self {
        let qe = raw_error_quaternion(q, &reference.q_d).scale(sign);
        let (q_e0, q_v) = (qe.w, qe.v);
        let c = Matrix3::identity() * (q_e0 * q_e0 - q_v.norm_squared())
            + q_v * q_v.transpose() * 2.0
            - q_v.cross_matrix() * (2.0 * q_e0);
        let c_omega_d = c * reference.omega_d;
        let omega_e = omega - c_omega_d;
        let phi = Matrix3::identity() * q_e0 + q_v.cross_matrix();
        AttitudeError {
            q_e0,
            q_v,
            c,
            omega_e,
            c_omega_d,
            q_e0_dot: -0.5 * q_v.dot(&omega_e),
            q_v_dot: phi * omega_e * 0.5,
        }
    }

    /// The reference-motion part of the error dynamics, in acceleration units (rad/s²):
    /// [omega_e×] C omega_d - C omegȧ_d, so that
    /// J omegȧ_e = -omega × J omega + u + M_c + d + J ([omega_e×] C omega_d - C omegȧ_d).
    pub fn reference_acceleration(&self, reference: &AttitudeReference) -> Vector3<f64> {
        self.omega_e.cross(&self.c_omega_d) - self.c * reference.omega_d_dot
    }

    /// Small-angle error per axis e_i = 2 sign(q_e0) q_e,i, in degrees (`docs/design/system.md` §9).
    pub fn small_angle_deg(&self) -> Vector3<f64> {
        let s: f64 = if self.q_e0 < 0.0 { -1.0 } else { 1.0 };
        self.q_v * (2.0 * s).to_degrees()
    }

    /// The error rotation angle 2 atan2(|q_v|, |q_e0|) in degrees, in [0, 180].
    pub fn angle_deg(&self) -> f64 {
        (2.0 * self.q_v.norm().atan2(self.q_e0.abs())).to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference() -> AttitudeReference {
        AttitudeReference {
            q_d: Quaternion::from_axis_angle(&Vector3::new(1.0, 2.0, -0.5), 0.4),
            omega_d: Vector3::new(0.01, -0.02, 0.03),
            omega_d_dot: Vector3::new(0.001, 0.0, -0.002),
        }
    }

    #[test]
    fn c_is_the_desired_to_body_rotation() {
        // C(q_e) = R(q)ᵀ R(q_d): a desired-frame vector seen in the body frame.
        let r = reference();
        let q = Quaternion::from_axis_angle(&Vector3::new(-0.3, 0.1, 1.0), 1.1);
        let e = AttitudeError::new(&q, &Vector3::zeros(), &r, 1.0);
        let expected = q.rotation_matrix().transpose() * r.q_d.rotation_matrix();
        assert!((e.c - expected).norm() < 1e-14);
        // The sign of q_e does not change C.
        let e2 = AttitudeError::new(&q, &Vector3::zeros(), &r, -1.0);
        assert!((e.c - e2.c).norm() < 1e-14);
    }

    #[test]
    fn error_kinematics_match_finite_differences() {
        // Propagate q with omega and q_d with omega_d; the finite difference of q_e must match
        // (q̇_e0, q̇_v) computed from omega_e.
        let r = reference();
        let omega = Vector3::new(0.2, -0.1, 0.05);
        let q = Quaternion::from_axis_angle(&Vector3::new(0.2, 1.0, 0.4), 0.9);
        let h = 1e-6;
        let step = |q: &Quaternion, w: &Vector3<f64>, dt: f64| {
            let angle = w.norm() * dt;
            q.mul(&Quaternion::from_axis_angle(w, angle))
        };
        let e0 = AttitudeError::new(&q, &omega, &r, 1.0);
        let qp = step(&q, &omega, h);
        let qm = step(&q, &omega, -h);
        let rp = AttitudeReference {
            q_d: step(&r.q_d, &r.omega_d, h),
            ..r
        };
        let rm = AttitudeReference {
            q_d: step(&r.q_d, &r.omega_d, -h),
            ..r
        };
        let ep = AttitudeError::new(&qp, &omega, &rp, 1.0);
        let em = AttitudeError::new(&qm, &omega, &rm, 1.0);
        let fd0 = (ep.q_e0 - em.q_e0) / (2.0 * h);
        let fdv = (ep.q_v - em.q_v) / (2.0 * h);
        assert!((fd0 - e0.q_e0_dot).abs() < 1e-9);
        assert!((fdv - e0.q_v_dot).norm() < 1e-9);
    }

    #[test]
    fn sign_hysteresis_flips_only_past_delta() {
        let mut s = ErrorSign::new(0.05);
        s.initialise(0.2);
        assert_eq!(s.sigma, 1.0);
        s.update(-0.04); // inside the band: keep
        assert_eq!(s.sigma, 1.0);
        s.update(-0.06); // past the band: flip
        assert_eq!(s.sigma, -1.0);
        s.update(0.04); // sigma q0 = -0.04 > -delta: keep
        assert_eq!(s.sigma, -1.0);
        assert!(s.indicator(0.06) < 0.0);
    }

    #[test]
    fn small_angle_error_of_a_small_rotation() {
        let q = Quaternion::from_axis_angle(&Vector3::x(), 0.5f64.to_radians());
        let e = AttitudeError::new(
            &q,
            &Vector3::zeros(),
            &AttitudeReference::hold(Quaternion::IDENTITY),
            1.0,
        );
        assert!(
            (e.small_angle_deg().x - 2.0 * (0.25f64.to_radians()).sin().to_degrees()).abs() < 1e-12
        );
        assert!((e.angle_deg() - 0.5).abs() < 1e-12);
    }
}

//! Hamilton quaternions, scalar first, `q = [q0, q1, q2, q3]`, rotating body-frame vectors into
//! the inertial frame: `v_I = q ⊗ v_B ⊗ q*` (`docs/design/system.md` §3).

use nalgebra::{Matrix3, Vector3};

use crate::control_error::ControlError;

/// A quaternion q = q0 + q_v (Hamilton convention, scalar part first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quaternion {
    /// Scalar part q0 (dimensionless).
    pub w: f64,
    /// Vector part q_v = [q1, q2, q3] (dimensionless).
    pub v: Vector3<f64>,
}

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        w: 1.0,
        v: Vector3::new(0.0, 0.0, 0.0),
    };

    /// From the components `[q0, q1, q2, q3]`.
    pub fn new(q0: f64, q1: f64, q2: f64, q3: f64) -> Self {
        Quaternion {
            w: q0,
            v: Vector3::new(q1, q2, q3),
        }
    }

    /// From a (not necessarily unit) rotation axis and an angle (rad).
    pub fn from_axis_angle(axis: &Vector3<f64>, angle: f64) -> Self {
        let n = axis.norm();
        let (s, c) = (0.5 * angle).sin_cos();
        Quaternion {
            w: c,
            v: axis * (s / n),
        }
    }

    /// The components `[q0, q1, q2, q3]`.
    pub fn to_array(&self) -> [f64; 4] {
        [self.w, self.v.x, self.v.y, self.v.z]
    }

    /// The conjugate q* = q0 - q_v (the inverse rotation for a unit quaternion).
    pub fn conj(&self) -> Self {
        Quaternion {
            w: self.w,
            v: -self.v,
        }
    }

    /// Euclidean norm |q|.
    pub fn norm(&self) -> f64 {
        (self.w * self.w + self.v.norm_squared()).sqrt()
    }

    /// Hamilton product p ⊗ q = (p0 q0 - p_v·q_v, p0 q_v + q0 p_v + p_v × q_v).
    pub fn mul(&self, q: &Quaternion) -> Quaternion {
        Quaternion {
            w: self.w * q.w - self.v.dot(&q.v),
            v: q.v * self.w + self.v * q.w + self.v.cross(&q.v),
        }
    }

    /// Scales by a real number.
    pub fn scale(&self, s: f64) -> Quaternion {
        Quaternion {
            w: self.w * s,
            v: self.v * s,
        }
    }

    /// Component-wise sum.
    pub fn add(&self, q: &Quaternion) -> Quaternion {
        Quaternion {
            w: self.w + q.w,
            v: self.v + q.v,
        }
    }

    /// Checks a measured attitude quaternion and returns it normalised.
    ///
    /// `name` names the input in the error. Components must be finite and the norm within
    /// `[1 - tol, 1 + tol]`; a quaternion farther from unit norm is rejected rather than
    /// silently renormalised, since it signals a wiring or integration fault upstream.
    pub fn checked_unit(&self, name: &'static str, tol: f64) -> Result<Quaternion, ControlError> {
        let n = self.norm();
        if !n.is_finite() {
            return Err(ControlError::NonFinite { name });
        }
        if (n - 1.0).abs() > tol {
            return Err(ControlError::NotUnitQuaternion { name, norm: n });
        }
        Ok(self.scale(1.0 / n))
    }

    /// The rotation matrix R(q) with v_I = R(q) v_B.
    pub fn rotation_matrix(&self) -> Matrix3<f64> {
        let q0 = self.w;
        let qv = self.v;
        Matrix3::identity() * (q0 * q0 - qv.norm_squared())
            + qv * qv.transpose() * 2.0
            + qv.cross_matrix() * (2.0 * q0)
    }

    /// Kinematics q̇ = ½ q ⊗ [0, omega] with omega the body rate (rad/s).
    pub fn derivative(&self, omega_body: &Vector3<f64>) -> Quaternion {
        self.mul(&Quaternion {
            w: 0.0,
            v: *omega_body,
        })
        .scale(0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_matrix_matches_sandwich_product() {
        let q = Quaternion::from_axis_angle(&Vector3::new(0.3, -1.0, 0.5), 2.1);
        let vb = Vector3::new(0.7, 0.2, -1.3);
        let sandwich = q.mul(&Quaternion { w: 0.0, v: vb }).mul(&q.conj());
        let vi = q.rotation_matrix() * vb;
        assert!(sandwich.w.abs() < 1e-15);
        assert!((sandwich.v - vi).norm() < 1e-14);
        // A quarter turn about z takes x to y.
        let qz = Quaternion::from_axis_angle(&Vector3::z(), std::f64::consts::FRAC_PI_2);
        assert!((qz.rotation_matrix() * Vector3::x() - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn checked_unit_rejects_bad_quaternions() {
        assert!(Quaternion::new(0.0, 0.0, 0.0, 0.0)
            .checked_unit("q", 0.1)
            .is_err());
        assert!(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0)
            .checked_unit("q", 0.1)
            .is_err());
        let q = Quaternion::new(1.01, 0.0, 0.0, 0.0)
            .checked_unit("q", 0.1)
            .unwrap();
        assert!((q.norm() - 1.0).abs() < 1e-15);
    }
}

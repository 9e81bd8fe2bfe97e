//! Proportional-derivative attitude control, the simplest baseline (`docs/design/control.md` §6):
//! u = -Kp q_v - Kd omega_e.

use nalgebra::Vector3;

use crate::error::AttitudeError;

/// PD gains per body axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdParams {
    /// Kp >= 0 per axis (N m per unit of q_v; about half the N m/rad of a small angle).
    pub kp: Vector3<f64>,
    /// Kd >= 0 per axis (N m s/rad).
    pub kd: Vector3<f64>,
}

/// The PD torque (N m, body).
pub fn pd_torque(e: &AttitudeError, p: &PdParams) -> Vector3<f64> {
    -(p.kp.component_mul(&e.q_v) + p.kd.component_mul(&e.omega_e))
}

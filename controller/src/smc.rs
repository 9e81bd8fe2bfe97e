//! Standard sliding mode control, the paper's baseline (`docs/design/control.md` §6).
//!
//! s = omega_e + lambda q_v, u = -G_s - J [k s + epsilon sat(s / Phi)],
//! G_s = -omega × J omega + J([omega_e×] C omega_d - C omegȧ_d) + (lambda/2) J phi omega_e,
//! so that J ds/dt = G_s + u + M_c + d (since q̇_v = ½ phi omega_e).

use nalgebra::{Matrix3, Vector3};

use crate::error::{AttitudeError, AttitudeReference};
use crate::sig::sat;
use crate::sliding_surface::phi;

/// Gains of the standard SMC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcParams {
    /// lambda > 0, surface slope (1/s): on s = 0, q̇_v ≈ -(lambda/2) q_v.
    pub lambda: f64,
    /// k > 0, linear reaching gain (1/s).
    pub k: f64,
    /// epsilon >= 0, switching gain (rad/s²).
    pub epsilon: f64,
    /// Phi > 0, boundary-layer width of sat(s / Phi) (rad/s).
    pub boundary_layer: f64,
}

/// The standard SMC torque (N m, body) and its surface s (rad/s).
pub fn smc_torque(
    j: &Matrix3<f64>,
    omega: &Vector3<f64>,
    e: &AttitudeError,
    reference: &AttitudeReference,
    p: &SmcParams,
) -> (Vector3<f64>, Vector3<f64>) {
    let s = e.omega_e + e.q_v * p.lambda;
    let g_s = -omega.cross(&(j * omega))
        + j * (e.reference_acceleration(reference)
            + phi(e.q_e0, &e.q_v) * e.omega_e * (0.5 * p.lambda));
    let switching = s.map(|si| p.epsilon * sat(si / p.boundary_layer));
    let u = -g_s - j * (s * p.k + switching);
    (u, s)
}

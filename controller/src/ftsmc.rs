//! Fast terminal sliding mode control law (`control.md`, "Control law"; paper eq. 50).
//!
//! u = -G - J y2 - K ⊙ M̂_c - J [k3 sig^a3(S) + k4 sig^a4(S) + k5 S], with
//! G = -omega × J omega + J([omega_e×] C omega_d - C omegȧ_d) + 2 J (Ḃ h + phi⁻¹ diag(h') q̇_v).
//! Then J dS/dt = M_c - K ⊙ M̂_c + d - J y2 - J [reaching law]: with the observer's y2 tracking
//! J⁻¹(M_c - K ⊙ M̂_c + d), S obeys the reaching law, which reaches S = 0 in fixed time.

use nalgebra::{Matrix3, Vector3};

use crate::error::{AttitudeError, AttitudeReference};
use crate::sig::sig3;
use crate::sliding_surface::SurfaceParams;

/// Units of the reaching-law gains k3, k4, k5.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReachingUnits {
    /// k3 sig^a3(S) + ... is an angular acceleration (rad/s²), multiplied by J (the form of
    /// `control.md`, and the default).
    Acceleration,
    /// k3 sig^a3(S) + ... is a torque (N m) directly (the paper's eq. 50 as printed).
    Torque,
}

/// The reaching law k3 sig^a3(S) + k4 sig^a4(S) + k5 S.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachingLaw {
    /// k3 > 0 (units per [`ReachingUnits`]: (rad/s²)/(rad/s)^a3 or N m/(rad/s)^a3).
    pub k3: f64,
    /// k4 > 0 (per [`ReachingUnits`], with a4).
    pub k4: f64,
    /// k5 > 0 (1/s in acceleration units, N m s in torque units).
    pub k5: f64,
    /// a3 > 1 (dimensionless).
    pub a3: f64,
    /// 0 < a4 < 1 (dimensionless).
    pub a4: f64,
    /// Whether the gains act in acceleration or torque units.
    pub units: ReachingUnits,
}

impl ReachingLaw {
    /// k3 sig^a3(S) + k4 sig^a4(S) + k5 S in the gains' own units.
    pub fn law(&self, s: &Vector3<f64>) -> Vector3<f64> {
        sig3(s, self.a3) * self.k3 + sig3(s, self.a4) * self.k4 + s * self.k5
    }

    /// The reaching-law torque (N m, body): J times the law, or the law itself in torque units.
    pub fn torque(&self, j: &Matrix3<f64>, s: &Vector3<f64>) -> Vector3<f64> {
        match self.units {
            ReachingUnits::Acceleration => j * self.law(s),
            ReachingUnits::Torque => self.law(s),
        }
    }
}

/// The known part G of J dS/dt (N m, body): J dS/dt = G + u + M_c + d.
pub fn known_dynamics_g(
    j: &Matrix3<f64>,
    omega: &Vector3<f64>,
    e: &AttitudeError,
    reference: &AttitudeReference,
    surface: &SurfaceParams,
) -> Vector3<f64> {
    -omega.cross(&(j * omega))
        + j * (e.reference_acceleration(reference) + surface.surface_rate_kinematic(e))
}

/// The FTSMC torque (N m, body) and the surface S (rad/s).
///
/// `y2` is the observer's residual estimate (rad/s², zero without observer), `feedforward` is
/// K ⊙ M̂_c (N m, zero without feedforward): the law subtracts both.
pub fn ftsmc_torque(
    j: &Matrix3<f64>,
    omega: &Vector3<f64>,
    e: &AttitudeError,
    reference: &AttitudeReference,
    surface: &SurfaceParams,
    reaching: &ReachingLaw,
    y2: &Vector3<f64>,
    feedforward: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let s = surface.surface(e);
    let g = known_dynamics_g(j, omega, e, reference, surface);
    let u = -g - j * y2 - feedforward - reaching.torque(j, &s);
    (u, s)
}

//! Fast terminal sliding mode control law (`docs/design/control.md` §3; paper eq. 50).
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
    /// `docs/design/control.md` §3, and the default).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ErrorSign;
    use crate::params::ControllerParams;
    use crate::quaternion::Quaternion;

    /// The fixed-time bound of the ideal closed loop (no disturbance, unbounded torque):
    /// reaching, per element of S: dS/dt = -(k3 sig^a3 + k4 sig^a4 + k5 S) reaches |S| = 1 by
    /// 1/(k3 (a3-1)) and 0 by a further ln(1 + k5/k4)/((1-a4) k5) (exact solution of the
    /// k4, k5 part with y = |S|^(1-a4)); sliding, per element of q_v: q̇ = -h(q) reaches psi by
    /// 1/(k1 (a1-1)) + 1/(k2 (1-a2)), then decays at least at the rate k2 psi^(a2-1) to tol.
    fn time_bound(s: &SurfaceParams, r: &ReachingLaw, tol: f64) -> f64 {
        1.0 / (r.k3 * (r.a3 - 1.0))
            + (1.0 + r.k5 / r.k4).ln() / ((1.0 - r.a4) * r.k5)
            + 1.0 / (s.k1 * (s.a1 - 1.0))
            + 1.0 / (s.k2 * (1.0 - s.a2))
            + (s.psi / tol).ln() / (s.k2 * s.psi.powf(s.a2 - 1.0))
    }

    /// Rigid body J omegȧ = -omega × J omega + u with the FTSMC law re-evaluated at every RK4
    /// stage (continuous-time law). Returns the first time the error stays below `tol` on every
    /// |q_e,i| and the final error.
    fn converge(angle_deg: f64, axis: Vector3<f64>, tol: f64, t_end: f64) -> (f64, f64) {
        let p = ControllerParams::default();
        let j = Matrix3::from_diagonal(&p.inertia);
        let j_inv = j.try_inverse().unwrap();
        let reference = AttitudeReference::hold(Quaternion::IDENTITY);
        let mut q = Quaternion::from_axis_angle(&axis, angle_deg.to_radians());
        let mut w = Vector3::zeros();
        let mut sign = ErrorSign::new(p.sign_hysteresis);
        sign.initialise(q.w);
        let h = 2e-5;
        let n = (t_end / h).round() as usize;
        let mut settled_since = None;
        let mut last = 0.0;
        for k in 0..n {
            sign.update(q.w);
            let f = |q: &Quaternion, w: &Vector3<f64>| {
                let qn = q.scale(1.0 / q.norm());
                let e = AttitudeError::new(&qn, w, &reference, sign.sigma);
                let (u, _) = ftsmc_torque(
                    &j,
                    w,
                    &e,
                    &reference,
                    &p.surface,
                    &p.reaching,
                    &Vector3::zeros(),
                    &Vector3::zeros(),
                );
                (q.derivative(w), j_inv * (u - w.cross(&(j * w))))
            };
            let (dq1, dw1) = f(&q, &w);
            let (dq2, dw2) = f(&q.add(&dq1.scale(0.5 * h)), &(w + dw1 * 0.5 * h));
            let (dq3, dw3) = f(&q.add(&dq2.scale(0.5 * h)), &(w + dw2 * 0.5 * h));
            let (dq4, dw4) = f(&q.add(&dq3.scale(h)), &(w + dw3 * h));
            q = q.add(
                &dq1.add(&dq2.scale(2.0))
                    .add(&dq3.scale(2.0))
                    .add(&dq4)
                    .scale(h / 6.0),
            );
            q = q.scale(1.0 / q.norm());
            w += (dw1 + dw2 * 2.0 + dw3 * 2.0 + dw4) * (h / 6.0);
            let err = q.v.abs().max();
            last = err;
            if err < tol {
                settled_since.get_or_insert((k + 1) as f64 * h);
            } else {
                settled_since = None;
            }
        }
        (settled_since.unwrap_or(f64::INFINITY), last)
    }

    #[test]
    fn fixed_time_convergence_from_30_and_150_degrees() {
        let p = ControllerParams::default();
        let tol = 1e-6;
        let bound = time_bound(&p.surface, &p.reaching, tol);
        assert!(bound < 6.0, "bound {bound}");
        for angle in [30.0, 150.0] {
            let (t_settle, last) = converge(angle, Vector3::new(1.0, -2.0, 0.7), tol, bound);
            println!(
                "from {angle} deg: |q_e,i| < {tol} from t = {t_settle:.3} s; bound {bound:.3} s"
            );
            assert!(
                t_settle <= bound,
                "from {angle} deg: settled at {t_settle} s, bound {bound} s"
            );
            assert!(last < tol);
        }
    }
}

//! A 6-DOF rigid body: the spacecraft and the target (`docs/design/system.md` §3).
//!
//! State: centre-of-mass position `r` and velocity `v` (m, m/s, inertial), attitude as a
//! Hamilton scalar-first unit quaternion `q = [q0, q1, q2, q3]` rotating body vectors into the
//! inertial frame (`v_I = q ⊗ v_B ⊗ q*`), and body rates `ω` (rad/s, body frame).
//!
//! Dynamics (Newton-Euler, about the centre of mass, full inertia tensor `J` in the body frame):
//!
//! ```text
//! m v̇ = F                        (inertial)
//! J ω̇ + ω × J ω = τ              (body frame; Euler's equations)
//! q̇ = ½ q ⊗ [0, ω]
//! ```
//!
//! The body is integrated in the same implicit generalized-alpha Newton system as the net with
//! **rotation-vector increments** (the Lie-group generalized-alpha of Arnold and Brüls 2007,
//! *Multibody Syst. Dyn.* 18, 185-202): over a step the attitude moves as
//! `q_{n+1} = q_n ⊗ exp(ψ)` with `ψ` a body-frame rotation vector treated like any other
//! displacement increment, and `ω` like any other velocity. [`exp_map`] is the exponential
//! map, [`tangent_operator`] its right Jacobian `T(ψ)` (`q ⊗ exp(ψ + δψ) ≈ q ⊗ exp(ψ) ⊗
//! exp(T(ψ) δψ)`), needed by Newton when `ψ` changes within a step.

use crate::ancf::system::IterationCoefficients;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use std::fmt;

/// Number of velocity-space DOFs of a rigid body: `[v (3, inertial), ω (3, body)]`; its
/// displacement over a step is `[Δr (3, inertial), ψ (3, body rotation vector)]`.
pub const RIGID_BODY_DOFS: usize = 6;

/// Why a rigid body could not be built.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBodyError {
    /// Name of the offending parameter.
    pub name: &'static str,
    /// What is wrong with it.
    pub reason: String,
}

impl fmt::Display for RigidBodyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.name, self.reason)
    }
}

impl std::error::Error for RigidBodyError {}

/// Mass properties of a rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    /// Mass `m` (kg).
    pub mass: f64,
    /// Inertia tensor `J` about the centre of mass, body frame (kg m²), symmetric positive definite.
    pub inertia: Matrix3<f64>,
    /// `J⁻¹` (1/(kg m²)).
    pub inverse_inertia: Matrix3<f64>,
}

/// Kinematic state of a rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBodyState {
    /// Centre-of-mass position `r` (m, inertial).
    pub position: Vector3<f64>,
    /// Centre-of-mass velocity `v` (m/s, inertial).
    pub velocity: Vector3<f64>,
    /// Attitude: body -> inertial, Hamilton, scalar first.
    pub orientation: UnitQuaternion<f64>,
    /// Body rates `ω` (rad/s, body frame).
    pub body_rates: Vector3<f64>,
}

impl RigidBodyState {
    /// A body at rest at `position` with identity attitude.
    pub fn at_rest(position: Vector3<f64>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            body_rates: Vector3::zeros(),
        }
    }

    /// The attitude as `[q0, q1, q2, q3]` (scalar first).
    pub fn quaternion_scalar_first(&self) -> [f64; 4] {
        let q = self.orientation.quaternion();
        [q.w, q.i, q.j, q.k]
    }

    /// Sets the attitude from `[q0, q1, q2, q3]` (scalar first), normalising it; an error if
    /// the quaternion is zero or not finite.
    pub fn set_quaternion_scalar_first(&mut self, q: [f64; 4]) -> Result<(), RigidBodyError> {
        let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
        let n = quat.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(RigidBodyError {
                name: "q",
                reason: format!("quaternion {q:?} has no direction (norm {n})"),
            });
        }
        self.orientation = UnitQuaternion::from_quaternion(quat);
        Ok(())
    }

    /// Angular velocity in the inertial frame, `ω_I = R ω` (rad/s).
    pub fn inertial_rates(&self) -> Vector3<f64> {
        self.orientation * self.body_rates
    }

    /// Velocity (m/s, inertial) of the material point of the body now at `point` (m, inertial):
    /// `v + ω_I × (p - r)`.
    pub fn point_velocity(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.velocity + self.inertial_rates().cross(&(point - self.position))
    }

    /// The state after a step: position `r + Δr`, attitude `q ⊗ exp(ψ)` (body increment),
    /// new velocity and body rates.
    pub fn advanced(
        &self,
        position_increment: &Vector3<f64>,
        rotation_increment: &Vector3<f64>,
        velocity: Vector3<f64>,
        body_rates: Vector3<f64>,
    ) -> Self {
        Self {
            position: self.position + position_increment,
            velocity,
            orientation: self.orientation * exp_map(rotation_increment),
            body_rates,
        }
    }
}

/// Exponential map of a rotation vector `ψ` (rad): the unit quaternion of the rotation by
/// `|ψ|` about `ψ/|ψ|`, `exp(ψ) = [cos(|ψ|/2), sin(|ψ|/2) ψ/|ψ|]`.
pub fn exp_map(psi: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*psi)
}

/// Right Jacobian of the exponential map (the tangent operator of Cardona and Géradin):
/// `T(ψ) = I - (1 - cos θ)/θ² ψ̃ + (θ - sin θ)/θ³ ψ̃²`, `θ = |ψ|`, so that
/// `exp(ψ + δψ) ≈ exp(ψ) ⊗ exp(T(ψ) δψ)`; series near `θ = 0`.
pub fn tangent_operator(psi: &Vector3<f64>) -> Matrix3<f64> {
    let th2 = psi.norm_squared();
    let th = th2.sqrt();
    let (a, b) = if th < 1e-4 {
        (0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0)
    } else {
        ((1.0 - th.cos()) / th2, (th - th.sin()) / (th2 * th))
    };
    let s = psi.cross_matrix();
    Matrix3::identity() - s * a + s * s * b
}

impl RigidBody {
    /// A body of `mass` (kg) and body-frame `inertia` about the centre of mass (kg m²); an
    /// error naming the parameter if the mass is not positive or the tensor not symmetric
    /// positive definite (or violates the triangle inequality of principal moments).
    pub fn new(mass: f64, inertia: Matrix3<f64>) -> Result<Self, RigidBodyError> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(RigidBodyError {
                name: "mass",
                reason: format!("must be finite and > 0 kg, got {mass}"),
            });
        }
        if !inertia.iter().all(|x| x.is_finite())
            || (inertia - inertia.transpose()).norm() > 1e-9 * inertia.norm()
        {
            return Err(RigidBodyError {
                name: "inertia",
                reason: "must be finite and symmetric".into(),
            });
        }
        let eig = inertia.symmetric_eigenvalues();
        let (lo, sum) = (eig.min(), eig.sum());
        if lo <= 0.0 {
            return Err(RigidBodyError {
                name: "inertia",
                reason: format!("must be positive definite, principal moments {eig:?} kg m²"),
            });
        }
        if (0..3).any(|i| eig[i] > sum - eig[i] + 1e-9 * sum) {
            return Err(RigidBodyError {
                name: "inertia",
                reason: format!("principal moments {eig:?} kg m² violate the triangle inequality"),
            });
        }
        let inverse_inertia = inertia.try_inverse().ok_or(RigidBodyError {
            name: "inertia",
            reason: "singular".into(),
        })?;
        Ok(Self {
            mass,
            inertia,
            inverse_inertia,
        })
    }

    /// A body with principal moments `[J1, J2, J3]` (kg m²) along its body axes.
    pub fn with_principal_inertia(mass: f64, principal: [f64; 3]) -> Result<Self, RigidBodyError> {
        Self::new(mass, Matrix3::from_diagonal(&Vector3::from(principal)))
    }

    /// Linear momentum `m v` (kg m/s, inertial).
    pub fn linear_momentum(&self, s: &RigidBodyState) -> Vector3<f64> {
        s.velocity * self.mass
    }

    /// Angular momentum about the inertial origin, `r × m v + R J ω` (kg m²/s, inertial).
    pub fn angular_momentum(&self, s: &RigidBodyState) -> Vector3<f64> {
        s.position.cross(&(s.velocity * self.mass)) + s.orientation * (self.inertia * s.body_rates)
    }

    /// Kinetic energy `½ m v·v + ½ ω·J ω` (J).
    pub fn kinetic_energy(&self, s: &RigidBodyState) -> f64 {
        0.5 * self.mass * s.velocity.norm_squared()
            + 0.5 * s.body_rates.dot(&(self.inertia * s.body_rates))
    }

    /// Gyroscopic torque `ω × J ω` (N m, body frame) and its Jacobian with respect to `ω`,
    /// `ω̃ J - (J ω)~` (N m s).
    pub fn gyroscopic(&self, body_rates: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        let jw = self.inertia * body_rates;
        (
            body_rates.cross(&jw),
            body_rates.cross_matrix() * self.inertia - jw.cross_matrix(),
        )
    }

    /// Residual rows of the Newton-Euler equations in the integrator's form
    /// `r = M a + g` (see [`crate::ancf::system`]):
    /// `r[0..3] = m v̇ - F`, `r[3..6] = J ω̇ + ω × J ω - τ`, for accelerations
    /// `acceleration = [v̇ (inertial), ω̇ (body)]`, an applied force `F` (N, inertial) and torque
    /// `τ` (N m, body frame) that do not depend on the state.
    pub fn residual(
        &self,
        state: &RigidBodyState,
        acceleration: &[f64],
        force_inertial: &Vector3<f64>,
        torque_body: &Vector3<f64>,
    ) -> [f64; RIGID_BODY_DOFS] {
        let a = Vector3::new(acceleration[0], acceleration[1], acceleration[2]);
        let wd = Vector3::new(acceleration[3], acceleration[4], acceleration[5]);
        let lin = a * self.mass - force_inertial;
        let rot = self.inertia * wd + self.gyroscopic(&state.body_rates).0 - torque_body;
        [lin.x, lin.y, lin.z, rot.x, rot.y, rot.z]
    }

    /// The body's own block of the iteration matrix `c_M M + c_C ∂g/∂v + c_K ∂g/∂d`, row-major
    /// 6 × 6: `c_M m I` and `c_M J + c_C (ω̃ J - (J ω)~)` (the gyroscopic term is the only
    /// velocity dependence; state-independent loads add no stiffness).
    pub fn iteration_block(
        &self,
        state: &RigidBodyState,
        coefficients: &IterationCoefficients,
    ) -> [[f64; RIGID_BODY_DOFS]; RIGID_BODY_DOFS] {
        let mut m = [[0.0; RIGID_BODY_DOFS]; RIGID_BODY_DOFS];
        let rot = self.inertia * coefficients.mass
            + self.gyroscopic(&state.body_rates).1 * coefficients.damping;
        for i in 0..3 {
            m[i][i] = coefficients.mass * self.mass;
            for j in 0..3 {
                m[3 + i][3 + j] = rot[(i, j)];
            }
        }
        m
    }

    /// Body-rate derivative from Euler's equations, `ω̇ = J⁻¹ (τ - ω × J ω)` (rad/s², body),
    /// for a body-frame torque `τ` (N m).
    pub fn angular_acceleration(
        &self,
        body_rates: &Vector3<f64>,
        torque_body: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.inverse_inertia * (torque_body - self.gyroscopic(body_rates).0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body() -> RigidBody {
        // The paper's spacecraft, with some products of inertia.
        let j = Matrix3::new(
            4282.0, 120.0, -80.0, 120.0, 12736.0, 60.0, -80.0, 60.0, 14498.0,
        );
        RigidBody::new(1210.0, j).unwrap()
    }

    #[test]
    fn quaternion_is_hamilton_scalar_first_body_to_inertial() {
        // 90° about z: the body x axis points along inertial y.
        let mut s = RigidBodyState::at_rest(Vector3::zeros());
        let h = std::f64::consts::FRAC_1_SQRT_2;
        s.set_quaternion_scalar_first([h, 0.0, 0.0, h]).unwrap();
        assert!((s.orientation * Vector3::x() - Vector3::y()).norm() < 1e-15);
        assert_eq!(s.quaternion_scalar_first()[0], h);
        // Composition q ⊗ exp(ψ) applies ψ in the body frame: exp about body x after the yaw
        // is a rotation about inertial y.
        let s2 = s.advanced(
            &Vector3::zeros(),
            &Vector3::new(0.3, 0.0, 0.0),
            Vector3::zeros(),
            Vector3::zeros(),
        );
        let expected =
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.3, 0.0)) * s.orientation;
        assert!(s2.orientation.angle_to(&expected) < 1e-14);
        assert!(s
            .set_quaternion_scalar_first([0.0; 4])
            .unwrap_err()
            .to_string()
            .contains("q:"));
    }

    #[test]
    fn tangent_operator_is_the_right_jacobian_of_exp() {
        for psi in [
            Vector3::new(0.4, -1.1, 0.7),
            Vector3::new(1e-6, 2e-6, -1e-6),
        ] {
            let t = tangent_operator(&psi);
            let q0 = exp_map(&psi);
            let h = 1e-7;
            for j in 0..3 {
                let mut d = Vector3::zeros();
                d[j] = h;
                // log(exp(ψ)⁻¹ exp(ψ + δ)) / h = T(ψ) e_j
                let rel = q0.inverse() * exp_map(&(psi + d));
                let col = rel.scaled_axis() / h;
                assert!(
                    (col - t.column(j)).norm() < 1e-6,
                    "{psi:?}: {col:?} vs {:?}",
                    t.column(j)
                );
            }
        }
    }

    #[test]
    fn gyroscopic_jacobian_matches_finite_differences() {
        let b = body();
        let w = Vector3::new(0.01, -0.03, 0.02);
        let (_, jac) = b.gyroscopic(&w);
        let h = 1e-7;
        for j in 0..3 {
            let mut d = Vector3::zeros();
            d[j] = h;
            let col = (b.gyroscopic(&(w + d)).0 - b.gyroscopic(&(w - d)).0) / (2.0 * h);
            assert!((col - jac.column(j)).norm() < 1e-8 * jac.norm());
        }
    }

    #[test]
    fn torque_free_tumbling_conserves_momentum_and_energy() {
        // RK4 on (q, ω) of an asymmetric body tumbling near its intermediate axis (unstable):
        // the inertial angular momentum and the energy are constants of Euler's equations.
        let b = body();
        let mut s = RigidBodyState::at_rest(Vector3::new(1.0, 2.0, -3.0));
        s.velocity = Vector3::new(0.1, 0.0, -0.2);
        s.body_rates = Vector3::new(1e-3, 0.2, 1e-3);
        let (l0, e0) = (b.angular_momentum(&s), b.kinetic_energy(&s));
        let h = 1e-3;
        let f = |q: &Quaternion<f64>, w: &Vector3<f64>| {
            (
                q * Quaternion::from_imag(*w) * 0.5,
                b.angular_acceleration(w, &Vector3::zeros()),
            )
        };
        let mut q = *s.orientation.quaternion();
        let mut w = s.body_rates;
        for _ in 0..60_000 {
            let (k1q, k1w) = f(&q, &w);
            let (k2q, k2w) = f(&(q + k1q * (0.5 * h)), &(w + k1w * (0.5 * h)));
            let (k3q, k3w) = f(&(q + k2q * (0.5 * h)), &(w + k2w * (0.5 * h)));
            let (k4q, k4w) = f(&(q + k3q * h), &(w + k3w * h));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
            w += (k1w + k2w * 2.0 + k3w * 2.0 + k4w) * (h / 6.0);
            q = q.normalize();
            s.position += s.velocity * h;
        }
        s.orientation = UnitQuaternion::from_quaternion(q);
        s.body_rates = w;
        // The tumble flipped the intermediate axis (Dzhanibekov): ω changed a lot...
        assert!((w - Vector3::new(1e-3, 0.2, 1e-3)).norm() > 0.05, "{w:?}");
        // ...while L (inertial) and E did not.
        let (l1, e1) = (b.angular_momentum(&s), b.kinetic_energy(&s));
        assert!((l1 - l0).norm() < 1e-9 * l0.norm(), "{l0:?} -> {l1:?}");
        assert!((e1 / e0 - 1.0).abs() < 1e-10);
    }

    #[test]
    fn bad_mass_properties_are_named() {
        assert_eq!(
            RigidBody::new(0.0, Matrix3::identity()).unwrap_err().name,
            "mass"
        );
        assert_eq!(
            RigidBody::with_principal_inertia(1.0, [1.0, 1.0, 3.0])
                .unwrap_err()
                .name,
            "inertia"
        );
        assert_eq!(
            RigidBody::with_principal_inertia(1.0, [1.0, -1.0, 1.0])
                .unwrap_err()
                .name,
            "inertia"
        );
        let sphere = RigidBody::with_principal_inertia(400.0, [1210.0; 3]).unwrap();
        assert!((sphere.inverse_inertia[(1, 1)] - 1.0 / 1210.0).abs() < 1e-18);
    }
}

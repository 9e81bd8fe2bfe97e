//! Rigid-body state of the spacecraft and the target inside the plant, and the θ-method update
//! of its pose: `r1 = r0 + h v_theta`, `q1 = q0 ⊗ exp(h w_theta)` with
//! `v_theta = (1 - theta) v0 + theta v1` (inertial) and `w_theta` likewise (body rates).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::capture::state_bytes::{StateReader, StateWriter};

/// Position (m, inertial), velocity (m/s, inertial), attitude (body to inertial, Hamilton) and
/// body rates (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Centre of mass r (m).
    pub r: Vector3<f64>,
    /// Velocity v (m/s).
    pub v: Vector3<f64>,
    /// Attitude q.
    pub q: UnitQuaternion<f64>,
    /// Body rates w (rad/s).
    pub w: Vector3<f64>,
}

impl BodyState {
    /// At rest at `r`, attitude identity.
    pub fn at(r: Vector3<f64>) -> Self {
        Self {
            r,
            v: Vector3::zeros(),
            q: UnitQuaternion::identity(),
            w: Vector3::zeros(),
        }
    }

    /// Velocity (m/s, inertial) of the material point now at `point` (m, inertial):
    /// `v + R (w × Rᵀ (p - r))` (the twin of `RigidBodyState::point_velocity`).
    pub fn point_velocity(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.v
            + self.q
                * self
                    .w
                    .cross(&self.q.inverse_transform_vector(&(point - self.r)))
    }

    /// The state after a θ-method step of `h` (s) ending with velocity `v1` and rates `w1`.
    pub fn advanced(&self, h: f64, theta: f64, v1: &Vector3<f64>, w1: &Vector3<f64>) -> Self {
        let vt = (1.0 - theta) * self.v + theta * v1;
        let wt = (1.0 - theta) * self.w + theta * w1;
        Self {
            r: self.r + h * vt,
            v: *v1,
            q: self.q * UnitQuaternion::from_scaled_axis(h * wt),
            w: *w1,
        }
    }

    /// Quaternion as [q0, q1, q2, q3] (scalar first).
    pub fn q_scalar_first(&self) -> [f64; 4] {
        let q = self.q.quaternion();
        [q.w, q.i, q.j, q.k]
    }

    /// Appends the state.
    pub fn write_state(&self, w: &mut StateWriter) {
        w.vec3(&self.r);
        w.vec3(&self.v);
        for x in self.q_scalar_first() {
            w.f64(x);
        }
        w.vec3(&self.w);
    }

    /// Reads a state written by [`Self::write_state`].
    pub fn read_state(r: &mut StateReader, what: &str) -> Result<Self, String> {
        let pos = r.vec3(what)?;
        let v = r.vec3(what)?;
        let q = [r.f64(what)?, r.f64(what)?, r.f64(what)?, r.f64(what)?];
        let w = r.vec3(what)?;
        let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
        if !(quat.norm() - 1.0).abs().lt(&1e-9) {
            return Err(format!("FMU state: {what} quaternion is not unit"));
        }
        Ok(Self {
            r: pos,
            v,
            q: UnitQuaternion::new_unchecked(quat),
            w,
        })
    }
}

/// Mass properties: mass (kg) and the diagonal body inertia (kg m^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Mass m (kg).
    pub mass: f64,
    /// Inertia J (kg m^2), body frame.
    pub inertia: Matrix3<f64>,
}

impl MassProperties {
    /// Kinetic energy ½ m v² + ½ wᵀ J w (J).
    pub fn kinetic_energy(&self, s: &BodyState) -> f64 {
        0.5 * self.mass * s.v.norm_squared() + 0.5 * s.w.dot(&(self.inertia * s.w))
    }
}

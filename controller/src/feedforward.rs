//! Collision feedforward (paper section 3, "a moment control signal KM"; `docs/design/control.md` §4).
//!
//! The plant's model-based estimate M̂_c of the torque the collision applies to the spacecraft
//! (`contact.torque_est`, body frame, about the centre of mass) enters as a proportional link
//! K ⊙ M̂_c; the control law cancels it with the sign -K ⊙ M̂_c, and the observer takes it as a
//! known input (so that it estimates only the residual).

use nalgebra::Vector3;

/// K ⊙ M̂_c (N m, body): the collision torque the feedforward expects.
pub fn expected_collision_torque(k: &Vector3<f64>, torque_estimate: &Vector3<f64>) -> Vector3<f64> {
    k.component_mul(torque_estimate)
}

//! The PD loop the escape test, the escape bench and the `escape_probe` example drive the plant
//! with (included by `#[path]` from each): position towards the tow reference along y, attitude
//! towards identity, both at natural frequency 0.5 rad/s and damping ratio 0.9.

use nalgebra::Vector3;
use netpocket::plant::Plant;

/// Input force (N, inertial) and torque (N m, body) for the plant's current state:
/// `F = m (a_ref - wn^2 (r - r_ref) - 2 zeta wn (v - v_ref))` with `m` the spacecraft plus the
/// target, `tau = -J (2 wn^2 q_v + 2 zeta wn w)` (`q_v` the quaternion's vector part, sign of
/// the shorter rotation).
pub fn pd(plant: &Plant) -> (Vector3<f64>, Vector3<f64>) {
    let s = plant.state();
    let p = &plant.params;
    let m = p.spacecraft.mass + p.target.mass;
    let (wn, zeta) = (0.5, 0.9);
    let tow = p.sequence.tow_reference(s.t);
    let r_ref = Vector3::new(0.0, tow.value, 0.0);
    let v_ref = Vector3::new(0.0, tow.rate, 0.0);
    let a_ref = Vector3::new(0.0, tow.accel, 0.0);
    let force = m * (a_ref - wn * wn * (s.sc.r - r_ref) - 2.0 * zeta * wn * (s.sc.v - v_ref));
    let q = s.sc.q.quaternion();
    let qv = q.vector() * q.w.signum();
    let j = Vector3::from(p.spacecraft.inertia);
    let torque = -j.component_mul(&(wn * wn * 2.0 * qv + 2.0 * zeta * wn * s.sc.w));
    (force, torque)
}

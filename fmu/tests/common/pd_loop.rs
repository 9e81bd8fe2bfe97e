//! The PD loop the escape test, the escape bench and the `capture_trace` example drive the plant
//! with (included by `#[path]` from each): position towards the AttitudeController's default
//! tow reference (its guidance module's source, included so that both follow one profile; the
//! two FMU crates cannot be linked together, both export the FMI functions), attitude towards
//! identity, both at natural frequency 0.5 rad/s and damping ratio 0.9.

use nalgebra::Vector3;
use netpocket::plant::Plant;

#[allow(dead_code)]
#[path = "../../../controller/src/guidance.rs"]
pub mod guidance;

/// The AttitudeController's default tow (10 s start, 1 m by 20 s, 2 s ramp, along +y).
pub fn default_tow() -> guidance::TowProfile {
    guidance::TowProfile::default()
}

/// Input force (N, inertial) and torque (N m, body) for the plant's current state:
/// `F = m (a_ref - wn^2 (r - r_ref) - 2 zeta wn (v - v_ref))` with `m` the spacecraft plus the
/// target, `tau = -J (2 wn^2 q_v + 2 zeta wn w)` (`q_v` the quaternion's vector part, sign of
/// the shorter rotation).
pub fn pd(plant: &Plant) -> (Vector3<f64>, Vector3<f64>) {
    let s = plant.state();
    let p = &plant.params;
    let m = p.spacecraft.mass + p.target.mass;
    let (wn, zeta) = (0.5, 0.9);
    let tow = default_tow().reference(s.t);
    let (r_ref, v_ref, a_ref) = (tow.r, tow.v, tow.a);
    let force = m * (a_ref - wn * wn * (s.sc.r - r_ref) - 2.0 * zeta * wn * (s.sc.v - v_ref));
    let q = s.sc.q.quaternion();
    let qv = q.vector() * q.w.signum();
    let j = Vector3::from(p.spacecraft.inertia);
    let torque = -j.component_mul(&(wn * wn * 2.0 * qv + 2.0 * zeta * wn * s.sc.w));
    (force, torque)
}

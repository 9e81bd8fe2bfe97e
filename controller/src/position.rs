//! Position loop for the tow (`docs/design/control.md` §8): the paper gives no position law,
//! so a PD on r - r_ref with acceleration feedforward,
//! F = m [a_ref - kp (r - r_ref) - kd (v - v_ref)] (N, inertial), limited per axis afterwards.

use nalgebra::Vector3;

use crate::guidance::PositionReference;

/// Position PD gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionParams {
    /// m, the mass the loop accelerates (kg): spacecraft plus captured target.
    pub mass: f64,
    /// kp >= 0 (1/s²): natural frequency squared.
    pub kp: f64,
    /// kd >= 0 (1/s): twice damping ratio times natural frequency.
    pub kd: f64,
}

/// The commanded force (N, inertial) before limits.
pub fn position_force(
    p: &PositionParams,
    r: &Vector3<f64>,
    v: &Vector3<f64>,
    reference: &PositionReference,
) -> Vector3<f64> {
    (reference.a - (r - reference.r) * p.kp - (v - reference.v) * p.kd) * p.mass
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_loop_is_the_designed_second_order_system() {
        // m x'' = F with F from the loop: x'' + kd x' + kp x = 0 about a fixed reference;
        // with kp = 1, kd = 2 (critical), x(t) = (1 + t) e^(-t) from x(0) = 1, x'(0) = 0.
        let p = PositionParams {
            mass: 1610.0,
            kp: 1.0,
            kd: 2.0,
        };
        let reference = PositionReference {
            r: Vector3::zeros(),
            v: Vector3::zeros(),
            a: Vector3::zeros(),
        };
        let (mut x, mut v) = (Vector3::new(1.0, 0.0, 0.0), Vector3::zeros());
        let h = 1e-3;
        for _ in 0..3000 {
            let acc =
                |x: &Vector3<f64>, v: &Vector3<f64>| position_force(&p, x, v, &reference) / p.mass;
            let (a1, v1) = (acc(&x, &v), v);
            let (a2, v2) = (
                acc(&(x + v1 * 0.5 * h), &(v + a1 * 0.5 * h)),
                v + a1 * 0.5 * h,
            );
            let (a3, v3) = (
                acc(&(x + v2 * 0.5 * h), &(v + a2 * 0.5 * h)),
                v + a2 * 0.5 * h,
            );
            let (a4, v4) = (acc(&(x + v3 * h), &(v + a3 * h)), v + a3 * h);
            x += (v1 + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        }
        assert!((x.x - 4.0 * (-3.0f64).exp()).abs() < 1e-10);
    }
}

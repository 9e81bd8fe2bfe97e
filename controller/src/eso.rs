//! Fixed-time extended state observer with the time switch Gamma (`docs/design/control.md` §5; paper eqs.
//! 37-49).
//!
//! e = omega - y1,
//! ẏ1 = y2 + J⁻¹(-omega × J omega + u + K ⊙ M̂_c) + g1 sig^a(e),
//! ẏ2 = g2 sig^(2a-1)(e) [+ J⁻¹ eta sign(e) with the Table 1 gain set],
//! a = zeta (> 1) while t <= T (Gamma = 0), a = o1 (< 1) after (Gamma = 1).
//! y1 estimates omega (rad/s), y2 the residual acceleration
//! D = J⁻¹(M_c - K ⊙ M̂_c + d_flex + inertia error) (rad/s²); J y2 is `d_hat` (N m).
//! The feedforward K ⊙ M̂_c is a known input, otherwise y2 would estimate the whole collision
//! torque and the law would cancel it twice.
//!
//! Gains g1, g2: with the default gain set they are l1, l2 in both phases; with a = 1 the error
//! dynamics are linear with characteristic polynomial s² + l1 s + l2, so l1 = 2 w_o, l2 = w_o²
//! put a double pole at the observer bandwidth w_o (rad/s), and a step in D is recovered to
//! (1 + w_o t) e^(-w_o t) of its size by time t (0.05 % at t = 10 / w_o). The paper's Table 1
//! set maps gamma1 (not given; l1 used), gamma2 to t <= T and beta1, beta2 to t > T, plus eta;
//! see `controller/docs/controller.md` for why that mapping is a reading, not a fact.

use nalgebra::{Matrix3, Vector3};

use crate::sig::{sig3, sign0};

/// Which gains the observer uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EsoGainSet {
    /// l1, l2 in both phases (bandwidth design; the default).
    Bandwidth,
    /// Table 1's reading: (l1, gamma2) for t <= T, (beta1, beta2) after, plus eta sign(e).
    Table1,
}

/// Observer parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsoParams {
    /// l1 > 0, gain of the y1 correction (1/s · (rad/s)^(1-a)).
    pub l1: f64,
    /// l2 > 0, gain of the y2 correction (1/s² · (rad/s)^(2-2a)).
    pub l2: f64,
    /// zeta > 1: exponent a for t <= T (Table 1: 1.01).
    pub zeta: f64,
    /// o1 in (0.5, 1): exponent a for t > T (Table 1: 0.99).
    pub o1: f64,
    /// T, the time switch (s, simulation time).
    pub switch_time: f64,
    /// Gain set.
    pub gain_set: EsoGainSet,
    /// Table 1 beta1 (1/s), the y1 gain after T in the Table 1 set.
    pub beta1: f64,
    /// Table 1 beta2 (1/s²), the y2 gain after T in the Table 1 set.
    pub beta2: f64,
    /// Table 1 gamma2 (1/s²), the y2 gain up to T in the Table 1 set.
    pub gamma2: f64,
    /// Table 1 eta (N m/s), the switching gain of the y2 equation in the Table 1 set.
    pub eta: f64,
}

impl EsoParams {
    /// The exponent a at time t (the time switch Gamma).
    pub fn exponent(&self, t: f64) -> f64 {
        if t <= self.switch_time {
            self.zeta
        } else {
            self.o1
        }
    }

    /// (g1, g2, eta) at time t.
    pub fn gains(&self, t: f64) -> (f64, f64, f64) {
        match self.gain_set {
            EsoGainSet::Bandwidth => (self.l1, self.l2, 0.0),
            EsoGainSet::Table1 if t <= self.switch_time => (self.l1, self.gamma2, self.eta),
            EsoGainSet::Table1 => (self.beta1, self.beta2, self.eta),
        }
    }
}

/// Observer state: y1 (rad/s, body) estimates omega, y2 (rad/s², body) the residual.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsoState {
    /// y1 (rad/s).
    pub y1: Vector3<f64>,
    /// y2 (rad/s²).
    pub y2: Vector3<f64>,
}

impl EsoState {
    /// Starts at the measured rate with no disturbance estimate.
    pub fn at_rest(omega: &Vector3<f64>) -> Self {
        EsoState {
            y1: *omega,
            y2: Vector3::zeros(),
        }
    }

    /// The six states as [y1, y2].
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.y1.x, self.y1.y, self.y1.z, self.y2.x, self.y2.y, self.y2.z,
        ]
    }

    /// From six states [y1, y2].
    pub fn from_slice(x: &[f64]) -> Self {
        EsoState {
            y1: Vector3::new(x[0], x[1], x[2]),
            y2: Vector3::new(x[3], x[4], x[5]),
        }
    }

    /// self + h k (for the Runge-Kutta stages).
    pub fn axpy(&self, h: f64, k: &EsoState) -> Self {
        EsoState {
            y1: self.y1 + k.y1 * h,
            y2: self.y2 + k.y2 * h,
        }
    }
}

/// The observer's right-hand side at time t.
///
/// `known_torque` is u + K ⊙ M̂_c (N m, body): the applied control torque plus the collision
/// torque the feedforward expects.
pub fn eso_derivative(
    p: &EsoParams,
    t: f64,
    x: &EsoState,
    omega: &Vector3<f64>,
    j: &Matrix3<f64>,
    j_inv: &Matrix3<f64>,
    known_torque: &Vector3<f64>,
) -> EsoState {
    let a = p.exponent(t);
    let (g1, g2, eta) = p.gains(t);
    let e = omega - x.y1;
    let model = j_inv * (-omega.cross(&(j * omega)) + known_torque);
    let mut y2_dot = sig3(&e, 2.0 * a - 1.0) * g2;
    if eta != 0.0 {
        y2_dot += j_inv * e.map(sign0) * eta;
    }
    EsoState {
        y1: x.y2 + model + sig3(&e, a) * g1,
        y2: y2_dot,
    }
}

/// One classical RK4 step of the observer over h with omega and known_torque held.
pub fn eso_rk4_step(
    p: &EsoParams,
    t: f64,
    h: f64,
    x: &EsoState,
    omega: &Vector3<f64>,
    j: &Matrix3<f64>,
    j_inv: &Matrix3<f64>,
    known_torque: &Vector3<f64>,
) -> EsoState {
    let f = |tt: f64, xx: &EsoState| eso_derivative(p, tt, xx, omega, j, j_inv, known_torque);
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &x.axpy(0.5 * h, &k1));
    let k3 = f(t + 0.5 * h, &x.axpy(0.5 * h, &k2));
    let k4 = f(t + h, &x.axpy(h, &k3));
    EsoState {
        y1: x.y1 + (k1.y1 + k2.y1 * 2.0 + k3.y1 * 2.0 + k4.y1) * (h / 6.0),
        y2: x.y2 + (k1.y2 + k2.y2 * 2.0 + k3.y2 * 2.0 + k4.y2) * (h / 6.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> EsoParams {
        EsoParams {
            l1: 40.0,
            l2: 400.0,
            zeta: 1.01,
            o1: 0.99,
            switch_time: 0.2,
            gain_set: EsoGainSet::Bandwidth,
            beta1: 4.0,
            beta2: 2.0,
            gamma2: 7.5,
            eta: 15.0,
        }
    }

    /// Rigid body under a known torque u(t) and an unknown disturbance d(t), the observer fed
    /// with the true rate; both integrated together with RK4 at 1 ms. Returns the worst
    /// |J y2 - d| / scale over [t_check, t_end].
    fn run(d: impl Fn(f64) -> Vector3<f64>, t_check: f64, t_end: f64, scale: f64) -> f64 {
        let p = params();
        let j = Matrix3::from_diagonal(&Vector3::new(4282.0, 12736.0, 14498.0));
        let j_inv = j.try_inverse().unwrap();
        let u = |t: f64| Vector3::new(5.0 * (0.7 * t).sin(), -3.0, 2.0 * (1.3 * t).cos());
        let body = |t: f64, w: &Vector3<f64>| j_inv * (-w.cross(&(j * w)) + u(t) + d(t));
        let mut w = Vector3::new(0.01, -0.02, 0.015);
        let mut x = EsoState::at_rest(&w);
        let h = 1e-3;
        let n = (t_end / h).round() as usize;
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let t = i as f64 * h;
            // Coupled RK4 on (omega, y1, y2).
            let fx = |tt: f64, ww: &Vector3<f64>, xx: &EsoState| {
                eso_derivative(&p, tt, xx, ww, &j, &j_inv, &u(tt))
            };
            let (kw1, kx1) = (body(t, &w), fx(t, &w, &x));
            let (w2, x2) = (w + kw1 * (0.5 * h), x.axpy(0.5 * h, &kx1));
            let (kw2, kx2) = (body(t + 0.5 * h, &w2), fx(t + 0.5 * h, &w2, &x2));
            let (w3, x3) = (w + kw2 * (0.5 * h), x.axpy(0.5 * h, &kx2));
            let (kw3, kx3) = (body(t + 0.5 * h, &w3), fx(t + 0.5 * h, &w3, &x3));
            let (w4, x4) = (w + kw3 * h, x.axpy(h, &kx3));
            let (kw4, kx4) = (body(t + h, &w4), fx(t + h, &w4, &x4));
            w += (kw1 + kw2 * 2.0 + kw3 * 2.0 + kw4) * (h / 6.0);
            x.y1 += (kx1.y1 + kx2.y1 * 2.0 + kx3.y1 * 2.0 + kx4.y1) * (h / 6.0);
            x.y2 += (kx1.y2 + kx2.y2 * 2.0 + kx3.y2 * 2.0 + kx4.y2) * (h / 6.0);
            let tn = t + h;
            if tn >= t_check {
                worst = worst.max(((j * x.y2 - d(tn)).abs() / scale).max());
            }
        }
        worst
    }

    #[test]
    fn recovers_a_constant_disturbance_within_ten_over_bandwidth() {
        // w_o = 20 rad/s: in the linear limit the error is (1 + w_o t) e^(-w_o t) of the step,
        // 5e-4 at the stated time 10 / w_o = 0.5 s and 4e-8 at 1 s (the exponents 1.01 / 0.99
        // make the small-error gains slightly higher, so the bounds hold with margin).
        let d = Vector3::new(30.0, -20.0, 10.0);
        let e05 = run(|_| d, 0.5, 1.0, 30.0);
        println!("constant: worst relative error after 0.5 s {e05:.2e}");
        assert!(e05 < 5e-4);
        let e1 = run(|_| d, 1.0, 1.5, 30.0);
        println!("constant: worst relative error after 1 s {e1:.2e}");
        assert!(e1 < 1e-6);
    }

    #[test]
    fn tracks_a_slowly_varying_disturbance_with_the_linear_lag() {
        // d = A sin(W t): the linear observer's error E2 / D = s (s + l1) / (s² + l1 s + l2),
        // |E2| ≈ W l1 / l2 A for W << w_o: 0.05 A at W = 0.5 rad/s.
        let (a, w) = (20.0, 0.5);
        let d = move |t: f64| {
            Vector3::new(
                a * (w * t).sin(),
                -a * (w * t).cos(),
                0.5 * a * (w * t).sin(),
            )
        };
        let bound = w * 40.0 / 400.0;
        let err = run(d, 0.5, 6.0, a);
        println!("sinusoid: worst error {err:.4} vs linear lag {bound:.4}");
        assert!(err < 1.3 * bound, "error {err} vs linear bound {bound}");
        assert!(
            err > 0.5 * bound,
            "error {err} implausibly below the linear lag {bound}"
        );
    }

    #[test]
    fn time_switch_changes_exponent_and_table1_gains() {
        let p = EsoParams {
            gain_set: EsoGainSet::Table1,
            ..params()
        };
        assert_eq!(p.exponent(0.2), 1.01);
        assert_eq!(p.exponent(0.2 + 1e-12), 0.99);
        assert_eq!(p.gains(0.1), (40.0, 7.5, 15.0));
        assert_eq!(p.gains(1.0), (4.0, 2.0, 15.0));
    }
}

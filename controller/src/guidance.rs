//! Guidance: the tow reference, a sustained tow along `tow.direction`.
//!
//! A tow pulls the captured target with a steady load (the seed paper: in the dragging stage
//! "the collision force remains relatively constant" and "the target's centre of mass moves
//! with the spacecraft"), so the reference accelerates and keeps accelerating: from
//! `t_start` its acceleration rises from 0 to `a0` over `ramp` seconds along the smoothstep
//! `3 x² - 2 x³` (no jerk step at either end), then holds `a0`. `a0` is set so that the
//! reference has moved `distance` at `t_start + duration`. A rest-to-rest manoeuvre would end
//! with a deceleration that the net cannot transmit (it only pushes the target along +y), so
//! the target would coast ahead of the spacecraft into the pocket.
//!
//! Relative to the start, with `x = (t - t_start) / ramp` while `x < 1`:
//! `a = a0 (3 x² - 2 x³)`, `v = a0 ramp (x³ - x⁴ / 2)`, `r = a0 ramp² (x⁴ / 4 - x⁵ / 10)`;
//! after the ramp, with `d = t - t_start - ramp`: `a = a0`, `v = a0 (ramp / 2 + d)`,
//! `r = a0 (0.15 ramp² + ramp d / 2 + d² / 2)`.

use nalgebra::Vector3;

/// The tow profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TowProfile {
    /// t_start, the start of the tow (s).
    pub start_time: f64,
    /// The time after `start_time` at which the reference has moved `distance` (s, > 0).
    pub duration: f64,
    /// d, the distance moved by `start_time + duration` (m).
    pub distance: f64,
    /// Rise time of the acceleration from 0 to its held value (s, > 0).
    pub ramp: f64,
    /// n, the tow direction (inertial; normalised when used).
    pub direction: Vector3<f64>,
    /// r0, the reference position before the tow (m, inertial).
    pub origin: Vector3<f64>,
}

/// Reference position, velocity and acceleration (inertial).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionReference {
    /// r_ref (m).
    pub r: Vector3<f64>,
    /// v_ref (m/s).
    pub v: Vector3<f64>,
    /// a_ref (m/s²).
    pub a: Vector3<f64>,
}

/// Displacement, velocity and acceleration of the unit-acceleration profile (`a0` = 1) at
/// `tau` s after the start, for a rise time `ramp` (s).
pub fn unit_profile(tau: f64, ramp: f64) -> (f64, f64, f64) {
    if tau <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if tau < ramp {
        let x = tau / ramp;
        let (x2, x3) = (x * x, x * x * x);
        return (
            ramp * ramp * (x2 * x2 / 4.0 - x2 * x3 / 10.0),
            ramp * (x3 - x2 * x2 / 2.0),
            3.0 * x2 - 2.0 * x3,
        );
    }
    let d = tau - ramp;
    (
        0.15 * ramp * ramp + ramp * d / 2.0 + d * d / 2.0,
        ramp / 2.0 + d,
        1.0,
    )
}

impl Default for TowProfile {
    /// The scenarios' tow: from 10 s, 1 m along +y by 20 s, a 2 s ramp, from the origin.
    fn default() -> Self {
        Self {
            start_time: 10.0,
            duration: 10.0,
            distance: 1.0,
            ramp: 2.0,
            direction: Vector3::y(),
            origin: Vector3::zeros(),
        }
    }
}

impl TowProfile {
    /// The held acceleration a0 (m/s²) that moves the reference `distance` in `duration`.
    pub fn held_acceleration(&self) -> f64 {
        self.distance / unit_profile(self.duration, self.ramp).0
    }

    /// The reference at time t (s).
    pub fn reference(&self, t: f64) -> PositionReference {
        let n = self.direction.normalize();
        let a0 = self.held_acceleration();
        let (r, v, a) = unit_profile(t - self.start_time, self.ramp);
        PositionReference {
            r: self.origin + n * (a0 * r),
            v: n * (a0 * v),
            a: n * (a0 * a),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tow() -> TowProfile {
        TowProfile {
            start_time: 10.0,
            duration: 10.0,
            distance: 1.0,
            ramp: 2.0,
            direction: Vector3::y(),
            origin: Vector3::new(0.1, 0.0, -0.2),
        }
    }

    #[test]
    fn moves_the_distance_in_the_duration_then_keeps_accelerating() {
        let p = tow();
        assert_eq!(p.reference(0.0).r, p.origin);
        assert_eq!(p.reference(10.0).v, Vector3::zeros());
        assert!((p.reference(20.0).r - p.origin - Vector3::y()).norm() < 1e-15);
        // a0 = d / (0.15 R² + R (T - R) / 2 + (T - R)² / 2) = 1 / (0.6 + 8 + 32) m/s².
        let a0 = 1.0 / 40.6;
        assert!((p.held_acceleration() - a0).abs() < 1e-15);
        assert_eq!(p.reference(12.0).a.y, a0);
        assert_eq!(p.reference(25.0).a.y, a0);
        assert!(p.reference(25.0).v.y > p.reference(20.0).v.y);
        // Half-way up the ramp the acceleration is half of a0 (smoothstep at 1/2).
        assert!((p.reference(11.0).a.y - a0 / 2.0).abs() < 1e-15);
    }

    #[test]
    fn velocity_and_acceleration_are_derivatives() {
        let p = tow();
        for t in [10.5, 11.9, 12.3, 15.0, 19.1] {
            let h = 1e-5;
            let fd_v = (p.reference(t + h).r - p.reference(t - h).r) / (2.0 * h);
            let fd_a = (p.reference(t + h).v - p.reference(t - h).v) / (2.0 * h);
            assert!((fd_v - p.reference(t).v).norm() < 1e-9);
            assert!((fd_a - p.reference(t).a).norm() < 1e-9);
        }
    }
}

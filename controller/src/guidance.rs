//! Guidance: the tow reference profile of `system.md` ("Towing, 10 to 20 s: the spacecraft's
//! reference position moves +1.0 m along y with a quintic profile").
//!
//! r_ref(t) = r0 + d n s(tau), tau = (t - t_start) / duration clamped to [0, 1],
//! s(tau) = 10 tau³ - 15 tau⁴ + 6 tau⁵ (zero rate and acceleration at both ends), so the peak
//! acceleration is (10 / sqrt 3) d / duration² (0.0577 m/s² for 1 m in 10 s).

use nalgebra::Vector3;

/// The tow profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TowProfile {
    /// t_start, the start of the tow (s).
    pub start_time: f64,
    /// The tow duration (s, > 0).
    pub duration: f64,
    /// d, the tow distance (m).
    pub distance: f64,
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

/// The quintic s(tau) and its first two derivatives with respect to tau.
pub fn quintic(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    if tau <= 0.0 || tau >= 1.0 {
        return (t, 0.0, 0.0);
    }
    let (t2, t3) = (t * t, t * t * t);
    (
        t3 * (10.0 - 15.0 * t + 6.0 * t2),
        30.0 * t2 * (1.0 - t) * (1.0 - t),
        60.0 * t * (1.0 - 3.0 * t + 2.0 * t2),
    )
}

impl TowProfile {
    /// The reference at time t (s).
    pub fn reference(&self, t: f64) -> PositionReference {
        let n = self.direction.normalize();
        let tau = (t - self.start_time) / self.duration;
        let (s, ds, dds) = quintic(tau);
        PositionReference {
            r: self.origin + n * (self.distance * s),
            v: n * (self.distance * ds / self.duration),
            a: n * (self.distance * dds / (self.duration * self.duration)),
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
            direction: Vector3::y(),
            origin: Vector3::new(0.1, 0.0, -0.2),
        }
    }

    #[test]
    fn end_points_and_peak_acceleration() {
        let p = tow();
        assert_eq!(p.reference(0.0).r, p.origin);
        assert!((p.reference(20.0).r - p.origin - Vector3::y()).norm() < 1e-15);
        assert!((p.reference(25.0).r - p.origin - Vector3::y()).norm() < 1e-15);
        assert!((p.reference(15.0).r.y - 0.5).abs() < 1e-15);
        assert_eq!(p.reference(20.0).v, Vector3::zeros());
        // Peak acceleration at tau = 1/2 - sqrt(3)/6: (10 / sqrt 3) d / D².
        let tau = 0.5 - 3f64.sqrt() / 6.0;
        let peak = p.reference(10.0 + 10.0 * tau).a.y;
        assert!((peak - 10.0 / 3f64.sqrt() / 100.0).abs() < 1e-14);
    }

    #[test]
    fn velocity_and_acceleration_are_derivatives() {
        let p = tow();
        for t in [10.5, 12.3, 15.0, 19.1] {
            let h = 1e-5;
            let fd_v = (p.reference(t + h).r - p.reference(t - h).r) / (2.0 * h);
            let fd_a = (p.reference(t + h).v - p.reference(t - h).v) / (2.0 * h);
            assert!((fd_v - p.reference(t).v).norm() < 1e-9);
            assert!((fd_a - p.reference(t).a).norm() < 1e-9);
        }
    }
}

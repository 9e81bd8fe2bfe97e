//! The quintic smooth step: the motion profile of the rod closing and of the tow reference.
//!
//! `p(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`, `tau = (t - t0) / T` clamped to `[0, 1]`: it goes
//! from 0 to 1 with zero first and second derivative at both ends (the minimum-jerk
//! point-to-point profile).

/// Value, first and second time derivative of a scalar motion profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileSample {
    /// Value (the unit of the profiled quantity).
    pub value: f64,
    /// Rate (unit / s).
    pub rate: f64,
    /// Acceleration (unit / s^2).
    pub accel: f64,
}

/// A quintic transition of `amplitude` starting at `t_start` and lasting `duration` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuinticStep {
    /// Start time t0 (s).
    pub t_start: f64,
    /// Duration T (s), > 0.
    pub duration: f64,
    /// Total change of the profiled quantity (unit).
    pub amplitude: f64,
}

impl QuinticStep {
    /// Value, rate and acceleration at time `t` (s). Before `t_start` the value is 0, after
    /// `t_start + duration` it is `amplitude`; rate and acceleration are zero outside.
    pub fn sample(&self, t: f64) -> ProfileSample {
        let tt = self.duration;
        let tau = (t - self.t_start) / tt;
        if tau <= 0.0 {
            return ProfileSample {
                value: 0.0,
                rate: 0.0,
                accel: 0.0,
            };
        }
        if tau >= 1.0 {
            return ProfileSample {
                value: self.amplitude,
                rate: 0.0,
                accel: 0.0,
            };
        }
        let a = self.amplitude;
        let t2 = tau * tau;
        let t3 = t2 * tau;
        let value = a * t3 * (10.0 - 15.0 * tau + 6.0 * t2);
        let rate = a * 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / tt;
        let accel = a * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (tt * tt);
        ProfileSample { value, rate, accel }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEP: QuinticStep = QuinticStep {
        t_start: 2.0,
        duration: 10.0,
        amplitude: 0.7,
    };

    #[test]
    fn ends_at_rest_with_the_full_amplitude() {
        let s0 = STEP.sample(2.0);
        let s1 = STEP.sample(12.0);
        assert_eq!(s0.value, 0.0);
        assert!((s1.value - 0.7).abs() < 1e-15);
        for s in [s0, s1, STEP.sample(1.0), STEP.sample(13.0)] {
            assert!(s.rate.abs() < 1e-15 && s.accel.abs() < 1e-15);
        }
        // Just inside the interval the rate and acceleration tend to zero (tau^2 and tau).
        let near = STEP.sample(2.0 + 1e-6);
        assert!(near.rate.abs() < 1e-12 && near.accel.abs() < 1e-6);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-5;
        for &t in &[2.5, 4.0, 7.0, 9.9, 11.5] {
            let s = STEP.sample(t);
            let fd_rate = (STEP.sample(t + h).value - STEP.sample(t - h).value) / (2.0 * h);
            let fd_acc = (STEP.sample(t + h).rate - STEP.sample(t - h).rate) / (2.0 * h);
            assert!((fd_rate - s.rate).abs() < 1e-9, "rate at {t}");
            assert!((fd_acc - s.accel).abs() < 1e-8, "accel at {t}");
        }
    }

    #[test]
    fn peak_rate_is_fifteen_eighths_of_the_mean_rate() {
        // p'(1/2) = 30 / 16 = 1.875 (closed form).
        let s = STEP.sample(7.0);
        assert!((s.rate - 1.875 * 0.7 / 10.0).abs() < 1e-15);
        assert!((s.value - 0.35).abs() < 1e-15);
    }
}

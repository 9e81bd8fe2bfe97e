//! The capture sequence (system.md): phase 0, capture (the rods close the mouth, 0..t_close),
//! then phase 1, tow (from t_tow_start the spacecraft's reference moves along +y).

use super::params::ParamError;
use super::quintic::{ProfileSample, QuinticStep};

/// Phase of the capture sequence, as the FMU's Integer output `phase`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// 0: the mouth closes around the target.
    Capture = 0,
    /// 1: the spacecraft tows the target along +y.
    Tow = 1,
}

impl Phase {
    /// The Integer value of the FMU output `phase`.
    pub fn as_integer(self) -> i32 {
        self as i32
    }
}

/// Timing of the sequence and the tow reference.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceParams {
    /// Start of the tow phase t_tow_start (s), 10.0.
    pub t_tow_start: f64,
    /// Duration of the tow reference manoeuvre (s), 10.0.
    pub tow_duration: f64,
    /// Displacement of the spacecraft reference along +y during the tow (m), 1.0.
    pub tow_distance: f64,
}

impl Default for SequenceParams {
    fn default() -> Self {
        Self {
            t_tow_start: 10.0,
            tow_duration: 10.0,
            tow_distance: 1.0,
        }
    }
}

impl SequenceParams {
    /// Checks the timing; the error names the variable.
    pub fn validate(&self) -> Result<(), ParamError> {
        ParamError::non_negative("sequence.t_tow_start", self.t_tow_start)?;
        ParamError::positive("sequence.tow_duration", self.tow_duration)?;
        ParamError::finite("sequence.tow_distance", self.tow_distance)
    }

    /// Phase at time `t` (s): Tow from t_tow_start on.
    pub fn phase(&self, t: f64) -> Phase {
        if t >= self.t_tow_start {
            Phase::Tow
        } else {
            Phase::Capture
        }
    }

    /// The tow reference along +y: position (m), velocity (m/s), acceleration (m/s^2) of the
    /// spacecraft reference relative to its start; a quintic of tow_distance over tow_duration
    /// from t_tow_start (peak acceleration 5.77 d / T^2, 0.058 m/s^2 by default).
    pub fn tow_reference(&self, t: f64) -> ProfileSample {
        QuinticStep {
            t_start: self.t_tow_start,
            duration: self.tow_duration,
            amplitude: self.tow_distance,
        }
        .sample(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_switch_at_the_tow_start() {
        let s = SequenceParams::default();
        assert_eq!(s.phase(0.0), Phase::Capture);
        assert_eq!(s.phase(9.999), Phase::Capture);
        assert_eq!(s.phase(10.0).as_integer(), 1);
        assert_eq!(s.phase(20.0), Phase::Tow);
    }

    #[test]
    fn tow_reference_moves_one_metre_with_the_quintic_peak_acceleration() {
        let s = SequenceParams::default();
        assert_eq!(s.tow_reference(9.0).value, 0.0);
        assert!((s.tow_reference(20.0).value - 1.0).abs() < 1e-15);
        // Peak of 60 tau (1 - tau)(1 - 2 tau) at tau = (3 - sqrt 3) / 6: 10 sqrt(3) / 3 = 5.7735.
        let tau = (3.0 - 3f64.sqrt()) / 6.0;
        let peak = s.tow_reference(10.0 + 10.0 * tau).accel;
        assert!(
            (peak - 10.0 * 3f64.sqrt() / 3.0 / 100.0).abs() < 1e-12,
            "{peak}"
        );
        assert!(s.tow_reference(10.0 + 10.0 * (tau + 0.01)).accel < peak);
    }

    #[test]
    fn bad_timing_is_refused() {
        let s = SequenceParams {
            tow_duration: 0.0,
            ..Default::default()
        };
        assert_eq!(s.validate().unwrap_err().variable, "sequence.tow_duration");
        let s = SequenceParams {
            t_tow_start: f64::NAN,
            ..Default::default()
        };
        assert_eq!(s.validate().unwrap_err().variable, "sequence.t_tow_start");
    }
}

//! The capture sequence: phase 0, capture (the rods close the mouth, 0..t_close), then phase 1,
//! tow (from t_tow_start the spacecraft tows the target along +y; the tow reference itself is
//! the AttitudeController's guidance, which the plant does not need).

use super::params::ParamError;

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

/// Timing of the sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceParams {
    /// Start of the tow phase t_tow_start (s), 10.0.
    pub t_tow_start: f64,
}

impl Default for SequenceParams {
    fn default() -> Self {
        Self { t_tow_start: 10.0 }
    }
}

impl SequenceParams {
    /// Checks the timing; the error names the variable.
    pub fn validate(&self) -> Result<(), ParamError> {
        ParamError::non_negative("sequence.t_tow_start", self.t_tow_start)
    }

    /// Phase at time `t` (s): Tow from t_tow_start on.
    pub fn phase(&self, t: f64) -> Phase {
        if t >= self.t_tow_start {
            Phase::Tow
        } else {
            Phase::Capture
        }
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
    fn bad_timing_is_refused() {
        let s = SequenceParams { t_tow_start: -1.0 };
        assert_eq!(s.validate().unwrap_err().variable, "sequence.t_tow_start");
        let s = SequenceParams {
            t_tow_start: f64::NAN,
        };
        assert_eq!(s.validate().unwrap_err().variable, "sequence.t_tow_start");
    }
}

//! Actuator models (`docs/design/control.md` §7): per-axis torque and force limits (unbounded by
//! default, as the paper assumes ideal actuators) and an optional pulse-width pulse-frequency
//! (PWPF) modulator with a minimum impulse bit for on-off thrusters.
//!
//! PWPF per axis: a first-order filter of the error between the normalised command and the
//! trigger output, tau_m ḟ = K_m (c / U_max - o) - f, feeding a Schmitt trigger that switches
//! o to sign(f) when |f| > U_on and back to 0 when |f| < U_off (U_off < U_on), but never before
//! the minimum on-time t_on_min: the minimum impulse bit is U_max t_on_min (N m s). Sampled form:
//! the trigger is evaluated at communication points and held over the step (pulses are
//! multiples of the step), the filter is integrated exactly over the step with its input held.

use nalgebra::Vector3;

/// Clips each axis to [-max_i, max_i]; returns the clipped vector and whether any axis clipped.
pub fn saturate(command: &Vector3<f64>, max: &Vector3<f64>) -> (Vector3<f64>, bool) {
    let mut out = *command;
    let mut clipped = false;
    for i in 0..3 {
        if out[i].abs() > max[i] {
            out[i] = max[i].copysign(out[i]);
            clipped = true;
        }
    }
    (out, clipped)
}

/// PWPF parameters (one set for the three torque axes; the on-level is the torque limit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PwpfParams {
    /// Whether the modulator is used.
    pub enabled: bool,
    /// K_m > 0, filter gain (dimensionless).
    pub gain: f64,
    /// tau_m > 0, filter time constant (s).
    pub time_constant: f64,
    /// U_on in (0, K_m): on threshold (dimensionless).
    pub u_on: f64,
    /// U_off in [0, U_on): off threshold (dimensionless).
    pub u_off: f64,
    /// t_on_min >= 0: minimum on-time (s); the minimum impulse bit is U_max t_on_min.
    pub min_on_time: f64,
}

/// PWPF state per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PwpfState {
    /// Filter output f (dimensionless).
    pub filter: Vector3<f64>,
    /// Trigger output o in {-1, 0, 1}.
    pub output: Vector3<f64>,
    /// Time the current pulse began (s); meaningful while the axis is on.
    pub on_since: Vector3<f64>,
}

impl Default for PwpfState {
    fn default() -> Self {
        PwpfState {
            filter: Vector3::zeros(),
            output: Vector3::zeros(),
            on_since: Vector3::zeros(),
        }
    }
}

impl PwpfState {
    /// The trigger outputs at time t for the current filter state, without committing them.
    pub fn trigger(&self, p: &PwpfParams, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let mut o = self.output;
        let mut since = self.on_since;
        for i in 0..3 {
            let f = self.filter[i];
            if o[i] == 0.0 {
                if f.abs() > p.u_on {
                    o[i] = f.signum();
                    since[i] = t;
                }
            } else if (f * o[i] < p.u_off) && (t - since[i] >= p.min_on_time * (1.0 - 1e-9)) {
                o[i] = 0.0;
            }
        }
        (o, since)
    }

    /// Commits the trigger at t and advances the filter over dt with the normalised command
    /// `command / level` held: the exact solution of the linear filter.
    pub fn advance(
        &mut self,
        p: &PwpfParams,
        t: f64,
        dt: f64,
        command: &Vector3<f64>,
        level: &Vector3<f64>,
    ) {
        let (o, since) = self.trigger(p, t);
        self.output = o;
        self.on_since = since;
        let decay = (-dt / p.time_constant).exp();
        for i in 0..3 {
            let target = p.gain * (command[i] / level[i] - o[i]);
            self.filter[i] = target + (self.filter[i] - target) * decay;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_clips_per_axis() {
        let (u, s) = saturate(
            &Vector3::new(30.0, -5.0, -25.0),
            &Vector3::new(20.0, 20.0, 20.0),
        );
        assert_eq!(u, Vector3::new(20.0, -5.0, -20.0));
        assert!(s);
        let (u, s) = saturate(
            &Vector3::new(30.0, -5.0, -25.0),
            &Vector3::repeat(f64::INFINITY),
        );
        assert_eq!(u, Vector3::new(30.0, -5.0, -25.0));
        assert!(!s);
    }

    #[test]
    fn pwpf_duty_cycle_tracks_the_command_and_respects_the_minimum_impulse_bit() {
        let p = PwpfParams {
            enabled: true,
            gain: 4.5,
            time_constant: 0.15,
            u_on: 0.45,
            u_off: 0.15,
            min_on_time: 0.05,
        };
        let level = Vector3::repeat(20.0);
        // Constant command of 6 N m on x (30 % duty), 0 on y, -14 N m on z (70 %).
        let command = Vector3::new(6.0, 0.0, -14.0);
        let mut s = PwpfState::default();
        let dt = 1e-3;
        let mut impulse = Vector3::zeros();
        let mut pulse_len = 0.0;
        let mut shortest: f64 = f64::INFINITY;
        let n = 20000;
        for k in 0..n {
            let t = k as f64 * dt;
            s.advance(&p, t, dt, &command, &level);
            impulse += s.output.component_mul(&level) * dt;
            if s.output.x != 0.0 {
                pulse_len += dt;
            } else if pulse_len > 0.0 {
                shortest = shortest.min(pulse_len);
                pulse_len = 0.0;
            }
        }
        let mean = impulse / (n as f64 * dt);
        // Over a long run the filter's mean rate is zero, so mean(f) = K_m (c / U_max - mean(o)),
        // and f lives between U_off and U_on once pulsing: the known PWPF static offset,
        // mean(o) in [c/U_max - U_on/K_m, c/U_max - U_off/K_m].
        for (i, c) in [(0usize, 6.0f64), (2, -14.0)] {
            let duty = mean[i].abs() / 20.0;
            let r = c.abs() / 20.0;
            let (lo, hi) = (r - p.u_on / p.gain, r - p.u_off / p.gain);
            assert!(
                duty > lo && duty < hi,
                "axis {i}: duty {duty} outside [{lo}, {hi}]"
            );
            assert_eq!(mean[i].signum(), c.signum());
        }
        assert_eq!(mean.y, 0.0);
        assert!(
            shortest >= p.min_on_time - 1e-12,
            "shortest pulse {shortest}"
        );
    }
}

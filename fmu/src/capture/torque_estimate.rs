//! The model-based collision torque estimate `contact.torque_est` for the controller's
//! feedforward (docs/design/system.md §6): `tau = sum_c (r_c - r_sc) x F_c`, about the spacecraft centre of
//! mass, expressed in the spacecraft body frame, then degraded by an estimation-error model:
//!
//! `tau_est(t) = y(t - delay)`, `y(t_k) = (1 + g) .* tau(t_k) + b + n_k`,
//! with per-axis gain error `g`, bias `b` (N m) and white Gaussian noise `n_k ~ N(0, sigma^2)`
//! drawn once per update from a seeded splitmix64 generator (so runs are reproducible and the
//! generator state is part of the FMU state). The delay is a sample-and-hold: the output is the
//! latest degraded sample taken at or before `t - delay`, zero before the first one.

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector3};

use super::params::ParamError;
use super::state_bytes::{StateReader, StateWriter};

/// The estimation-error model.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueEstimateParams {
    /// Relative gain error per body axis g (-), > -1: 0.1 means the estimate reads 10 % high.
    pub gain_error: [f64; 3],
    /// Bias per body axis b (N m).
    pub bias: [f64; 3],
    /// Standard deviation of the white noise per body axis sigma (N m), >= 0.
    pub noise_std: [f64; 3],
    /// Seed of the noise generator.
    pub seed: u64,
    /// Delay of the estimate (s), >= 0.
    pub delay: f64,
}

impl Default for TorqueEstimateParams {
    /// A perfect estimate: no gain error, bias, noise or delay.
    fn default() -> Self {
        Self {
            gain_error: [0.0; 3],
            bias: [0.0; 3],
            noise_std: [0.0; 3],
            seed: 1,
            delay: 0.0,
        }
    }
}

impl TorqueEstimateParams {
    /// Checks the parameters; the error names the variable (`torque_est.gain_error[2]`, ...).
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            let g = self.gain_error[i];
            if !g.is_finite() || g <= -1.0 {
                return Err(ParamError::new(
                    format!("torque_est.gain_error[{}]", i + 1),
                    format!("must be finite and > -1 (a gain of 1 + g <= 0 flips the estimate), got {g}"),
                ));
            }
            ParamError::finite(&format!("torque_est.bias[{}]", i + 1), self.bias[i])?;
            ParamError::non_negative(
                &format!("torque_est.noise_std[{}]", i + 1),
                self.noise_std[i],
            )?;
        }
        ParamError::non_negative("torque_est.delay", self.delay)
    }
}

/// The true contact torque about the spacecraft centre of mass in the body frame (N m):
/// `q* ((sum (r_c - r_sc) x F_c)) q` for contact points `r_c` (m) and forces `F_c` (N) on the
/// net, all inertial; `q_sc` rotates body vectors into the inertial frame.
pub fn contact_torque_body(
    q_sc: &UnitQuaternion<f64>,
    r_sc: &Vector3<f64>,
    contacts: impl IntoIterator<Item = (Vector3<f64>, Vector3<f64>)>,
) -> Vector3<f64> {
    let tau: Vector3<f64> = contacts
        .into_iter()
        .map(|(r, f)| (r - r_sc).cross(&f))
        .sum();
    q_sc.inverse_transform_vector(&tau)
}

/// splitmix64 (Steele, Lea, Flood 2014): a small, fast, well-mixed 64-bit generator whose whole
/// state is one u64.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    /// The generator state.
    pub state: u64,
}

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1], 53 bits.
    pub fn next_open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller, one value per two uniforms).
    pub fn next_gaussian(&mut self) -> f64 {
        let u1 = self.next_open01();
        let u2 = self.next_open01();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The degrading estimator: gain, bias, noise, then the delay line.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueEstimator {
    /// The error model.
    pub params: TorqueEstimateParams,
    rng: SplitMix64,
    /// Degraded samples (time s, torque N m), oldest first: the delay ring buffer.
    history: VecDeque<(f64, Vector3<f64>)>,
    output: Vector3<f64>,
}

/// Longest delay line kept (samples); older samples beyond the one in use are dropped anyway.
const MAX_HISTORY: usize = 1 << 22;

impl TorqueEstimator {
    /// A fresh estimator (generator seeded with `params.seed`, empty delay line).
    pub fn new(params: TorqueEstimateParams) -> Self {
        let rng = SplitMix64 { state: params.seed };
        Self {
            params,
            rng,
            history: VecDeque::new(),
            output: Vector3::zeros(),
        }
    }

    /// The current estimate (N m, body frame).
    pub fn output(&self) -> Vector3<f64> {
        self.output
    }

    /// Takes the true torque `tau` (N m, body frame) at time `t` (s, non-decreasing between calls)
    /// and returns the degraded, delayed estimate.
    pub fn update(&mut self, t: f64, tau: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        let mut y = Vector3::zeros();
        for i in 0..3 {
            let noise = if p.noise_std[i] > 0.0 {
                p.noise_std[i] * self.rng.next_gaussian()
            } else {
                0.0
            };
            y[i] = (1.0 + p.gain_error[i]) * tau[i] + p.bias[i] + noise;
        }
        self.history.push_back((t, y));
        let t_read = t - self.params.delay;
        // Tolerance so a delay that is a whole number of steps reads the sample it should.
        let eps = 1e-9 * (1.0 + t.abs());
        while self.history.len() > 1 && self.history[1].0 <= t_read + eps {
            self.history.pop_front();
        }
        while self.history.len() > MAX_HISTORY {
            self.history.pop_front();
        }
        self.output = match self.history.front() {
            Some(&(ts, y)) if ts <= t_read + eps => y,
            _ => Vector3::zeros(),
        };
        self.output
    }

    /// Appends the estimator state (generator, delay line, output) to `w`.
    pub fn write_state(&self, w: &mut StateWriter) {
        w.u64(self.rng.state);
        w.vec3(&self.output);
        w.u64(self.history.len() as u64);
        for (t, y) in &self.history {
            w.f64(*t);
            w.vec3(y);
        }
    }

    /// Restores the state written by [`Self::write_state`].
    pub fn read_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        let state = r.u64("torque_est generator")?;
        let output = r.vec3("torque_est output")?;
        let n = r.u64("torque_est history length")? as usize;
        if n > MAX_HISTORY || n.saturating_mul(32) > r.remaining() {
            return Err(format!(
                "FMU state: torque_est history of {n} samples does not fit the bytes left"
            ));
        }
        let mut history = VecDeque::with_capacity(n);
        for _ in 0..n {
            history.push_back((
                r.f64("torque_est history time")?,
                r.vec3("torque_est history value")?,
            ));
        }
        self.rng.state = state;
        self.output = output;
        self.history = history;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn torque(k: usize) -> Vector3<f64> {
        let t = k as f64 * 0.01;
        Vector3::new((3.0 * t).sin() * 10.0, -2.0 + t, 0.5 * (t * t))
    }

    #[test]
    fn true_torque_is_the_moment_in_the_body_frame() {
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        let r_sc = Vector3::new(1.0, 2.0, 0.0);
        // Force -x at a point 1 m along +y of the spacecraft: inertial torque (0,1,0) x (-1,0,0) = +z.
        let tau = contact_torque_body(
            &q,
            &r_sc,
            [(Vector3::new(1.0, 3.0, 0.0), Vector3::new(-1.0, 0.0, 0.0))],
        );
        // Rotating about z leaves z: body torque is +z too.
        assert!((tau - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-15);
        // A torque about inertial x reads as about body -y after a +90 deg turn about z.
        let tau = contact_torque_body(
            &q,
            &r_sc,
            [(Vector3::new(1.0, 2.0, 1.0), Vector3::new(0.0, -1.0, 0.0))],
        );
        assert!((tau - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15, "{tau}");
    }

    #[test]
    fn perfect_estimate_passes_the_torque_through() {
        let mut e = TorqueEstimator::new(TorqueEstimateParams::default());
        for k in 0..50 {
            assert_eq!(e.update(k as f64 * 0.01, &torque(k)), torque(k));
        }
    }

    #[test]
    fn gain_error_alone_scales_each_axis() {
        let p = TorqueEstimateParams {
            gain_error: [0.1, -0.2, 0.0],
            ..Default::default()
        };
        let mut e = TorqueEstimator::new(p);
        for k in 0..20 {
            let y = e.update(k as f64 * 0.01, &torque(k));
            let x = torque(k);
            assert!((y - Vector3::new(1.1 * x.x, 0.8 * x.y, x.z)).norm() < 1e-14);
        }
    }

    #[test]
    fn bias_alone_offsets_each_axis() {
        let p = TorqueEstimateParams {
            bias: [0.5, 0.0, -3.0],
            ..Default::default()
        };
        let mut e = TorqueEstimator::new(p);
        for k in 0..20 {
            let y = e.update(k as f64 * 0.01, &torque(k));
            assert!((y - torque(k) - Vector3::new(0.5, 0.0, -3.0)).norm() < 1e-14);
        }
    }

    #[test]
    fn noise_alone_is_white_with_the_set_deviation_and_reproducible() {
        let p = TorqueEstimateParams {
            noise_std: [2.0, 0.0, 0.5],
            seed: 42,
            ..Default::default()
        };
        let mut e = TorqueEstimator::new(p.clone());
        let n = 40_000;
        let errs: Vec<Vector3<f64>> = (0..n)
            .map(|k| e.update(k as f64 * 1e-3, &torque(k % 100)) - torque(k % 100))
            .collect();
        for (axis, sigma) in [(0, 2.0), (2, 0.5)] {
            let mean = errs.iter().map(|v| v[axis]).sum::<f64>() / n as f64;
            let var = errs.iter().map(|v| (v[axis] - mean).powi(2)).sum::<f64>() / n as f64;
            // Mean within 4 standard errors, std within 2 % (its standard error is 0.35 %).
            assert!(mean.abs() < 4.0 * sigma / (n as f64).sqrt(), "mean {mean}");
            assert!(
                (var.sqrt() / sigma - 1.0).abs() < 0.02,
                "std {}",
                var.sqrt()
            );
            // White: lag-1 autocorrelation within 4 / sqrt(n).
            let ac = errs
                .windows(2)
                .map(|w| (w[0][axis] - mean) * (w[1][axis] - mean))
                .sum::<f64>()
                / (n as f64 * var);
            assert!(ac.abs() < 4.0 / (n as f64).sqrt(), "autocorrelation {ac}");
        }
        assert!(errs.iter().all(|v| v.y.abs() < 1e-12));
        // Same seed, same sequence.
        let mut e2 = TorqueEstimator::new(p);
        let again: Vec<Vector3<f64>> = (0..100)
            .map(|k| e2.update(k as f64 * 1e-3, &torque(k)) - torque(k))
            .collect();
        assert_eq!(&again[..], &errs[..100]);
    }

    #[test]
    fn delay_alone_holds_the_sample_from_delay_seconds_ago() {
        let dt = 0.01;
        let p = TorqueEstimateParams {
            delay: 0.05,
            ..Default::default()
        };
        let mut e = TorqueEstimator::new(p);
        for k in 0..100 {
            let y = e.update(k as f64 * dt, &torque(k));
            if k < 5 {
                assert_eq!(y, Vector3::zeros(), "nothing measured {k} steps in");
            } else {
                assert_eq!(y, torque(k - 5), "step {k}");
            }
        }
        // A delay between samples holds the earlier sample: 0.055 s reads 6 steps back.
        let mut e = TorqueEstimator::new(TorqueEstimateParams {
            delay: 0.055,
            ..Default::default()
        });
        for k in 0..30 {
            let y = e.update(k as f64 * dt, &torque(k));
            if k >= 6 {
                assert_eq!(y, torque(k - 6));
            }
        }
    }

    #[test]
    fn saved_state_resumes_identically() {
        let p = TorqueEstimateParams {
            noise_std: [1.0; 3],
            delay: 0.03,
            gain_error: [0.05; 3],
            ..Default::default()
        };
        let mut e = TorqueEstimator::new(p.clone());
        for k in 0..10 {
            e.update(k as f64 * 0.01, &torque(k));
        }
        let mut w = StateWriter::default();
        e.write_state(&mut w);
        let tail: Vec<_> = (10..30)
            .map(|k| e.update(k as f64 * 0.01, &torque(k)))
            .collect();
        let mut f = TorqueEstimator::new(p);
        f.read_state(&mut StateReader::new(&w.bytes)).unwrap();
        let again: Vec<_> = (10..30)
            .map(|k| f.update(k as f64 * 0.01, &torque(k)))
            .collect();
        assert_eq!(tail, again);
        assert!(f.read_state(&mut StateReader::new(&w.bytes[..20])).is_err());
    }

    #[test]
    fn bad_error_model_is_refused_with_the_axis_named() {
        let p = TorqueEstimateParams {
            gain_error: [0.0, -1.5, 0.0],
            ..Default::default()
        };
        assert_eq!(
            p.validate().unwrap_err().variable,
            "torque_est.gain_error[2]"
        );
        let p = TorqueEstimateParams {
            noise_std: [0.0, 0.0, f64::NAN],
            ..Default::default()
        };
        assert_eq!(
            p.validate().unwrap_err().variable,
            "torque_est.noise_std[3]"
        );
        let p = TorqueEstimateParams {
            delay: -1.0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().variable, "torque_est.delay");
    }
}

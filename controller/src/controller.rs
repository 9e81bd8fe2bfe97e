//! The AttitudeController: the `mode` switch over the laws, the communication-step `step`, and
//! the observer's right-hand side for model exchange (`docs/design/system.md` §6).
//!
//! Per evaluation at time t with inputs (q, omega, r, v, M̂_c): the error (error.rs), the law
//! of the mode (pd.rs, smc.rs, ftsmc.rs with the observer's y2 and the feedforward K ⊙ M̂_c),
//! the actuator model (actuators.rs), the tow reference and position loop (guidance.rs,
//! position.rs). The observer (eso.rs) runs in every mode, so `d_hat` is always available; its
//! known input is the applied torque plus the feedforward when the mode uses it.
//!
//! Co-simulation (`step`): the torque computed at t is held over [t, t + dt] (as the plant
//! sees it), the observer integrates with RK4 at `eso_step` with omega held, the step split at
//! the time switch T. Model exchange: `derivatives` is the observer's right-hand side with the
//! torque re-evaluated from the current state; T is a time event
//! (`next_time_event`), the error-sign flip a state event (`event_indicators`).

use nalgebra::{Matrix3, Vector3};

use crate::actuators::{saturate, PwpfState};
use crate::control_error::{check_finite, ControlError};
use crate::error::{raw_error_quaternion, AttitudeError, AttitudeReference, ErrorSign};
use crate::eso::{eso_derivative, eso_rk4_step, EsoState};
use crate::feedforward::expected_collision_torque;
use crate::ftsmc::ftsmc_torque;
use crate::params::ControllerParams;
use crate::pd::pd_torque;
use crate::position::position_force;
use crate::quaternion::Quaternion;
use crate::smc::smc_torque;

/// The control law selected by the `mode` parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// 0: PD.
    Pd = 0,
    /// 1: standard sliding mode control.
    Smc = 1,
    /// 2: fast terminal SMC alone.
    Ftsmc = 2,
    /// 3: FTSMC + extended state observer.
    FtsmcEso = 3,
    /// 4: collision feedforward + FTSMC.
    FfFtsmc = 4,
    /// 5: feedforward + FTSMC + ESO (the paper's hybrid; the default).
    FfFtsmcEso = 5,
}

impl Mode {
    /// From the integer `mode` parameter.
    pub fn from_index(i: i32) -> Result<Mode, ControlError> {
        Ok(match i {
            0 => Mode::Pd,
            1 => Mode::Smc,
            2 => Mode::Ftsmc,
            3 => Mode::FtsmcEso,
            4 => Mode::FfFtsmc,
            5 => Mode::FfFtsmcEso,
            _ => {
                return Err(ControlError::OutOfRange {
                    name: "mode",
                    value: i as f64,
                    range: "{0, 1, 2, 3, 4, 5}",
                })
            }
        })
    }

    /// The integer of the `mode` parameter.
    pub fn index(self) -> i32 {
        self as i32
    }

    /// Whether the law subtracts the observer's estimate.
    pub fn uses_observer(self) -> bool {
        matches!(self, Mode::FtsmcEso | Mode::FfFtsmcEso)
    }

    /// Whether the law cancels the collision torque estimate.
    pub fn uses_feedforward(self) -> bool {
        matches!(self, Mode::FfFtsmc | Mode::FfFtsmcEso)
    }
}

/// The controller's inputs (names as in the FMU).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// `q[1..4]`: spacecraft attitude (unit quaternion, body to inertial).
    pub q: [f64; 4],
    /// `w[1..3]`: body rate (rad/s, body).
    pub w: [f64; 3],
    /// `r[1..3]`: position (m, inertial).
    pub r: [f64; 3],
    /// `v[1..3]`: velocity (m/s, inertial).
    pub v: [f64; 3],
    /// `torque_est[1..3]`: collision torque estimate M̂_c (N m, body, about the centre of mass).
    pub torque_est: [f64; 3],
}

impl Default for Inputs {
    fn default() -> Self {
        Inputs {
            q: [1.0, 0.0, 0.0, 0.0],
            w: [0.0; 3],
            r: [0.0; 3],
            v: [0.0; 3],
            torque_est: [0.0; 3],
        }
    }
}

/// The controller's outputs (names as in the FMU).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outputs {
    /// `torque[1..3]`: applied control torque (N m, body).
    pub torque: [f64; 3],
    /// `force[1..3]`: applied control force (N, inertial).
    pub force: [f64; 3],
    /// `S[1..3]`: the sliding variable (rad/s): the FTSMC surface, or s of the standard SMC in
    /// mode 1.
    pub s: [f64; 3],
    /// `d_hat[1..3]`: the observer's disturbance estimate J y2 (N m, body).
    pub d_hat: [f64; 3],
    /// `att_err_deg[1..3]`: e_i = 2 sign(q_e0) q_e,i (deg).
    pub att_err_deg: [f64; 3],
    /// `att_err_angle_deg`: the error rotation angle (deg).
    pub att_err_angle_deg: f64,
    /// `saturated`: whether a torque or force limit clipped the command (or the PWPF command
    /// exceeded the on-level).
    pub saturated: bool,
}

/// Checked inputs in nalgebra form.
#[derive(Clone, Copy, Debug)]
struct Measured {
    q: Quaternion,
    omega: Vector3<f64>,
    r: Vector3<f64>,
    v: Vector3<f64>,
    torque_est: Vector3<f64>,
}

fn measured(inputs: &Inputs, tol: f64) -> Result<Measured, ControlError> {
    check_finite("q", &inputs.q)?;
    check_finite("w", &inputs.w)?;
    check_finite("r", &inputs.r)?;
    check_finite("v", &inputs.v)?;
    check_finite("torque_est", &inputs.torque_est)?;
    let [q0, q1, q2, q3] = inputs.q;
    Ok(Measured {
        q: Quaternion::new(q0, q1, q2, q3).checked_unit("q", tol)?,
        omega: Vector3::from(inputs.w),
        r: Vector3::from(inputs.r),
        v: Vector3::from(inputs.v),
        torque_est: Vector3::from(inputs.torque_est),
    })
}

/// One evaluation of the laws.
struct Evaluation {
    /// The observer's known torque input: torque + K ⊙ M̂_c when the mode uses feedforward.
    known_torque: Vector3<f64>,
    /// The commanded torque before the actuator model (for the PWPF filter), N m.
    commanded: Vector3<f64>,
    outputs: Outputs,
}

/// The AttitudeController.
#[derive(Clone, Debug)]
pub struct Controller {
    params: ControllerParams,
    j: Matrix3<f64>,
    j_inv: Matrix3<f64>,
    reference: AttitudeReference,
    eso: EsoState,
    sign: ErrorSign,
    pwpf: PwpfState,
    initialised: bool,
}

impl Controller {
    /// A controller with validated parameters; the observer starts at the first inputs.
    pub fn new(params: ControllerParams) -> Result<Self, ControlError> {
        params.validate()?;
        let j = Matrix3::from_diagonal(&params.inertia);
        let j_inv = Matrix3::from_diagonal(&params.inertia.map(|x| 1.0 / x));
        let q_d = params
            .attitude_reference
            .scale(1.0 / params.attitude_reference.norm());
        Ok(Controller {
            params,
            j,
            j_inv,
            reference: AttitudeReference::hold(q_d),
            eso: EsoState::at_rest(&Vector3::zeros()),
            sign: ErrorSign::new(params.sign_hysteresis),
            pwpf: PwpfState::default(),
            initialised: false,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Starts the observer at the measured rate (y1 = omega, y2 = 0), the error sign on the
    /// short way and the modulator off. Called by the first `step`/`derivatives` if not before.
    pub fn initialise(&mut self, inputs: &Inputs) -> Result<(), ControlError> {
        let m = measured(inputs, self.params.quaternion_norm_tolerance)?;
        self.eso = EsoState::at_rest(&m.omega);
        self.sign
            .initialise(raw_error_quaternion(&m.q, &self.reference.q_d).w);
        self.pwpf = PwpfState::default();
        self.initialised = true;
        Ok(())
    }

    /// Whether `initialise` has run.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    /// The six continuous states [y1 (rad/s), y2 (rad/s²)].
    pub fn states(&self) -> [f64; 6] {
        self.eso.to_array()
    }

    /// Sets the six continuous states (model exchange, FMU state restore).
    pub fn set_states(&mut self, x: &[f64]) -> Result<(), ControlError> {
        if x.len() != 6 {
            return Err(ControlError::Invalid {
                name: "states",
                reason: format!("expected 6 observer states, got {}", x.len()),
            });
        }
        check_finite("states", x)?;
        self.eso = EsoState::from_slice(x);
        Ok(())
    }

    /// The discrete state: (error sign sigma, PWPF state, initialised flag).
    pub fn discrete_state(&self) -> (f64, PwpfState, bool) {
        (self.sign.sigma, self.pwpf, self.initialised)
    }

    /// Restores the discrete state saved by [`Controller::discrete_state`].
    pub fn set_discrete_state(
        &mut self,
        sigma: f64,
        pwpf: PwpfState,
        initialised: bool,
    ) -> Result<(), ControlError> {
        if sigma != 1.0 && sigma != -1.0 {
            return Err(ControlError::Invalid {
                name: "sigma",
                reason: format!("error-quaternion sign must be +1 or -1, got {sigma}"),
            });
        }
        self.sign.sigma = sigma;
        self.pwpf = pwpf;
        self.initialised = initialised;
        Ok(())
    }

    fn evaluate(&self, t: f64, m: &Measured, eso: &EsoState) -> Evaluation {
        let p = &self.params;
        let q_e0_raw = raw_error_quaternion(&m.q, &self.reference.q_d).w;
        let sign = self.sign.effective(q_e0_raw);
        let e = AttitudeError::new(&m.q, &m.omega, &self.reference, sign);
        let ff = if p.mode.uses_feedforward() {
            expected_collision_torque(&p.feedforward_gain, &m.torque_est)
        } else {
            Vector3::zeros()
        };
        let y2 = if p.mode.uses_observer() {
            eso.y2
        } else {
            Vector3::zeros()
        };
        let (ftsmc_u, ftsmc_s) = ftsmc_torque(
            &self.j,
            &m.omega,
            &e,
            &self.reference,
            &p.surface,
            &p.reaching,
            &y2,
            &ff,
        );
        let (commanded, s) = match p.mode {
            Mode::Pd => (pd_torque(&e, &p.pd), ftsmc_s),
            Mode::Smc => smc_torque(&self.j, &m.omega, &e, &self.reference, &p.smc),
            _ => (ftsmc_u, ftsmc_s),
        };
        let (torque, torque_clipped) = if p.pwpf.enabled {
            let (o, _) = self.pwpf.trigger(&p.pwpf, t);
            let over = (0..3).any(|i| commanded[i].abs() > p.torque_max[i]);
            (o.component_mul(&p.torque_max), over)
        } else {
            saturate(&commanded, &p.torque_max)
        };
        let position_reference = p.tow.reference(t);
        let force_cmd = position_force(&p.position, &m.r, &m.v, &position_reference);
        let (force, force_clipped) = saturate(&force_cmd, &p.force_max);
        let outputs = Outputs {
            torque: torque.into(),
            force: force.into(),
            s: s.into(),
            d_hat: (self.j * eso.y2).into(),
            att_err_deg: e.small_angle_deg().into(),
            att_err_angle_deg: e.angle_deg(),
            saturated: torque_clipped || force_clipped,
        };
        Evaluation {
            known_torque: torque + ff,
            commanded,
            outputs,
        }
    }

    /// The outputs at time t for `inputs` and the current state (no state change).
    pub fn outputs(&self, t: f64, inputs: &Inputs) -> Result<Outputs, ControlError> {
        let m = measured(inputs, self.params.quaternion_norm_tolerance)?;
        let eso = if self.initialised {
            self.eso
        } else {
            EsoState::at_rest(&m.omega)
        };
        Ok(self.evaluate(t, &m, &eso).outputs)
    }

    /// Advances from the communication point t to t + dt with `inputs` held, and returns the
    /// outputs at t + dt (inputs still held; the binding re-evaluates when new inputs arrive).
    pub fn step(&mut self, t: f64, dt: f64, inputs: &Inputs) -> Result<Outputs, ControlError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControlError::OutOfRange {
                name: "dt",
                value: dt,
                range: "(0, inf)",
            });
        }
        if !t.is_finite() {
            return Err(ControlError::NonFinite { name: "t" });
        }
        let m = measured(inputs, self.params.quaternion_norm_tolerance)?;
        if !self.initialised {
            self.initialise(inputs)?;
        }
        self.sign
            .update(raw_error_quaternion(&m.q, &self.reference.q_d).w);
        let ev = self.evaluate(t, &m, &self.eso);
        if self.params.pwpf.enabled {
            self.pwpf.advance(
                &self.params.pwpf,
                t,
                dt,
                &ev.commanded,
                &self.params.torque_max,
            );
        }
        // Observer over [t, t + dt], split at the time switch T.
        let t_end = t + dt;
        let big_t = self.params.eso.switch_time;
        let mut segments = [(t, t_end), (t_end, t_end)];
        if big_t > t && big_t < t_end {
            segments = [(t, big_t), (big_t, t_end)];
        }
        for (a, b) in segments {
            let span = b - a;
            if span <= 0.0 {
                continue;
            }
            let n = (span / self.params.eso_step - 1e-9).ceil().max(1.0) as usize;
            let h = span / n as f64;
            // Stage times are nudged into the open segment so the switch applies cleanly.
            for k in 0..n {
                let tk = a + k as f64 * h;
                self.eso = eso_rk4_step(
                    &self.params.eso,
                    tk,
                    h,
                    &self.eso,
                    &m.omega,
                    &self.j,
                    &self.j_inv,
                    &ev.known_torque,
                );
            }
        }
        if !self
            .eso
            .y1
            .iter()
            .chain(self.eso.y2.iter())
            .all(|x| x.is_finite())
        {
            return Err(ControlError::Invalid {
                name: "d_hat",
                reason: format!("observer diverged in the step from t = {t} s (reduce eso_step or the gains l1, l2)"),
            });
        }
        Ok(self.evaluate(t_end, &m, &self.eso).outputs)
    }

    /// Model exchange: d/dt [y1, y2] at time t for `inputs` and the current states, with the
    /// torque evaluated from the same state (continuous feedback).
    pub fn derivatives(&self, t: f64, inputs: &Inputs) -> Result<[f64; 6], ControlError> {
        if self.params.pwpf.enabled {
            return Err(ControlError::Invalid {
                name: "pwpf.enabled",
                reason: "the PWPF modulator is sampled at communication points: use co-simulation"
                    .into(),
            });
        }
        let m = measured(inputs, self.params.quaternion_norm_tolerance)?;
        let ev = self.evaluate(t, &m, &self.eso);
        let d = eso_derivative(
            &self.params.eso,
            t,
            &self.eso,
            &m.omega,
            &self.j,
            &self.j_inv,
            &ev.known_torque,
        );
        Ok(d.to_array())
    }

    /// Model exchange: the next time event after t (the observer's time switch T), if any.
    pub fn next_time_event(&self, t: f64) -> Option<f64> {
        let big_t = self.params.eso.switch_time;
        (big_t > t).then_some(big_t)
    }

    /// Model exchange: the state-event indicator of the error-sign hysteresis
    /// (sigma q_e0 + delta; it crosses zero when the sign must flip).
    pub fn event_indicators(&self, inputs: &Inputs) -> Result<[f64; 1], ControlError> {
        let m = measured(inputs, self.params.quaternion_norm_tolerance)?;
        Ok([self
            .sign
            .indicator(raw_error_quaternion(&m.q, &self.reference.q_d).w)])
    }

    /// Model exchange: event update (commits the error sign for the current inputs).
    pub fn update_discrete(&mut self, inputs: &Inputs) -> Result<(), ControlError> {
        let m = measured(inputs, self.params.quaternion_norm_tolerance)?;
        if !self.initialised {
            self.initialise(inputs)?;
        }
        self.sign
            .update(raw_error_quaternion(&m.q, &self.reference.q_d).w);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::PwpfParams;
    use crate::eso::EsoParams;

    fn inputs() -> Inputs {
        Inputs {
            q: [0.999_95, 0.01, -0.002, 0.003],
            w: [1e-3, -2e-3, 5e-4],
            r: [0.01, -0.02, 0.03],
            v: [0.0, 0.001, 0.0],
            torque_est: [1.0, -4.0, 2.0],
        }
    }

    #[test]
    fn step_integrates_the_model_exchange_derivative() {
        // With omega held and a mode whose torque does not use y2, the torque is constant over
        // the step, so step() must equal a fine RK4 integration of derivatives(); the split at
        // T (0.5 s inside the step) must not matter.
        let params = ControllerParams {
            mode: Mode::FfFtsmc,
            eso: EsoParams {
                switch_time: 0.5,
                ..ControllerParams::default().eso
            },
            ..ControllerParams::default()
        };
        let x = inputs();
        let mut a = Controller::new(params).unwrap();
        a.initialise(&x).unwrap();
        let mut b = a.clone();
        a.step(0.3, 0.4, &x).unwrap();
        let n = 4000;
        let h = 0.4 / n as f64;
        for k in 0..n {
            let t = 0.3 + k as f64 * h;
            let y0 = b.states();
            let stage = |c: &mut Controller, y: &[f64; 6], tt: f64| {
                c.set_states(y).unwrap();
                c.derivatives(tt, &x).unwrap()
            };
            let add = |y: &[f64; 6], k: &[f64; 6], s: f64| {
                std::array::from_fn::<f64, 6, _>(|i| y[i] + s * k[i])
            };
            let k1 = stage(&mut b, &y0, t);
            let k2 = stage(&mut b, &add(&y0, &k1, 0.5 * h), t + 0.5 * h);
            let k3 = stage(&mut b, &add(&y0, &k2, 0.5 * h), t + 0.5 * h);
            let k4 = stage(&mut b, &add(&y0, &k3, h), t + h);
            let y1 = std::array::from_fn::<f64, 6, _>(|i| {
                y0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
            b.set_states(&y1).unwrap();
        }
        let (ya, yb) = (a.states(), b.states());
        for i in 0..6 {
            assert!(
                (ya[i] - yb[i]).abs() <= 1e-7 * yb[i].abs().max(1e-3),
                "state {i}: {} vs {}",
                ya[i],
                yb[i]
            );
        }
        assert_eq!(a.next_time_event(0.3), Some(0.5));
        assert_eq!(a.next_time_event(0.5), None);
    }

    #[test]
    fn feedforward_and_observer_enter_only_in_their_modes() {
        // Same state and inputs: the torque difference between modes 2 and 4 is exactly
        // -K ⊙ M̂_c, and between 2 and 3 exactly -J y2.
        let x = inputs();
        let base = ControllerParams::default();
        let mut c5 = Controller::new(base).unwrap();
        c5.initialise(&x).unwrap();
        c5.step(0.0, 0.05, &x).unwrap();
        let y = c5.states();
        let torque = |mode: Mode| {
            let mut c = Controller::new(ControllerParams { mode, ..base }).unwrap();
            c.initialise(&x).unwrap();
            c.set_states(&y).unwrap();
            c.outputs(0.05, &x).unwrap().torque
        };
        let (t2, t3, t4) = (
            torque(Mode::Ftsmc),
            torque(Mode::FtsmcEso),
            torque(Mode::FfFtsmc),
        );
        for i in 0..3 {
            assert!((t4[i] - t2[i] + x.torque_est[i]).abs() < 1e-9);
            assert!(
                (t3[i] - t2[i] + base.inertia[i] * y[3 + i]).abs() < 1e-9 * (1.0 + t3[i].abs())
            );
        }
    }

    #[test]
    fn bad_inputs_and_modes_are_named_errors() {
        let c = Controller::new(ControllerParams::default()).unwrap();
        let mut x = inputs();
        x.w[1] = f64::NAN;
        assert_eq!(
            c.outputs(0.0, &x),
            Err(ControlError::NonFinite { name: "w" })
        );
        let mut x = inputs();
        x.q = [0.5, 0.0, 0.0, 0.0];
        assert!(matches!(
            c.outputs(0.0, &x),
            Err(ControlError::NotUnitQuaternion { name: "q", .. })
        ));
        assert!(matches!(
            Mode::from_index(6),
            Err(ControlError::OutOfRange { name: "mode", .. })
        ));
        let mut c = c;
        assert!(matches!(
            c.step(0.0, 0.0, &inputs()),
            Err(ControlError::OutOfRange { name: "dt", .. })
        ));
        assert!(c.set_states(&[0.0; 5]).is_err());
        let pwpf = ControllerParams {
            pwpf: PwpfParams {
                enabled: true,
                ..ControllerParams::default().pwpf
            },
            torque_max: Vector3::repeat(20.0),
            ..ControllerParams::default()
        };
        let c = Controller::new(pwpf).unwrap();
        assert!(matches!(
            c.derivatives(0.0, &inputs()),
            Err(ControlError::Invalid {
                name: "pwpf.enabled",
                ..
            })
        ));
    }

    #[test]
    fn limits_clip_and_flag_saturation() {
        let params = ControllerParams {
            torque_max: Vector3::repeat(0.5),
            force_max: Vector3::repeat(1e-3),
            ..ControllerParams::default()
        };
        let c = Controller::new(params).unwrap();
        let o = c.outputs(12.0, &inputs()).unwrap();
        assert!(o.saturated);
        assert!(o.torque.iter().all(|t| t.abs() <= 0.5));
        assert!(o.force.iter().all(|f| f.abs() <= 1e-3));
        // The error outputs: e_i = 2 q_i in degrees for a positive q0.
        let n = inputs().q.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((o.att_err_deg[0] - (2.0 * 0.01 / n).to_degrees()).abs() < 1e-12);
    }
}

//! Test models and a recording logger for the FMI layer's tests.
#![allow(dead_code)]

use std::ffi::CString;
use std::sync::{Mutex, OnceLock};

use netpocket_fmi::{
    EventUpdate, InstantiateContext, Model, ModelDescription, ModelLog, ScalarVariable, StateError,
    StateReader, StateWriter, StepOutcome, Variability,
};

/// First-order lag `tau dx/dt = u - x` with a time event every `period` seconds that
/// increments `events`, and an event indicator `x - level`.
/// CS steps are exact (exponential); ME exposes the state `x` and derivative `der(x)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lag {
    pub tau: f64,
    pub x0: f64,
    pub period: f64,
    pub level: f64,
    pub u: f64,
    pub x: f64,
    pub events: i32,
    pub next_event: f64,
    pub label: String,
    pub verbose: bool,
}

pub const VR_TAU: u32 = 0;
pub const VR_X0: u32 = 1;
pub const VR_PERIOD: u32 = 2;
pub const VR_LEVEL: u32 = 3;
pub const VR_U: u32 = 4;
pub const VR_Y: u32 = 5;
pub const VR_X: u32 = 6;
pub const VR_DX: u32 = 7;
pub const VR_EVENTS: u32 = 0; // Integer
pub const VR_LABEL: u32 = 0; // String
pub const VR_VERBOSE: u32 = 0; // Boolean
pub const VR_CONST: u32 = 8;

pub fn lag_description() -> netpocket_fmi::DescriptionBuilder {
    ModelDescription::builder("Lag", "lag")
        .description("first-order lag with a periodic time event (layer test model)")
        .model_exchange(true)
        .event_indicators(1)
        .default_experiment(0.0, 2.0, 0.01)
        .variable(
            ScalarVariable::real_parameter("tau", VR_TAU, 1.0, "s", "time constant").min(1e-6),
        )
        .variable(ScalarVariable::real_parameter(
            "x0",
            VR_X0,
            1.0,
            "",
            "initial state",
        ))
        .variable(
            ScalarVariable::real_parameter("period", VR_PERIOD, 0.5, "s", "time-event period")
                .min(1e-3)
                .tunable(),
        )
        .variable(ScalarVariable::real_parameter(
            "level",
            VR_LEVEL,
            0.5,
            "",
            "event-indicator level",
        ))
        .variable(ScalarVariable::real_input("u", VR_U, 0.0, "", "input"))
        .variable(ScalarVariable::real_output("y", VR_Y, "", "output y = x"))
        .variable(ScalarVariable::real_state("x", VR_X, 1.0, "", "state"))
        .variable(ScalarVariable::real_local(
            "der(x)",
            VR_DX,
            "1/s",
            "state derivative",
        ))
        .variable(ScalarVariable::integer_output(
            "events",
            VR_EVENTS,
            "time events so far",
        ))
        .variable(ScalarVariable::string_parameter(
            "label", VR_LABEL, "lag 100%", "a label",
        ))
        .variable(ScalarVariable::boolean_parameter(
            "verbose", VR_VERBOSE, false, "a flag",
        ))
        .variable(
            ScalarVariable::real_state("c", VR_CONST, 2.5, "", "a constant")
                .with_variability(Variability::Constant),
        )
        .continuous_state("x", "der(x)")
        .output_dependencies("y", &["x"])
        .log_category(
            LOG_STEP,
            "every co-simulation step: its start, length and state",
        )
}

/// The Lag's own log category.
pub const LOG_STEP: &str = "logLagStep";

impl Model for Lag {
    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(|| lag_description().build().expect("Lag description"))
    }
    fn instantiate(_ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(Lag {
            tau: 0.0,
            x0: 0.0,
            period: 0.0,
            level: 0.0,
            u: 0.0,
            x: 0.0,
            events: 0,
            next_event: 0.0,
            label: String::new(),
            verbose: false,
        })
    }
    fn get_real(&self, vr: u32) -> Result<f64, String> {
        Ok(match vr {
            VR_TAU => self.tau,
            VR_X0 => self.x0,
            VR_PERIOD => self.period,
            VR_LEVEL => self.level,
            VR_U => self.u,
            VR_Y | VR_X => self.x,
            VR_DX => (self.u - self.x) / self.tau,
            VR_CONST => 2.5,
            _ => return Err(format!("no Real {vr}")),
        })
    }
    fn set_real(&mut self, vr: u32, v: f64) -> Result<(), String> {
        match vr {
            VR_TAU => self.tau = v,
            VR_X0 => {
                self.x0 = v;
                self.x = v;
            }
            VR_PERIOD => self.period = v,
            VR_LEVEL => self.level = v,
            VR_U => self.u = v,
            _ => return Err(format!("no settable Real {vr}")),
        }
        Ok(())
    }
    fn get_integer(&self, vr: u32) -> Result<i32, String> {
        match vr {
            VR_EVENTS => Ok(self.events),
            _ => Err(format!("no Integer {vr}")),
        }
    }
    fn get_string(&self, vr: u32) -> Result<String, String> {
        match vr {
            VR_LABEL => Ok(self.label.clone()),
            _ => Err(format!("no String {vr}")),
        }
    }
    fn set_string(&mut self, vr: u32, v: &str) -> Result<(), String> {
        match vr {
            VR_LABEL => self.label = v.to_string(),
            _ => return Err(format!("no String {vr}")),
        }
        Ok(())
    }
    fn get_boolean(&self, vr: u32) -> Result<bool, String> {
        match vr {
            VR_VERBOSE => Ok(self.verbose),
            _ => Err(format!("no Boolean {vr}")),
        }
    }
    fn set_boolean(&mut self, vr: u32, v: bool) -> Result<(), String> {
        match vr {
            VR_VERBOSE => self.verbose = v,
            _ => return Err(format!("no Boolean {vr}")),
        }
        Ok(())
    }
    fn exit_initialization(&mut self) -> Result<(), String> {
        if self.tau <= 0.0 {
            return Err(format!("tau = {} must be > 0", self.tau));
        }
        self.x = self.x0;
        self.next_event = self.period;
        Ok(())
    }
    fn do_step(&mut self, t: f64, h: f64) -> StepOutcome {
        self.do_step_with_log(t, h, ModelLog::NONE)
    }
    fn do_step_with_log(&mut self, t: f64, h: f64, log: ModelLog<'_>) -> StepOutcome {
        // Exact solution of tau x' = u - x for constant u; count the time events passed.
        self.x = self.u + (self.x - self.u) * (-h / self.tau).exp();
        if log.enabled(LOG_STEP) {
            log.log(LOG_STEP, &format!("step {t} s + {h} s: x = {}", self.x));
        }
        while self.next_event <= t + h + 1e-12 {
            self.events += 1;
            self.next_event += self.period;
        }
        StepOutcome::Completed
    }
    fn write_state(&self, w: &mut StateWriter) {
        for x in [
            self.tau,
            self.x0,
            self.period,
            self.level,
            self.u,
            self.x,
            self.next_event,
        ] {
            w.f64(x);
        }
        w.i32(self.events);
        w.str(&self.label);
        w.bool(self.verbose);
    }
    fn read_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError> {
        self.tau = r.f64("tau")?;
        self.x0 = r.f64("x0")?;
        self.period = r.f64("period")?;
        self.level = r.f64("level")?;
        self.u = r.f64("u")?;
        self.x = r.f64("x")?;
        self.next_event = r.f64("next_event")?;
        self.events = r.i32("events")?;
        self.label = r.string("label")?;
        self.verbose = r.bool("verbose")?;
        Ok(())
    }
    fn continuous_states(&self, x: &mut [f64]) -> Result<(), String> {
        x[0] = self.x;
        Ok(())
    }
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), String> {
        self.x = x[0];
        Ok(())
    }
    fn derivatives(&mut self, _t: f64, dx: &mut [f64]) -> Result<(), String> {
        dx[0] = (self.u - self.x) / self.tau;
        Ok(())
    }
    fn event_indicators(&mut self, _t: f64, z: &mut [f64]) -> Result<(), String> {
        z[0] = self.x - self.level;
        Ok(())
    }
    fn event_update(&mut self, t: f64) -> Result<EventUpdate, String> {
        if t >= self.next_event - 1e-12 {
            self.events += 1;
            self.next_event += self.period;
        }
        Ok(EventUpdate {
            next_event_time: Some(self.next_event),
            ..EventUpdate::default()
        })
    }
}

/// A co-simulation model whose step panics (and whose `tau` setter panics on 13).
#[derive(Clone)]
pub struct Panicker;

impl Model for Panicker {
    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(|| {
            ModelDescription::builder("Panicker", "panicker")
                .variable(ScalarVariable::real_input("u", 0, 0.0, "", "input"))
                .build()
                .expect("Panicker description")
        })
    }
    fn instantiate(_ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(Panicker)
    }
    fn get_real(&self, _vr: u32) -> Result<f64, String> {
        Ok(0.0)
    }
    fn set_real(&mut self, _vr: u32, v: f64) -> Result<(), String> {
        if v == 13.0 {
            panic!("setter panics on 13");
        }
        Ok(())
    }
    fn do_step(&mut self, t: f64, _h: f64) -> StepOutcome {
        panic!("do_step exploded at t = {t} (50% done)");
    }
    fn write_state(&self, _w: &mut StateWriter) {}
    fn read_state(&mut self, _r: &mut StateReader<'_>) -> Result<(), StateError> {
        Ok(())
    }
}

/// A co-simulation model run on the instance's own thread ([`Model::OWN_THREAD`]): each step
/// records the thread it ran on in [`STEP_THREADS`] and touches a thread-local whose
/// destructor counts into [`PROBE_BUFFERS_DROPPED`]; a step with `h` > 1 s is discarded,
/// `h` = 13 s panics.
#[derive(Clone)]
pub struct ThreadProbe;

/// Threads [`ThreadProbe`] steps ran on, in order.
pub static STEP_THREADS: Mutex<Vec<std::thread::ThreadId>> = Mutex::new(Vec::new());
/// Thread-local buffers of [`ThreadProbe`] dropped so far (one per thread that stepped).
pub static PROBE_BUFFERS_DROPPED: std::sync::atomic::AtomicUsize =
    std::sync::atomic::AtomicUsize::new(0);

struct ProbeBuffer;

impl Drop for ProbeBuffer {
    fn drop(&mut self) {
        PROBE_BUFFERS_DROPPED.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    }
}

thread_local! {
    static PROBE_BUFFER: ProbeBuffer = const { ProbeBuffer };
}

impl Model for ThreadProbe {
    const OWN_THREAD: bool = true;

    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(|| {
            ModelDescription::builder("ThreadProbe", "thread_probe")
                .variable(ScalarVariable::real_input("u", 0, 0.0, "", "input"))
                .build()
                .expect("ThreadProbe description")
        })
    }
    fn instantiate(_ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(ThreadProbe)
    }
    fn get_real(&self, _vr: u32) -> Result<f64, String> {
        Ok(0.0)
    }
    fn set_real(&mut self, _vr: u32, _v: f64) -> Result<(), String> {
        Ok(())
    }
    fn do_step(&mut self, t: f64, h: f64) -> StepOutcome {
        STEP_THREADS
            .lock()
            .unwrap()
            .push(std::thread::current().id());
        PROBE_BUFFER.with(|_| ());
        if h == 13.0 {
            panic!("probe step of 13 s");
        }
        if h > 1.0 {
            return StepOutcome::Discard {
                reason: format!("probe steps are at most 1 s, not {h} s"),
                last_successful_time: t,
            };
        }
        StepOutcome::Completed
    }
    fn write_state(&self, _w: &mut StateWriter) {}
    fn read_state(&mut self, _r: &mut StateReader<'_>) -> Result<(), StateError> {
        Ok(())
    }
}

#[allow(unused_imports)]
pub use netpocket_fmi::conformance::{callbacks, LogLine, Recorder};

pub fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}

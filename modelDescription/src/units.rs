//! Unit and type definitions of `modelDescription.xml` (FMI 2.0 sections 2.2.2 and 2.2.3).

/// Exponents of the SI base units (and rad) of a unit, plus factor/offset:
/// `value_in_base = factor * value + offset` (FMI 2.0 `BaseUnit`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BaseUnit {
    /// kilogram exponent
    pub kg: i32,
    /// metre exponent
    pub m: i32,
    /// second exponent
    pub s: i32,
    /// ampere exponent
    pub a: i32,
    /// kelvin exponent
    pub k: i32,
    /// mole exponent
    pub mol: i32,
    /// candela exponent
    pub cd: i32,
    /// radian exponent
    pub rad: i32,
    /// factor to the base unit (1 if omitted)
    pub factor: f64,
    /// offset to the base unit (0 if omitted)
    pub offset: f64,
}

/// One `Unit` of `UnitDefinitions`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// Unit name as used in the `unit` attribute of variables, e.g. `N.m` or `kg.m2`.
    pub name: String,
    /// Its expression in SI base units.
    pub base: BaseUnit,
}

impl Unit {
    /// A unit with exponents `[kg, m, s, A, K, mol, cd, rad]`, factor 1 and offset 0.
    pub fn si(name: &str, exponents: [i32; 8]) -> Self {
        let [kg, m, s, a, k, mol, cd, rad] = exponents;
        Unit {
            name: name.to_string(),
            base: BaseUnit {
                kg,
                m,
                s,
                a,
                k,
                mol,
                cd,
                rad,
                factor: 1.0,
                offset: 0.0,
            },
        }
    }

    /// A unit scaled from the SI exponents by `factor` (e.g. `deg` = rad * pi/180).
    pub fn scaled(name: &str, exponents: [i32; 8], factor: f64) -> Self {
        let mut u = Self::si(name, exponents);
        u.base.factor = factor;
        u
    }

    /// The units the NetPocket FMUs use: s, m, m/s, m/s2, kg, kg.m2, N, N.m, rad, rad/s, deg,
    /// Pa, kg/m3, J, N/m, N.s/m, 1/s.
    pub fn standard_set() -> Vec<Unit> {
        vec![
            Unit::si("s", [0, 0, 1, 0, 0, 0, 0, 0]),
            Unit::si("1/s", [0, 0, -1, 0, 0, 0, 0, 0]),
            Unit::si("m", [0, 1, 0, 0, 0, 0, 0, 0]),
            Unit::si("m/s", [0, 1, -1, 0, 0, 0, 0, 0]),
            Unit::si("m/s2", [0, 1, -2, 0, 0, 0, 0, 0]),
            Unit::si("kg", [1, 0, 0, 0, 0, 0, 0, 0]),
            Unit::si("kg.m2", [1, 2, 0, 0, 0, 0, 0, 0]),
            Unit::si("kg/m3", [1, -3, 0, 0, 0, 0, 0, 0]),
            Unit::si("N", [1, 1, -2, 0, 0, 0, 0, 0]),
            Unit::si("N.m", [1, 2, -2, 0, 0, 0, 0, 0]),
            Unit::si("N/m", [1, 0, -2, 0, 0, 0, 0, 0]),
            Unit::si("N.s/m", [1, 0, -1, 0, 0, 0, 0, 0]),
            Unit::si("N.m/rad", [1, 2, -2, 0, 0, 0, 0, -1]),
            Unit::si("N.m.s/rad", [1, 2, -1, 0, 0, 0, 0, -1]),
            Unit::si("Pa", [1, -1, -2, 0, 0, 0, 0, 0]),
            Unit::si("J", [1, 2, -2, 0, 0, 0, 0, 0]),
            Unit::si("rad", [0, 0, 0, 0, 0, 0, 0, 1]),
            Unit::si("rad/s", [0, 0, -1, 0, 0, 0, 0, 1]),
            Unit::scaled(
                "deg",
                [0, 0, 0, 0, 0, 0, 0, 1],
                std::f64::consts::PI / 180.0,
            ),
            Unit::scaled(
                "deg/s",
                [0, 0, -1, 0, 0, 0, 0, 1],
                std::f64::consts::PI / 180.0,
            ),
        ]
    }
}

/// One `SimpleType` of `TypeDefinitions` (Real only: the types the project declares).
#[derive(Debug, Clone, PartialEq)]
pub struct SimpleType {
    /// Type name, referenced by a variable's `declaredType`.
    pub name: String,
    /// Physical quantity, e.g. `Torque`.
    pub quantity: Option<String>,
    /// Unit name (must be declared).
    pub unit: Option<String>,
}

/// One `Category` of `LogCategories`.
#[derive(Debug, Clone, PartialEq)]
pub struct LogCategory {
    /// Category name as passed to the logger and accepted by `fmi2SetDebugLogging`.
    pub name: String,
    /// What it logs.
    pub description: String,
}

/// The log categories the FMI layer itself logs under; every description declares them.
pub const LAYER_LOG_CATEGORIES: [(&str, &str); 6] = [
    (
        "logEvents",
        "Events: mode changes, time events, state (re)stores",
    ),
    ("logStatusWarning", "Messages returned with fmi2Warning"),
    (
        "logStatusDiscard",
        "Messages returned with fmi2Discard (a step that can be retried smaller)",
    ),
    (
        "logStatusError",
        "Messages returned with fmi2Error (always logged)",
    ),
    (
        "logStatusFatal",
        "Messages returned with fmi2Fatal (always logged)",
    ),
    ("logAll", "Every category, the model's own included"),
];

/// `DefaultExperiment` (s).
#[derive(Debug, Clone, PartialEq)]
pub struct DefaultExperiment {
    /// Start time, s.
    pub start_time: f64,
    /// Stop time, s.
    pub stop_time: f64,
    /// Relative tolerance, if any.
    pub tolerance: Option<f64>,
    /// Communication step size, s.
    pub step_size: Option<f64>,
}

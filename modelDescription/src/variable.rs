//! Typed declarations of an FMU's scalar variables (FMI 2.0 section 2.2.7, `ScalarVariable`).
//!
//! A [`ScalarVariable`] carries everything `modelDescription.xml` says about one variable: name,
//! value reference, causality, variability, initial, and its typed attributes (start, unit,
//! min/max, ...). Construct them with the helpers ([`ScalarVariable::real_parameter`],
//! [`ScalarVariable::real_input`], [`ScalarVariable::real_output`], ...) and refine with the
//! chained setters; [`crate::DescriptionBuilder::build`] validates the combination.

use std::fmt;

/// FMI 2.0 value reference (`fmi2ValueReference`, unique per base type).
pub type ValueReference = u32;

/// `causality` attribute: how the variable is visible from outside the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Causality {
    /// Independent parameter, set from outside before or during initialisation.
    Parameter,
    /// Parameter computed by the model from other parameters.
    CalculatedParameter,
    /// Input: set from outside, may change during the simulation.
    Input,
    /// Output: computed by the model, read from outside.
    Output,
    /// Local variable, exposed only for inspection.
    Local,
    /// The independent variable (time).
    Independent,
}

impl Causality {
    /// The attribute value used in `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }

    /// Parses the attribute value of `modelDescription.xml`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "parameter" => Causality::Parameter,
            "calculatedParameter" => Causality::CalculatedParameter,
            "input" => Causality::Input,
            "output" => Causality::Output,
            "local" => Causality::Local,
            "independent" => Causality::Independent,
            _ => return None,
        })
    }
}

/// `variability` attribute: when the value may change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialisation.
    Fixed,
    /// Constant between external events (may be set between steps / in event mode).
    Tunable,
    /// Changes only at events.
    Discrete,
    /// May change at any time.
    Continuous,
}

impl Variability {
    /// The attribute value used in `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }

    /// Parses the attribute value of `modelDescription.xml`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "constant" => Variability::Constant,
            "fixed" => Variability::Fixed,
            "tunable" => Variability::Tunable,
            "discrete" => Variability::Discrete,
            "continuous" => Variability::Continuous,
            _ => return None,
        })
    }
}

/// `initial` attribute: how the start value is interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Initial {
    /// Initialised with the start value.
    Exact,
    /// Start value is an iteration guess.
    Approx,
    /// Computed from other variables (no start value).
    Calculated,
}

impl Initial {
    /// The attribute value used in `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }

    /// Parses the attribute value of `modelDescription.xml`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "exact" => Initial::Exact,
            "approx" => Initial::Approx,
            "calculated" => Initial::Calculated,
            _ => return None,
        })
    }
}

/// The FMI 2.0 base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VarType {
    /// `fmi2Real` (f64).
    Real,
    /// `fmi2Integer` (i32).
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// `fmi2String`.
    String,
}

impl fmt::Display for VarType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        })
    }
}

/// Attributes of a `Real` variable.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RealAttributes {
    /// Start value (required for inputs and for `initial` exact/approx).
    pub start: Option<f64>,
    /// Unit name; must be declared in the description's unit definitions.
    pub unit: Option<String>,
    /// Name of a declared `SimpleType`.
    pub declared_type: Option<String>,
    /// Lower bound (inclusive).
    pub min: Option<f64>,
    /// Upper bound (inclusive).
    pub max: Option<f64>,
    /// Nominal value (for scaling by importers).
    pub nominal: Option<f64>,
    /// 1-based index of the state variable this variable is the time derivative of.
    pub derivative: Option<usize>,
}

/// Attributes of an `Integer` variable.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IntegerAttributes {
    /// Start value.
    pub start: Option<i32>,
    /// Lower bound (inclusive).
    pub min: Option<i32>,
    /// Upper bound (inclusive).
    pub max: Option<i32>,
}

/// The typed part of a scalar variable.
#[derive(Debug, Clone, PartialEq)]
pub enum TypedAttributes {
    /// `<Real .../>`
    Real(RealAttributes),
    /// `<Integer .../>`
    Integer(IntegerAttributes),
    /// `<Boolean start=.../>`
    Boolean {
        /// Start value.
        start: Option<bool>,
    },
    /// `<String start=.../>`
    String {
        /// Start value.
        start: Option<String>,
    },
}

impl TypedAttributes {
    /// The base type.
    pub fn var_type(&self) -> VarType {
        match self {
            TypedAttributes::Real(_) => VarType::Real,
            TypedAttributes::Integer(_) => VarType::Integer,
            TypedAttributes::Boolean { .. } => VarType::Boolean,
            TypedAttributes::String { .. } => VarType::String,
        }
    }

    /// Whether a start value is given.
    pub fn has_start(&self) -> bool {
        match self {
            TypedAttributes::Real(a) => a.start.is_some(),
            TypedAttributes::Integer(a) => a.start.is_some(),
            TypedAttributes::Boolean { start } => start.is_some(),
            TypedAttributes::String { start } => start.is_some(),
        }
    }
}

/// One `ScalarVariable` of `modelDescription.xml`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// Structured name, e.g. `sc.q[1]`.
    pub name: String,
    /// Value reference, unique among the variables of the same base type.
    pub value_reference: ValueReference,
    /// Human-readable description (with the unit in words where helpful).
    pub description: String,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Explicit `initial`; `None` means the FMI 2.0 default for the causality/variability.
    pub initial: Option<Initial>,
    /// Typed attributes.
    pub attributes: TypedAttributes,
}

impl ScalarVariable {
    fn new(
        name: &str,
        vr: ValueReference,
        causality: Causality,
        variability: Variability,
        attributes: TypedAttributes,
        description: &str,
    ) -> Self {
        ScalarVariable {
            name: name.to_string(),
            value_reference: vr,
            description: description.to_string(),
            causality,
            variability,
            initial: None,
            attributes,
        }
    }

    fn real_attrs(start: Option<f64>, unit: &str) -> TypedAttributes {
        TypedAttributes::Real(RealAttributes {
            start,
            unit: (!unit.is_empty()).then(|| unit.to_string()),
            ..RealAttributes::default()
        })
    }

    /// A fixed Real parameter with a start value (`unit` may be empty for a dimensionless one).
    pub fn real_parameter(
        name: &str,
        vr: ValueReference,
        start: f64,
        unit: &str,
        description: &str,
    ) -> Self {
        Self::new(
            name,
            vr,
            Causality::Parameter,
            Variability::Fixed,
            Self::real_attrs(Some(start), unit),
            description,
        )
    }

    /// A continuous Real input with a start value.
    pub fn real_input(
        name: &str,
        vr: ValueReference,
        start: f64,
        unit: &str,
        description: &str,
    ) -> Self {
        Self::new(
            name,
            vr,
            Causality::Input,
            Variability::Continuous,
            Self::real_attrs(Some(start), unit),
            description,
        )
    }

    /// A continuous Real output computed by the model (`initial="calculated"`).
    pub fn real_output(name: &str, vr: ValueReference, unit: &str, description: &str) -> Self {
        Self::new(
            name,
            vr,
            Causality::Output,
            Variability::Continuous,
            Self::real_attrs(None, unit),
            description,
        )
    }

    /// A continuous Real local variable with an exact start value (e.g. a continuous state).
    pub fn real_state(
        name: &str,
        vr: ValueReference,
        start: f64,
        unit: &str,
        description: &str,
    ) -> Self {
        let mut v = Self::new(
            name,
            vr,
            Causality::Local,
            Variability::Continuous,
            Self::real_attrs(Some(start), unit),
            description,
        );
        v.initial = Some(Initial::Exact);
        v
    }

    /// A continuous Real local variable computed by the model (e.g. a state derivative).
    pub fn real_local(name: &str, vr: ValueReference, unit: &str, description: &str) -> Self {
        Self::new(
            name,
            vr,
            Causality::Local,
            Variability::Continuous,
            Self::real_attrs(None, unit),
            description,
        )
    }

    /// A fixed Integer parameter.
    pub fn integer_parameter(
        name: &str,
        vr: ValueReference,
        start: i32,
        description: &str,
    ) -> Self {
        Self::new(
            name,
            vr,
            Causality::Parameter,
            Variability::Fixed,
            TypedAttributes::Integer(IntegerAttributes {
                start: Some(start),
                ..IntegerAttributes::default()
            }),
            description,
        )
    }

    /// A discrete Integer output computed by the model.
    pub fn integer_output(name: &str, vr: ValueReference, description: &str) -> Self {
        Self::new(
            name,
            vr,
            Causality::Output,
            Variability::Discrete,
            TypedAttributes::Integer(IntegerAttributes::default()),
            description,
        )
    }

    /// A fixed Boolean parameter.
    pub fn boolean_parameter(
        name: &str,
        vr: ValueReference,
        start: bool,
        description: &str,
    ) -> Self {
        Self::new(
            name,
            vr,
            Causality::Parameter,
            Variability::Fixed,
            TypedAttributes::Boolean { start: Some(start) },
            description,
        )
    }

    /// A discrete Boolean output computed by the model.
    pub fn boolean_output(name: &str, vr: ValueReference, description: &str) -> Self {
        Self::new(
            name,
            vr,
            Causality::Output,
            Variability::Discrete,
            TypedAttributes::Boolean { start: None },
            description,
        )
    }

    /// A fixed String parameter.
    pub fn string_parameter(
        name: &str,
        vr: ValueReference,
        start: &str,
        description: &str,
    ) -> Self {
        Self::new(
            name,
            vr,
            Causality::Parameter,
            Variability::Fixed,
            TypedAttributes::String {
                start: Some(start.to_string()),
            },
            description,
        )
    }

    /// Any combination, for declarations the helpers do not cover (validated at build).
    pub fn custom(
        name: &str,
        vr: ValueReference,
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
        attributes: TypedAttributes,
        description: &str,
    ) -> Self {
        let mut v = Self::new(name, vr, causality, variability, attributes, description);
        v.initial = initial;
        v
    }

    /// Makes a parameter tunable (settable between steps / in event mode).
    pub fn tunable(mut self) -> Self {
        self.variability = Variability::Tunable;
        self
    }

    /// Sets the variability.
    pub fn with_variability(mut self, variability: Variability) -> Self {
        self.variability = variability;
        self
    }

    /// Sets `initial` explicitly.
    pub fn with_initial(mut self, initial: Initial) -> Self {
        self.initial = Some(initial);
        self
    }

    /// Sets the lower bound (Real or Integer variables; ignored by other types, caught at build).
    pub fn min(mut self, min: f64) -> Self {
        match &mut self.attributes {
            TypedAttributes::Real(a) => a.min = Some(min),
            TypedAttributes::Integer(a) => a.min = Some(min as i32),
            _ => {}
        }
        self
    }

    /// Sets the upper bound (Real or Integer variables).
    pub fn max(mut self, max: f64) -> Self {
        match &mut self.attributes {
            TypedAttributes::Real(a) => a.max = Some(max),
            TypedAttributes::Integer(a) => a.max = Some(max as i32),
            _ => {}
        }
        self
    }

    /// Appends the accepted range to the description, from the declared `min` and `max`
    /// (inclusive, as FMI 2.0 defines them) and the unit: "...; accepted [0.001, 1e4] 1/s",
    /// "accepted >= 0 kg" when only a min is declared. Call it after `min`/`max`, so that the
    /// variable tables generated from the description show the range the FMU enforces.
    pub fn range_in_description(mut self) -> Self {
        let (min, max, unit) = match &self.attributes {
            TypedAttributes::Real(a) => (
                a.min.map(bound_text),
                a.max.map(bound_text),
                a.unit.clone().unwrap_or_default(),
            ),
            TypedAttributes::Integer(a) => (
                a.min.map(|x| x.to_string()),
                a.max.map(|x| x.to_string()),
                String::new(),
            ),
            _ => return self,
        };
        let range = match (min, max) {
            (Some(lo), Some(hi)) => format!("[{lo}, {hi}]"),
            (Some(lo), None) => format!(">= {lo}"),
            (None, Some(hi)) => format!("<= {hi}"),
            (None, None) => return self,
        };
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        self.description = format!("{}; accepted {range}{unit}", self.description);
        self
    }

    /// Sets the nominal value of a Real variable.
    pub fn nominal(mut self, nominal: f64) -> Self {
        if let TypedAttributes::Real(a) = &mut self.attributes {
            a.nominal = Some(nominal);
        }
        self
    }

    /// Sets the declared type of a Real variable.
    pub fn declared_type(mut self, type_name: &str) -> Self {
        if let TypedAttributes::Real(a) = &mut self.attributes {
            a.declared_type = Some(type_name.to_string());
        }
        self
    }

    /// The base type.
    pub fn var_type(&self) -> VarType {
        self.attributes.var_type()
    }

    /// The effective `initial`: the explicit one, or the FMI 2.0 default (None where `initial`
    /// is not allowed: inputs and the independent variable).
    pub fn effective_initial(&self) -> Option<Initial> {
        self.initial
            .or_else(|| default_initial(self.causality, self.variability))
    }

    /// The Real attributes, if this is a Real variable.
    pub fn real(&self) -> Option<&RealAttributes> {
        match &self.attributes {
            TypedAttributes::Real(a) => Some(a),
            _ => None,
        }
    }
}

/// Whether a causality/variability combination is legal (FMI 2.0, section 2.2.7 table).
pub fn combination_is_legal(c: Causality, v: Variability) -> bool {
    use Causality as C;
    use Variability as V;
    matches!(
        (c, v),
        (C::Output | C::Local, V::Constant)
            | (
                C::Parameter | C::CalculatedParameter | C::Local,
                V::Fixed | V::Tunable
            )
            | (C::Input | C::Output | C::Local, V::Discrete | V::Continuous)
            | (C::Independent, V::Continuous)
    )
}

/// The `initial` values allowed for a legal causality/variability combination (FMI 2.0,
/// section 2.2.7, second table). Empty: `initial` must not be given.
pub fn allowed_initials(c: Causality, v: Variability) -> &'static [Initial] {
    use Causality as C;
    use Initial as I;
    use Variability as V;
    match (c, v) {
        (C::Output | C::Local, V::Constant) => &[I::Exact],
        (C::Parameter, V::Fixed | V::Tunable) => &[I::Exact],
        (C::CalculatedParameter, V::Fixed | V::Tunable) => &[I::Calculated, I::Approx],
        (C::Local, V::Fixed | V::Tunable) => &[I::Calculated, I::Approx],
        (C::Output | C::Local, V::Discrete | V::Continuous) => {
            &[I::Calculated, I::Exact, I::Approx]
        }
        _ => &[],
    }
}

/// The default `initial` of a legal combination (first entry of [`allowed_initials`]).
pub fn default_initial(c: Causality, v: Variability) -> Option<Initial> {
    allowed_initials(c, v).first().copied()
}

/// Checks a structured name (FMI 2.0 section 2.2.9, `variableNamingConvention="structured"`):
/// dot-separated identifiers `[A-Za-z_][A-Za-z0-9_]*`, each optionally followed by array
/// subscripts `[n]` or `[n,m]` with unsigned integers. `der(x)` is also accepted.
pub fn is_structured_name(name: &str) -> bool {
    if let Some(inner) = name.strip_prefix("der(").and_then(|s| s.strip_suffix(')')) {
        let (base, order_ok) = match inner.rsplit_once(',') {
            Some((b, o)) => (b, o.trim().parse::<u32>().is_ok()),
            None => (inner, true),
        };
        return order_ok && is_structured_name(base);
    }
    if name.is_empty() {
        return false;
    }
    name.split('.').all(|part| {
        let (ident, rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let mut chars = ident.chars();
        let first_ok = chars
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
        if !first_ok || !chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return false;
        }
        let mut rest = rest;
        while !rest.is_empty() {
            let Some(close) = rest.find(']') else {
                return false;
            };
            if !rest.starts_with('[') {
                return false;
            }
            let inside = &rest[1..close];
            if inside.is_empty()
                || !inside
                    .split(',')
                    .all(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
            {
                return false;
            }
            rest = &rest[close + 1..];
        }
        true
    })
}

/// A bound as the variable tables print it: plain decimals between 1e-3 and 1e5, else
/// exponent form (`1e-6`, `2.5e9`).
pub fn bound_text(x: f64) -> String {
    let a = x.abs();
    if x == x.trunc() && a < 1e5 || (1e-3..1e5).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The range a generated variable table shows is the declared min and max, inclusive,
    /// with the unit; an Integer bound is printed exactly.
    #[test]
    fn the_accepted_range_is_appended_to_the_description() {
        let v = ScalarVariable::real_parameter("m", 0, 1.0, "kg", "mass")
            .min(1e-3)
            .max(1e6)
            .range_in_description();
        assert_eq!(v.description, "mass; accepted [0.001, 1e6] kg");
        let v = ScalarVariable::integer_parameter("n", 1, 3, "count")
            .min(0.0)
            .max(f64::from(i32::MAX))
            .range_in_description();
        assert_eq!(v.description, "count; accepted [0, 2147483647]");
        let v = ScalarVariable::real_parameter("x", 2, 0.0, "", "x")
            .min(-5.0)
            .range_in_description();
        assert_eq!(v.description, "x; accepted >= -5");
    }

    #[test]
    fn structured_names() {
        for ok in [
            "sc.q[1]",
            "torque[3]",
            "a_b.c2[1,2]",
            "h",
            "der(x)",
            "der(sc.w[1],2)",
        ] {
            assert!(is_structured_name(ok), "{ok}");
        }
        for bad in [
            "", "1a", "a..b", "a[", "a[x]", "a[]", "a b", "a.[1]", "a[1]b",
        ] {
            assert!(!is_structured_name(bad), "{bad}");
        }
    }

    #[test]
    fn combination_table_counts() {
        // FMI 2.0 table: 5 variabilities x 6 causalities = 30 cells, 15 of them legal (cases 2..16).
        let cs = [
            Causality::Parameter,
            Causality::CalculatedParameter,
            Causality::Input,
            Causality::Output,
            Causality::Local,
            Causality::Independent,
        ];
        let vs = [
            Variability::Constant,
            Variability::Fixed,
            Variability::Tunable,
            Variability::Discrete,
            Variability::Continuous,
        ];
        let legal = cs
            .iter()
            .flat_map(|c| vs.iter().map(move |v| (*c, *v)))
            .filter(|(c, v)| combination_is_legal(*c, *v))
            .count();
        assert_eq!(legal, 15);
        assert_eq!(
            default_initial(Causality::Output, Variability::Continuous),
            Some(Initial::Calculated)
        );
        assert_eq!(
            default_initial(Causality::Input, Variability::Continuous),
            None
        );
    }
}

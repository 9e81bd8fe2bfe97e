//! The whole description of one FMU: header, capabilities, units, types, log categories,
//! default experiment, variables and model structure; built and validated by
//! [`DescriptionBuilder`] so that an illegal declaration fails a unit test, not the importer.
//!
//! Rules checked at [`DescriptionBuilder::build`] (FMI 2.0 sections 2.2.1-2.2.8):
//! unique names and structured names, value references unique per base type, legal
//! causality/variability combinations, legal `initial`, start required (inputs, `initial`
//! exact/approx) or forbidden (`initial` calculated, independent), `min <= start <= max`,
//! finite starts, units and declared types defined, dependencies naming inputs or states,
//! continuous states and their derivatives consistent, at least one interface.

use std::collections::HashMap;
use std::fmt;

use crate::units::{DefaultExperiment, LogCategory, SimpleType, Unit, LAYER_LOG_CATEGORIES};
use crate::variable::{
    allowed_initials, combination_is_legal, is_structured_name, Causality, Initial, ScalarVariable,
    TypedAttributes, ValueReference, VarType, Variability,
};

/// The `generationTool` attribute written into every description.
pub const GENERATION_TOOL: &str = concat!("netpocket-fmi ", env!("CARGO_PKG_VERSION"));

/// Capability flags of the `CoSimulation` element.
#[derive(Debug, Clone, PartialEq)]
pub struct CoSimulationCaps {
    /// The `modelIdentifier` (shared library name).
    pub model_identifier: String,
    /// `canHandleVariableCommunicationStepSize`.
    pub can_handle_variable_communication_step_size: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
}

/// Capability flags of the `ModelExchange` element.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelExchangeCaps {
    /// The `modelIdentifier` (shared library name).
    pub model_identifier: String,
    /// `completedIntegratorStepNotNeeded`.
    pub completed_integrator_step_not_needed: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
}

/// One `Unknown` of `ModelStructure`: a 1-based variable index and its dependencies
/// (`None`: depends on everything; `Some(vec![])`: depends on nothing).
#[derive(Debug, Clone, PartialEq)]
pub struct Unknown {
    /// 1-based index into `ModelVariables`.
    pub index: usize,
    /// 1-based indices of the variables it depends on.
    pub dependencies: Option<Vec<usize>>,
}

/// `ModelStructure`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelStructure {
    /// All outputs, in index order.
    pub outputs: Vec<Unknown>,
    /// State derivatives (model exchange), in state order.
    pub derivatives: Vec<Unknown>,
    /// Initial unknowns, in index order.
    pub initial_unknowns: Vec<Unknown>,
}

/// A validated FMU description. Build with [`ModelDescription::builder`]; write with
/// [`ModelDescription::to_xml`]; read back with [`ModelDescription::from_xml`].
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// `modelName`.
    pub model_name: String,
    /// `guid`, derived from the content (see [`crate::guid`]).
    pub guid: String,
    /// `description`.
    pub description: String,
    /// `author`.
    pub author: String,
    /// `version`.
    pub version: String,
    /// `license`.
    pub license: String,
    /// `generationTool`.
    pub generation_tool: String,
    /// `numberOfEventIndicators`.
    pub number_of_event_indicators: usize,
    /// The `ModelExchange` element, if the FMU supports model exchange.
    pub model_exchange: Option<ModelExchangeCaps>,
    /// The `CoSimulation` element (every NetPocket FMU has one).
    pub co_simulation: Option<CoSimulationCaps>,
    /// `UnitDefinitions`.
    pub units: Vec<Unit>,
    /// `TypeDefinitions`.
    pub types: Vec<SimpleType>,
    /// `LogCategories` (the layer's own first).
    pub log_categories: Vec<LogCategory>,
    /// `DefaultExperiment`.
    pub default_experiment: Option<DefaultExperiment>,
    /// `ModelVariables`, in index order (index = position + 1).
    pub variables: Vec<ScalarVariable>,
    /// `ModelStructure`.
    pub model_structure: ModelStructure,
    lookup: HashMap<(VarType, ValueReference), usize>,
}

/// A declaration that breaks an FMI 2.0 rule, naming the variable (or element) and the rule.
#[derive(Debug, Clone, PartialEq)]
pub struct DescriptionError(pub String);

impl fmt::Display for DescriptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid model description: {}", self.0)
    }
}

impl std::error::Error for DescriptionError {}

fn err<T>(msg: impl Into<String>) -> Result<T, DescriptionError> {
    Err(DescriptionError(msg.into()))
}

impl ModelDescription {
    /// Starts a description of the model `model_name` whose shared library is
    /// `model_identifier` (a C identifier; the `.so` is `<model_identifier>.so`).
    pub fn builder(model_name: &str, model_identifier: &str) -> DescriptionBuilder {
        DescriptionBuilder::new(model_name, model_identifier)
    }

    /// The variable with a value reference of a base type, and its 1-based index.
    pub fn variable(&self, t: VarType, vr: ValueReference) -> Option<(usize, &ScalarVariable)> {
        self.lookup
            .get(&(t, vr))
            .map(|&i| (i + 1, &self.variables[i]))
    }

    /// The variable of that name.
    pub fn variable_by_name(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// Number of continuous states (= number of `Derivatives` entries).
    pub fn number_of_continuous_states(&self) -> usize {
        self.model_structure.derivatives.len()
    }

    /// The `modelIdentifier` (from the co-simulation element, else model exchange).
    pub fn model_identifier(&self) -> &str {
        self.co_simulation
            .as_ref()
            .map(|c| c.model_identifier.as_str())
            .or(self
                .model_exchange
                .as_ref()
                .map(|m| m.model_identifier.as_str()))
            .unwrap_or("")
    }

    pub(crate) fn rebuild_lookup(&mut self) {
        self.lookup = self
            .variables
            .iter()
            .enumerate()
            .map(|(i, v)| ((v.var_type(), v.value_reference), i))
            .collect();
    }

    /// Assembles a description from parts (used by the XML reader); computes the lookup table.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_parts(
        header: [String; 7],
        number_of_event_indicators: usize,
        model_exchange: Option<ModelExchangeCaps>,
        co_simulation: Option<CoSimulationCaps>,
        units: Vec<Unit>,
        types: Vec<SimpleType>,
        log_categories: Vec<LogCategory>,
        default_experiment: Option<DefaultExperiment>,
        variables: Vec<ScalarVariable>,
        model_structure: ModelStructure,
    ) -> Self {
        let [model_name, guid, description, author, version, license, generation_tool] = header;
        let mut d = ModelDescription {
            model_name,
            guid,
            description,
            author,
            version,
            license,
            generation_tool,
            number_of_event_indicators,
            model_exchange,
            co_simulation,
            units,
            types,
            log_categories,
            default_experiment,
            variables,
            model_structure,
            lookup: HashMap::new(),
        };
        d.rebuild_lookup();
        d
    }
}

/// Builds and validates a [`ModelDescription`].
#[derive(Debug, Clone)]
pub struct DescriptionBuilder {
    model_name: String,
    model_identifier: String,
    description: String,
    author: String,
    version: String,
    license: String,
    co_simulation: bool,
    model_exchange: bool,
    can_handle_variable_step: bool,
    number_of_event_indicators: usize,
    units: Vec<Unit>,
    types: Vec<SimpleType>,
    extra_log_categories: Vec<LogCategory>,
    default_experiment: Option<DefaultExperiment>,
    variables: Vec<ScalarVariable>,
    output_dependencies: Vec<(String, Vec<String>)>,
    states: Vec<(String, String)>,
}

impl DescriptionBuilder {
    fn new(model_name: &str, model_identifier: &str) -> Self {
        DescriptionBuilder {
            model_name: model_name.to_string(),
            model_identifier: model_identifier.to_string(),
            description: String::new(),
            author: "NetPocket developers".to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            license: "MIT OR Apache-2.0".to_string(),
            co_simulation: true,
            model_exchange: false,
            can_handle_variable_step: true,
            number_of_event_indicators: 0,
            units: Unit::standard_set(),
            types: Vec::new(),
            extra_log_categories: Vec::new(),
            default_experiment: None,
            variables: Vec::new(),
            output_dependencies: Vec::new(),
            states: Vec::new(),
        }
    }

    /// Sets the `description` attribute.
    pub fn description(mut self, text: &str) -> Self {
        self.description = text.to_string();
        self
    }

    /// Sets the `author` attribute.
    pub fn author(mut self, text: &str) -> Self {
        self.author = text.to_string();
        self
    }

    /// Sets the `version` attribute.
    pub fn version(mut self, text: &str) -> Self {
        self.version = text.to_string();
        self
    }

    /// Sets the `license` attribute.
    pub fn license(mut self, text: &str) -> Self {
        self.license = text.to_string();
        self
    }

    /// Declares (or removes) the model-exchange interface.
    pub fn model_exchange(mut self, on: bool) -> Self {
        self.model_exchange = on;
        self
    }

    /// Declares (or removes) the co-simulation interface.
    pub fn co_simulation(mut self, on: bool) -> Self {
        self.co_simulation = on;
        self
    }

    /// `numberOfEventIndicators` (model exchange).
    pub fn event_indicators(mut self, n: usize) -> Self {
        self.number_of_event_indicators = n;
        self
    }

    /// Sets `DefaultExperiment` (start, stop, communication step; s).
    pub fn default_experiment(mut self, start: f64, stop: f64, step: f64) -> Self {
        self.default_experiment = Some(DefaultExperiment {
            start_time: start,
            stop_time: stop,
            tolerance: None,
            step_size: Some(step),
        });
        self
    }

    /// Adds a unit definition (beside [`Unit::standard_set`], declared by default).
    pub fn unit(mut self, unit: Unit) -> Self {
        self.units.retain(|u| u.name != unit.name);
        self.units.push(unit);
        self
    }

    /// Adds a Real `SimpleType`.
    pub fn real_type(mut self, name: &str, quantity: &str, unit: &str) -> Self {
        self.types.push(SimpleType {
            name: name.to_string(),
            quantity: (!quantity.is_empty()).then(|| quantity.to_string()),
            unit: (!unit.is_empty()).then(|| unit.to_string()),
        });
        self
    }

    /// Adds a model-specific log category (the layer's are always declared).
    pub fn log_category(mut self, name: &str, description: &str) -> Self {
        self.extra_log_categories.push(LogCategory {
            name: name.to_string(),
            description: description.to_string(),
        });
        self
    }

    /// Adds a variable (index = order of addition).
    pub fn variable(mut self, v: ScalarVariable) -> Self {
        self.variables.push(v);
        self
    }

    /// Adds variables.
    pub fn variables(mut self, vs: impl IntoIterator<Item = ScalarVariable>) -> Self {
        self.variables.extend(vs);
        self
    }

    /// Declares what an output depends on (names of inputs or continuous states); outputs
    /// without a declaration depend on everything.
    pub fn output_dependencies(mut self, output: &str, depends_on: &[&str]) -> Self {
        self.output_dependencies.push((
            output.to_string(),
            depends_on.iter().map(|s| s.to_string()).collect(),
        ));
        self
    }

    /// Declares a continuous state (model exchange) and its derivative variable, by name.
    pub fn continuous_state(mut self, state: &str, derivative: &str) -> Self {
        self.states
            .push((state.to_string(), derivative.to_string()));
        self
    }

    /// Validates every declaration and builds the description, with its content guid.
    pub fn build(self) -> Result<ModelDescription, DescriptionError> {
        if !self.co_simulation && !self.model_exchange {
            return err("neither CoSimulation nor ModelExchange is declared");
        }
        if !is_c_identifier(&self.model_identifier) {
            return err(format!(
                "modelIdentifier '{}' is not a C identifier",
                self.model_identifier
            ));
        }
        if self.model_name.is_empty() {
            return err("modelName is empty");
        }
        if let Some(e) = &self.default_experiment {
            let ok_step = e.step_size.is_none_or(|h| h.is_finite() && h > 0.0);
            if !(e.start_time.is_finite()
                && e.stop_time.is_finite()
                && e.stop_time > e.start_time
                && ok_step)
            {
                return err(format!(
                    "DefaultExperiment start {} stop {} step {:?}: need finite start < stop and step > 0",
                    e.start_time, e.stop_time, e.step_size
                ));
            }
        }
        // Units and types.
        let mut unit_names = std::collections::HashSet::new();
        for u in &self.units {
            if !unit_names.insert(u.name.as_str()) {
                return err(format!("unit '{}' declared twice", u.name));
            }
        }
        let mut type_names = std::collections::HashSet::new();
        for t in &self.types {
            if !type_names.insert(t.name.as_str()) {
                return err(format!("type '{}' declared twice", t.name));
            }
            if let Some(u) = &t.unit {
                if !unit_names.contains(u.as_str()) {
                    return err(format!("type '{}': unit '{}' is not declared", t.name, u));
                }
            }
        }
        // Log categories.
        let mut log_categories: Vec<LogCategory> = LAYER_LOG_CATEGORIES
            .iter()
            .map(|(n, d)| LogCategory {
                name: n.to_string(),
                description: d.to_string(),
            })
            .collect();
        for c in &self.extra_log_categories {
            if log_categories.iter().any(|l| l.name == c.name) {
                return err(format!("log category '{}' declared twice", c.name));
            }
            log_categories.push(c.clone());
        }

        // Variables.
        let mut variables = self.variables;
        let mut by_name: HashMap<String, usize> = HashMap::new();
        let mut by_vr: HashMap<(VarType, ValueReference), usize> = HashMap::new();
        for (i, v) in variables.iter().enumerate() {
            if !is_structured_name(&v.name) {
                return err(format!(
                    "variable '{}': not a structured name (variableNamingConvention=\"structured\")",
                    v.name
                ));
            }
            if by_name.insert(v.name.clone(), i).is_some() {
                return err(format!("variable '{}' declared twice", v.name));
            }
            if let Some(j) = by_vr.insert((v.var_type(), v.value_reference), i) {
                return err(format!(
                    "variable '{}': {} value reference {} already used by '{}'",
                    v.name,
                    v.var_type(),
                    v.value_reference,
                    variables[j].name
                ));
            }
            validate_variable(v, &unit_names, &type_names)?;
        }
        // Continuous states and derivatives.
        let mut derivatives = Vec::new();
        for (state, der) in &self.states {
            let Some(&si) = by_name.get(state) else {
                return err(format!(
                    "continuous state '{state}' is not a declared variable"
                ));
            };
            let Some(&di) = by_name.get(der) else {
                return err(format!(
                    "derivative '{der}' of state '{state}' is not a declared variable"
                ));
            };
            for (idx, role) in [(si, "continuous state"), (di, "state derivative")] {
                let v = &variables[idx];
                if v.var_type() != VarType::Real || v.variability != Variability::Continuous {
                    return err(format!(
                        "{role} '{}' must be a continuous Real variable",
                        v.name
                    ));
                }
            }
            if let TypedAttributes::Real(a) = &mut variables[di].attributes {
                if a.derivative.is_some_and(|d| d != si + 1) {
                    return err(format!("'{der}' is declared the derivative of two states"));
                }
                a.derivative = Some(si + 1);
            }
            derivatives.push(Unknown {
                index: di + 1,
                dependencies: None,
            });
        }
        if !self.states.is_empty() && !self.model_exchange {
            return err("continuous states declared without the ModelExchange interface");
        }
        let state_indices: Vec<usize> = self
            .states
            .iter()
            .map(|(s, _)| by_name[s.as_str()] + 1)
            .collect();
        // Outputs and dependencies.
        let mut outputs = Vec::new();
        for (i, v) in variables.iter().enumerate() {
            if v.causality == Causality::Output {
                outputs.push(Unknown {
                    index: i + 1,
                    dependencies: None,
                });
            }
        }
        for (out, deps) in &self.output_dependencies {
            let Some(&oi) = by_name.get(out) else {
                return err(format!(
                    "output_dependencies: '{out}' is not a declared variable"
                ));
            };
            let Some(unknown) = outputs.iter_mut().find(|u| u.index == oi + 1) else {
                return err(format!("output_dependencies: '{out}' is not an output"));
            };
            let mut idx = Vec::new();
            for d in deps {
                let Some(&di) = by_name.get(d) else {
                    return err(format!(
                        "output '{out}' depends on undeclared variable '{d}'"
                    ));
                };
                let is_input = variables[di].causality == Causality::Input;
                if !is_input && !state_indices.contains(&(di + 1)) {
                    return err(format!(
                        "output '{out}' depends on '{d}', which is neither an input nor a continuous state"
                    ));
                }
                idx.push(di + 1);
            }
            idx.sort_unstable();
            idx.dedup();
            unknown.dependencies = Some(idx);
        }
        // Initial unknowns (FMI 2.0 section 2.2.8): outputs with initial approx/calculated,
        // calculated parameters, and (ME) states and derivatives with initial approx/calculated.
        let mut initial_unknowns = Vec::new();
        let derivative_indices: Vec<usize> = derivatives.iter().map(|u| u.index).collect();
        for (i, v) in variables.iter().enumerate() {
            let ini = v.effective_initial();
            let not_exact = matches!(ini, Some(Initial::Approx | Initial::Calculated));
            let listed = (v.causality == Causality::Output && not_exact)
                || v.causality == Causality::CalculatedParameter
                || ((state_indices.contains(&(i + 1)) || derivative_indices.contains(&(i + 1)))
                    && not_exact);
            if listed {
                initial_unknowns.push(Unknown {
                    index: i + 1,
                    dependencies: None,
                });
            }
        }
        let model_exchange = self.model_exchange.then(|| ModelExchangeCaps {
            model_identifier: self.model_identifier.clone(),
            completed_integrator_step_not_needed: false,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
        });
        let co_simulation = self.co_simulation.then(|| CoSimulationCaps {
            model_identifier: self.model_identifier.clone(),
            can_handle_variable_communication_step_size: self.can_handle_variable_step,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
        });
        let mut d = ModelDescription::from_parts(
            [
                self.model_name,
                String::new(),
                self.description,
                self.author,
                self.version,
                self.license,
                GENERATION_TOOL.to_string(),
            ],
            self.number_of_event_indicators,
            model_exchange,
            co_simulation,
            self.units,
            self.types,
            log_categories,
            self.default_experiment,
            variables,
            ModelStructure {
                outputs,
                derivatives,
                initial_unknowns,
            },
        );
        d.guid = crate::guid::content_guid(&d);
        Ok(d)
    }
}

fn is_c_identifier(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

fn validate_variable(
    v: &ScalarVariable,
    units: &std::collections::HashSet<&str>,
    types: &std::collections::HashSet<&str>,
) -> Result<(), DescriptionError> {
    let name = &v.name;
    if !combination_is_legal(v.causality, v.variability) {
        return err(format!(
            "variable '{name}': causality '{}' with variability '{}' is not allowed (FMI 2.0 table 2.2.7)",
            v.causality.as_str(),
            v.variability.as_str()
        ));
    }
    if v.var_type() != VarType::Real && v.variability == Variability::Continuous {
        return err(format!(
            "variable '{name}': only Real variables may be continuous ({} is discrete at most)",
            v.var_type()
        ));
    }
    let allowed = allowed_initials(v.causality, v.variability);
    if let Some(ini) = v.initial {
        if !allowed.contains(&ini) {
            return err(format!(
                "variable '{name}': initial '{}' is not allowed for causality '{}' and variability '{}'",
                ini.as_str(),
                v.causality.as_str(),
                v.variability.as_str()
            ));
        }
    }
    let has_start = v.attributes.has_start();
    let needs_start = v.causality == Causality::Input
        || matches!(
            v.effective_initial(),
            Some(Initial::Exact | Initial::Approx)
        );
    let forbids_start =
        v.causality == Causality::Independent || v.effective_initial() == Some(Initial::Calculated);
    if needs_start && !has_start {
        return err(format!(
            "variable '{name}': a start value is required (causality '{}', initial {:?})",
            v.causality.as_str(),
            v.effective_initial().map(Initial::as_str)
        ));
    }
    if forbids_start && has_start {
        return err(format!(
            "variable '{name}': a start value is not allowed (causality '{}', initial {:?})",
            v.causality.as_str(),
            v.effective_initial().map(Initial::as_str)
        ));
    }
    match &v.attributes {
        TypedAttributes::Real(a) => {
            for (what, x) in [
                ("start", a.start),
                ("min", a.min),
                ("max", a.max),
                ("nominal", a.nominal),
            ] {
                if x.is_some_and(|x| !x.is_finite()) {
                    return err(format!("variable '{name}': {what} is not finite"));
                }
            }
            if let (Some(lo), Some(hi)) = (a.min, a.max) {
                if lo > hi {
                    return err(format!("variable '{name}': min {lo} > max {hi}"));
                }
            }
            if let Some(s) = a.start {
                if a.min.is_some_and(|lo| s < lo) || a.max.is_some_and(|hi| s > hi) {
                    return err(format!(
                        "variable '{name}': start {s} outside [min {:?}, max {:?}]",
                        a.min, a.max
                    ));
                }
            }
            if a.nominal.is_some_and(|n| n <= 0.0) {
                return err(format!("variable '{name}': nominal must be > 0"));
            }
            if let Some(u) = &a.unit {
                if !units.contains(u.as_str()) {
                    return err(format!(
                        "variable '{name}': unit '{u}' is not declared in UnitDefinitions"
                    ));
                }
            }
            if let Some(t) = &a.declared_type {
                if !types.contains(t.as_str()) {
                    return err(format!(
                        "variable '{name}': declaredType '{t}' is not declared in TypeDefinitions"
                    ));
                }
            }
            if v.causality == Causality::Independent && a.unit.is_none() {
                return err(format!("independent variable '{name}' needs a unit (s)"));
            }
        }
        TypedAttributes::Integer(a) => {
            if let (Some(lo), Some(hi)) = (a.min, a.max) {
                if lo > hi {
                    return err(format!("variable '{name}': min {lo} > max {hi}"));
                }
            }
            if let Some(s) = a.start {
                if a.min.is_some_and(|lo| s < lo) || a.max.is_some_and(|hi| s > hi) {
                    return err(format!(
                        "variable '{name}': start {s} outside [min {:?}, max {:?}]",
                        a.min, a.max
                    ));
                }
            }
        }
        TypedAttributes::Boolean { .. } | TypedAttributes::String { .. } => {}
    }
    if v.causality == Causality::Independent && v.var_type() != VarType::Real {
        return err(format!("independent variable '{name}' must be Real"));
    }
    Ok(())
}

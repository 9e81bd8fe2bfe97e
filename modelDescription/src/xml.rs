//! `modelDescription.xml` (FMI 2.0 section 2.2) written and read back with quick-xml.
//!
//! [`write_xml`] emits the elements in the schema's order: `ModelExchange`, `CoSimulation`,
//! `UnitDefinitions`, `TypeDefinitions`, `LogCategories`, `DefaultExperiment`,
//! `ModelVariables`, `ModelStructure` (`Outputs`, `Derivatives`, `InitialUnknowns`).
//! [`ModelDescription::from_xml`] parses that back into an equal description.

use std::fmt;

use quick_xml::events::{BytesDecl, Event};
use quick_xml::{Reader, Writer, XmlVersion};

use crate::description::{
    CoSimulationCaps, ModelDescription, ModelExchangeCaps, ModelStructure, Unknown,
};
use crate::units::{BaseUnit, DefaultExperiment, LogCategory, SimpleType, Unit};
use crate::variable::{
    Causality, Initial, IntegerAttributes, RealAttributes, ScalarVariable, TypedAttributes,
    Variability,
};

/// Formats an f64 so that it parses back to the same bits (shortest round-trip form).
pub fn fmt_real(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e15).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn b(x: bool) -> &'static str {
    if x {
        "true"
    } else {
        "false"
    }
}

fn deps_attr(d: &Option<Vec<usize>>) -> Option<String> {
    d.as_ref().map(|v| {
        v.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    })
}

type Attrs = Vec<(String, String)>;

fn elem(w: &mut Writer<Vec<u8>>, name: &str, attrs: &Attrs) -> std::io::Result<()> {
    let mut e = w.create_element(name);
    for (k, v) in attrs {
        e = e.with_attribute((k.as_str(), v.as_str()));
    }
    e.write_empty()?;
    Ok(())
}

fn a(k: &str, v: impl Into<String>) -> (String, String) {
    (k.to_string(), v.into())
}

fn unknowns(w: &mut Writer<Vec<u8>>, tag: &str, list: &[Unknown]) -> std::io::Result<()> {
    if list.is_empty() {
        return Ok(());
    }
    w.create_element(tag).write_inner_content(|w| {
        for u in list {
            let mut at = vec![a("index", u.index.to_string())];
            if let Some(d) = deps_attr(&u.dependencies) {
                at.push(a("dependencies", d));
            }
            elem(w, "Unknown", &at)?;
        }
        Ok(())
    })?;
    Ok(())
}

/// Writes `modelDescription.xml` for `d` with the given guid (the guid field of `d` is not
/// used, so the content guid can be computed with an empty one).
pub fn write_xml(d: &ModelDescription, guid: &str) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    write_into(&mut w, d, guid).expect("writing XML into a Vec<u8> cannot fail");
    let mut s = String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8");
    s.push('\n');
    s
}

fn write_into(w: &mut Writer<Vec<u8>>, d: &ModelDescription, guid: &str) -> std::io::Result<()> {
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let mut root = w.create_element("fmiModelDescription");
    let header = [
        ("fmiVersion", "2.0".to_string()),
        ("modelName", d.model_name.clone()),
        ("guid", guid.to_string()),
        ("description", d.description.clone()),
        ("author", d.author.clone()),
        ("version", d.version.clone()),
        ("license", d.license.clone()),
        ("generationTool", d.generation_tool.clone()),
        ("variableNamingConvention", "structured".to_string()),
        (
            "numberOfEventIndicators",
            d.number_of_event_indicators.to_string(),
        ),
    ];
    for (k, v) in &header {
        root = root.with_attribute((*k, v.as_str()));
    }
    root.write_inner_content(|w| {
        if let Some(me) = &d.model_exchange {
            elem(
                w,
                "ModelExchange",
                &vec![
                    a("modelIdentifier", me.model_identifier.clone()),
                    a("needsExecutionTool", "false"),
                    a(
                        "completedIntegratorStepNotNeeded",
                        b(me.completed_integrator_step_not_needed),
                    ),
                    a("canBeInstantiatedOnlyOncePerProcess", "false"),
                    a("canNotUseMemoryManagementFunctions", "true"),
                    a("canGetAndSetFMUstate", b(me.can_get_and_set_fmu_state)),
                    a("canSerializeFMUstate", b(me.can_serialize_fmu_state)),
                    a("providesDirectionalDerivative", "false"),
                ],
            )?;
        }
        if let Some(cs) = &d.co_simulation {
            elem(
                w,
                "CoSimulation",
                &vec![
                    a("modelIdentifier", cs.model_identifier.clone()),
                    a("needsExecutionTool", "false"),
                    a(
                        "canHandleVariableCommunicationStepSize",
                        b(cs.can_handle_variable_communication_step_size),
                    ),
                    a("canInterpolateInputs", "false"),
                    a("maxOutputDerivativeOrder", "0"),
                    a("canRunAsynchronuously", "false"),
                    a("canBeInstantiatedOnlyOncePerProcess", "false"),
                    a("canNotUseMemoryManagementFunctions", "true"),
                    a("canGetAndSetFMUstate", b(cs.can_get_and_set_fmu_state)),
                    a("canSerializeFMUstate", b(cs.can_serialize_fmu_state)),
                    a("providesDirectionalDerivative", "false"),
                ],
            )?;
        }
        if !d.units.is_empty() {
            w.create_element("UnitDefinitions")
                .write_inner_content(|w| {
                    for u in &d.units {
                        w.create_element("Unit")
                            .with_attribute(("name", u.name.as_str()))
                            .write_inner_content(|w| {
                                let bu = &u.base;
                                let mut at = Attrs::new();
                                for (k, v) in [
                                    ("kg", bu.kg),
                                    ("m", bu.m),
                                    ("s", bu.s),
                                    ("A", bu.a),
                                    ("K", bu.k),
                                    ("mol", bu.mol),
                                    ("cd", bu.cd),
                                    ("rad", bu.rad),
                                ] {
                                    if v != 0 {
                                        at.push(a(k, v.to_string()));
                                    }
                                }
                                if bu.factor != 1.0 {
                                    at.push(a("factor", fmt_real(bu.factor)));
                                }
                                if bu.offset != 0.0 {
                                    at.push(a("offset", fmt_real(bu.offset)));
                                }
                                elem(w, "BaseUnit", &at)
                            })?;
                    }
                    Ok(())
                })?;
        }
        if !d.types.is_empty() {
            w.create_element("TypeDefinitions")
                .write_inner_content(|w| {
                    for t in &d.types {
                        w.create_element("SimpleType")
                            .with_attribute(("name", t.name.as_str()))
                            .write_inner_content(|w| {
                                let mut at = Attrs::new();
                                if let Some(q) = &t.quantity {
                                    at.push(a("quantity", q.clone()));
                                }
                                if let Some(u) = &t.unit {
                                    at.push(a("unit", u.clone()));
                                }
                                elem(w, "Real", &at)
                            })?;
                    }
                    Ok(())
                })?;
        }
        if !d.log_categories.is_empty() {
            w.create_element("LogCategories").write_inner_content(|w| {
                for c in &d.log_categories {
                    elem(
                        w,
                        "Category",
                        &vec![
                            a("name", c.name.clone()),
                            a("description", c.description.clone()),
                        ],
                    )?;
                }
                Ok(())
            })?;
        }
        if let Some(e) = &d.default_experiment {
            let mut at = vec![
                a("startTime", fmt_real(e.start_time)),
                a("stopTime", fmt_real(e.stop_time)),
            ];
            if let Some(t) = e.tolerance {
                at.push(a("tolerance", fmt_real(t)));
            }
            if let Some(h) = e.step_size {
                at.push(a("stepSize", fmt_real(h)));
            }
            elem(w, "DefaultExperiment", &at)?;
        }
        w.create_element("ModelVariables")
            .write_inner_content(|w| {
                for (i, v) in d.variables.iter().enumerate() {
                    write_variable(w, i + 1, v)?;
                }
                Ok(())
            })?;
        let ms = &d.model_structure;
        let structure = w.create_element("ModelStructure");
        if ms.outputs.is_empty() && ms.derivatives.is_empty() && ms.initial_unknowns.is_empty() {
            structure.write_empty()?;
        } else {
            structure.write_inner_content(|w| {
                unknowns(w, "Outputs", &ms.outputs)?;
                unknowns(w, "Derivatives", &ms.derivatives)?;
                unknowns(w, "InitialUnknowns", &ms.initial_unknowns)
            })?;
        }
        Ok(())
    })?;
    Ok(())
}

fn write_variable(
    w: &mut Writer<Vec<u8>>,
    index: usize,
    v: &ScalarVariable,
) -> std::io::Result<()> {
    w.write_event(Event::Comment(quick_xml::events::BytesText::new(&format!(
        " index {index} "
    ))))?;
    let mut sv = w
        .create_element("ScalarVariable")
        .with_attribute(("name", v.name.as_str()))
        .with_attribute(("valueReference", v.value_reference.to_string().as_str()));
    if !v.description.is_empty() {
        sv = sv.with_attribute(("description", v.description.as_str()));
    }
    sv = sv
        .with_attribute(("causality", v.causality.as_str()))
        .with_attribute(("variability", v.variability.as_str()));
    if let Some(ini) = v.initial {
        sv = sv.with_attribute(("initial", ini.as_str()));
    }
    sv.write_inner_content(|w| {
        let mut at = Attrs::new();
        let tag = match &v.attributes {
            TypedAttributes::Real(r) => {
                if let Some(t) = &r.declared_type {
                    at.push(a("declaredType", t.clone()));
                }
                if let Some(u) = &r.unit {
                    at.push(a("unit", u.clone()));
                }
                if let Some(s) = r.start {
                    at.push(a("start", fmt_real(s)));
                }
                if let Some(x) = r.min {
                    at.push(a("min", fmt_real(x)));
                }
                if let Some(x) = r.max {
                    at.push(a("max", fmt_real(x)));
                }
                if let Some(x) = r.nominal {
                    at.push(a("nominal", fmt_real(x)));
                }
                if let Some(x) = r.derivative {
                    at.push(a("derivative", x.to_string()));
                }
                "Real"
            }
            TypedAttributes::Integer(r) => {
                if let Some(s) = r.start {
                    at.push(a("start", s.to_string()));
                }
                if let Some(x) = r.min {
                    at.push(a("min", x.to_string()));
                }
                if let Some(x) = r.max {
                    at.push(a("max", x.to_string()));
                }
                "Integer"
            }
            TypedAttributes::Boolean { start } => {
                if let Some(s) = start {
                    at.push(a("start", b(*s)));
                }
                "Boolean"
            }
            TypedAttributes::String { start } => {
                if let Some(s) = start {
                    at.push(a("start", s.clone()));
                }
                "String"
            }
        };
        elem(w, tag, &at)
    })?;
    Ok(())
}

/// A malformed or unsupported `modelDescription.xml`, with the element and reason.
#[derive(Debug, Clone, PartialEq)]
pub struct XmlError(pub String);

impl fmt::Display for XmlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "modelDescription.xml: {}", self.0)
    }
}

impl std::error::Error for XmlError {}

/// A parsed element: name, attributes, children.
#[derive(Debug, Default)]
struct Node {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Node>,
}

impl Node {
    fn attr(&self, k: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.as_str())
    }
    fn req(&self, k: &str) -> Result<&str, XmlError> {
        self.attr(k)
            .ok_or_else(|| XmlError(format!("<{}> lacks attribute '{k}'", self.name)))
    }
    fn child(&self, n: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.name == n)
    }
    fn children<'a>(&'a self, n: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.name == n)
    }
    fn parse<T: std::str::FromStr>(&self, k: &str) -> Result<Option<T>, XmlError> {
        match self.attr(k) {
            None => Ok(None),
            Some(s) => s.trim().parse::<T>().map(Some).map_err(|_| {
                XmlError(format!(
                    "<{}> attribute {k}='{s}' does not parse",
                    self.name
                ))
            }),
        }
    }
    fn flag(&self, k: &str) -> Result<bool, XmlError> {
        match self.attr(k) {
            None | Some("false") | Some("0") => Ok(false),
            Some("true") | Some("1") => Ok(true),
            Some(s) => Err(XmlError(format!(
                "<{}> attribute {k}='{s}' is not a boolean",
                self.name
            ))),
        }
    }
}

fn parse_tree(xml: &str) -> Result<Node, XmlError> {
    let mut reader = Reader::from_str(xml);
    reader.config_mut().trim_text(true);
    let mut stack: Vec<Node> = vec![Node::default()];
    let to_node = |e: &quick_xml::events::BytesStart| -> Result<Node, XmlError> {
        let qn = e.name();
        let name_str: &str = qn.as_ref();
        let name = name_str.to_string();
        let mut attrs = Vec::new();
        for at in e.attributes() {
            let at = at.map_err(|x| XmlError(format!("<{name}>: bad attribute: {x}")))?;
            let key_str: &str = at.key.as_ref();
            let k = key_str.to_string();
            let v = at
                .normalized_value(XmlVersion::Implicit1_0)
                .map_err(|x| XmlError(format!("<{name}> attribute {k}: {x}")))?
                .into_owned();
            attrs.push((k, v));
        }
        Ok(Node {
            name,
            attrs,
            children: Vec::new(),
        })
    };
    loop {
        match reader.read_event() {
            Err(e) => {
                return Err(XmlError(format!(
                    "parse error at byte {}: {e}",
                    reader.buffer_position()
                )))
            }
            Ok(Event::Eof) => break,
            Ok(Event::Start(e)) => stack.push(to_node(&e)?),
            Ok(Event::Empty(e)) => {
                let n = to_node(&e)?;
                stack
                    .last_mut()
                    .expect("stack holds the document node")
                    .children
                    .push(n);
            }
            Ok(Event::End(_)) => {
                let n = stack.pop().expect("balanced by the parser");
                match stack.last_mut() {
                    Some(p) => p.children.push(n),
                    None => return Err(XmlError("unbalanced end tag".into())),
                }
            }
            Ok(_) => {}
        }
    }
    let mut doc = stack
        .pop()
        .filter(|_| stack.is_empty())
        .ok_or_else(|| XmlError("unclosed element".into()))?;
    let root = doc
        .children
        .pop()
        .ok_or_else(|| XmlError("empty document".into()))?;
    if root.name != "fmiModelDescription" {
        return Err(XmlError(format!("root element is <{}>", root.name)));
    }
    Ok(root)
}

fn parse_unknowns(n: Option<&Node>) -> Result<Vec<Unknown>, XmlError> {
    let Some(n) = n else { return Ok(Vec::new()) };
    n.children("Unknown")
        .map(|u| {
            let index = u
                .parse::<usize>("index")?
                .ok_or_else(|| XmlError(format!("<{}>/<Unknown> lacks index", n.name)))?;
            let dependencies = match u.attr("dependencies") {
                None => None,
                Some(s) => Some(
                    s.split_whitespace()
                        .map(|x| {
                            x.parse::<usize>().map_err(|_| {
                                XmlError(format!(
                                    "Unknown {index}: dependency '{x}' is not an index"
                                ))
                            })
                        })
                        .collect::<Result<Vec<_>, _>>()?,
                ),
            };
            Ok(Unknown {
                index,
                dependencies,
            })
        })
        .collect()
}

fn parse_variable(sv: &Node) -> Result<ScalarVariable, XmlError> {
    let name = sv.req("name")?.to_string();
    let bad = |what: &str, v: &str| XmlError(format!("variable '{name}': {what} '{v}'"));
    let value_reference = sv
        .parse::<u32>("valueReference")?
        .ok_or_else(|| XmlError(format!("variable '{name}' lacks valueReference")))?;
    let causality = match sv.attr("causality") {
        None => Causality::Local,
        Some(s) => Causality::parse(s).ok_or_else(|| bad("unknown causality", s))?,
    };
    let variability = match sv.attr("variability") {
        None => Variability::Continuous,
        Some(s) => Variability::parse(s).ok_or_else(|| bad("unknown variability", s))?,
    };
    let initial = match sv.attr("initial") {
        None => None,
        Some(s) => Some(Initial::parse(s).ok_or_else(|| bad("unknown initial", s))?),
    };
    let t = sv
        .children
        .first()
        .ok_or_else(|| XmlError(format!("variable '{name}' has no type element")))?;
    let attributes = match t.name.as_str() {
        "Real" => TypedAttributes::Real(RealAttributes {
            start: t.parse("start")?,
            unit: t.attr("unit").map(str::to_string),
            declared_type: t.attr("declaredType").map(str::to_string),
            min: t.parse("min")?,
            max: t.parse("max")?,
            nominal: t.parse("nominal")?,
            derivative: t.parse("derivative")?,
        }),
        "Integer" => TypedAttributes::Integer(IntegerAttributes {
            start: t.parse("start")?,
            min: t.parse("min")?,
            max: t.parse("max")?,
        }),
        "Boolean" => TypedAttributes::Boolean {
            start: match t.attr("start") {
                None => None,
                Some(_) => Some(t.flag("start")?),
            },
        },
        "String" => TypedAttributes::String {
            start: t.attr("start").map(str::to_string),
        },
        other => return Err(bad("unsupported type element", other)),
    };
    Ok(ScalarVariable {
        name: name.clone(),
        value_reference,
        description: sv.attr("description").unwrap_or("").to_string(),
        causality,
        variability,
        initial,
        attributes,
    })
}

impl ModelDescription {
    /// `modelDescription.xml` text of this description, with its guid.
    pub fn to_xml(&self) -> String {
        write_xml(self, &self.guid)
    }

    /// Parses `modelDescription.xml` (the subset this layer writes: FMI 2.0, Real type
    /// definitions). Equal to the description it was written from.
    pub fn from_xml(xml: &str) -> Result<ModelDescription, XmlError> {
        let root = parse_tree(xml)?;
        let version = root.req("fmiVersion")?;
        if version != "2.0" {
            return Err(XmlError(format!("fmiVersion '{version}' is not 2.0")));
        }
        let s = |k: &str| root.attr(k).unwrap_or("").to_string();
        let header = [
            root.req("modelName")?.to_string(),
            root.req("guid")?.to_string(),
            s("description"),
            s("author"),
            s("version"),
            s("license"),
            s("generationTool"),
        ];
        let n_ev = root.parse::<usize>("numberOfEventIndicators")?.unwrap_or(0);
        let model_exchange = match root.child("ModelExchange") {
            None => None,
            Some(me) => Some(ModelExchangeCaps {
                model_identifier: me.req("modelIdentifier")?.to_string(),
                completed_integrator_step_not_needed: me
                    .flag("completedIntegratorStepNotNeeded")?,
                can_get_and_set_fmu_state: me.flag("canGetAndSetFMUstate")?,
                can_serialize_fmu_state: me.flag("canSerializeFMUstate")?,
            }),
        };
        let co_simulation = match root.child("CoSimulation") {
            None => None,
            Some(cs) => Some(CoSimulationCaps {
                model_identifier: cs.req("modelIdentifier")?.to_string(),
                can_handle_variable_communication_step_size: cs
                    .flag("canHandleVariableCommunicationStepSize")?,
                can_get_and_set_fmu_state: cs.flag("canGetAndSetFMUstate")?,
                can_serialize_fmu_state: cs.flag("canSerializeFMUstate")?,
            }),
        };
        let mut units = Vec::new();
        if let Some(ud) = root.child("UnitDefinitions") {
            for u in ud.children("Unit") {
                let mut base = BaseUnit {
                    factor: 1.0,
                    ..BaseUnit::default()
                };
                if let Some(bu) = u.child("BaseUnit") {
                    let e = |k: &str| bu.parse::<i32>(k).map(|x| x.unwrap_or(0));
                    base.kg = e("kg")?;
                    base.m = e("m")?;
                    base.s = e("s")?;
                    base.a = e("A")?;
                    base.k = e("K")?;
                    base.mol = e("mol")?;
                    base.cd = e("cd")?;
                    base.rad = e("rad")?;
                    base.factor = bu.parse("factor")?.unwrap_or(1.0);
                    base.offset = bu.parse("offset")?.unwrap_or(0.0);
                }
                units.push(Unit {
                    name: u.req("name")?.to_string(),
                    base,
                });
            }
        }
        let mut types = Vec::new();
        if let Some(td) = root.child("TypeDefinitions") {
            for t in td.children("SimpleType") {
                let real = t.child("Real").ok_or_else(|| {
                    XmlError(format!(
                        "SimpleType '{}': only Real types are supported",
                        t.attr("name").unwrap_or("")
                    ))
                })?;
                types.push(SimpleType {
                    name: t.req("name")?.to_string(),
                    quantity: real.attr("quantity").map(str::to_string),
                    unit: real.attr("unit").map(str::to_string),
                });
            }
        }
        let mut log_categories = Vec::new();
        if let Some(lc) = root.child("LogCategories") {
            for c in lc.children("Category") {
                log_categories.push(LogCategory {
                    name: c.req("name")?.to_string(),
                    description: c.attr("description").unwrap_or("").to_string(),
                });
            }
        }
        let default_experiment = match root.child("DefaultExperiment") {
            None => None,
            Some(e) => Some(DefaultExperiment {
                start_time: e.parse("startTime")?.unwrap_or(0.0),
                stop_time: e.parse("stopTime")?.unwrap_or(1.0),
                tolerance: e.parse("tolerance")?,
                step_size: e.parse("stepSize")?,
            }),
        };
        let variables = match root.child("ModelVariables") {
            None => Vec::new(),
            Some(mv) => mv
                .children("ScalarVariable")
                .map(parse_variable)
                .collect::<Result<Vec<_>, _>>()?,
        };
        let model_structure = match root.child("ModelStructure") {
            None => ModelStructure::default(),
            Some(ms) => ModelStructure {
                outputs: parse_unknowns(ms.child("Outputs"))?,
                derivatives: parse_unknowns(ms.child("Derivatives"))?,
                initial_unknowns: parse_unknowns(ms.child("InitialUnknowns"))?,
            },
        };
        for u in model_structure
            .outputs
            .iter()
            .chain(&model_structure.derivatives)
            .chain(&model_structure.initial_unknowns)
        {
            let all = std::iter::once(u.index).chain(u.dependencies.iter().flatten().copied());
            for i in all {
                if i == 0 || i > variables.len() {
                    return Err(XmlError(format!(
                        "ModelStructure index {i} outside 1..={}",
                        variables.len()
                    )));
                }
            }
        }
        Ok(ModelDescription::from_parts(
            header,
            n_ev,
            model_exchange,
            co_simulation,
            units,
            types,
            log_categories,
            default_experiment,
            variables,
            model_structure,
        ))
    }
}

//! A description as a Markdown page (the packer writes one per FMU into `docs/variables/`,
//! after the Modelica Reference FMUs' per-model `readme.md`): the model's description, its
//! interfaces and default experiment, the variables (name, type, causality, variability,
//! start, unit, description) and the log categories. Everything comes from the
//! [`ModelDescription`] that `modelDescription.xml` is written from, and a start value reads as
//! it does in the XML.

use crate::description::ModelDescription;
use crate::variable::{ScalarVariable, TypedAttributes};
use crate::xml::fmt_real;

/// A variable's start value as `modelDescription.xml` writes it (empty without one) and its
/// unit (empty for a dimensionless Real and for the other types).
pub fn start_and_unit(v: &ScalarVariable) -> (String, String) {
    match &v.attributes {
        TypedAttributes::Real(a) => (
            a.start.map(fmt_real).unwrap_or_default(),
            a.unit.clone().unwrap_or_default(),
        ),
        TypedAttributes::Integer(a) => (
            a.start.map(|s| s.to_string()).unwrap_or_default(),
            String::new(),
        ),
        TypedAttributes::Boolean { start } => (
            start.map(|s| s.to_string()).unwrap_or_default(),
            String::new(),
        ),
        TypedAttributes::String { start } => (start.clone().unwrap_or_default(), String::new()),
    }
}

/// Text for one table cell: `|` escaped, `<` and `>` as entities (not read as HTML), `*` and
/// `_` escaped (not read as emphasis), line breaks as spaces.
fn cell(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '|' => out.push_str("\\|"),
            '*' => out.push_str("\\*"),
            '_' => out.push_str("\\_"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '\n' | '\r' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// Inline code for a table cell (a variable's name or start value): backticks around it, `|`
/// escaped; empty stays empty.
fn code(text: &str) -> String {
    if text.is_empty() {
        String::new()
    } else {
        format!("`{}`", text.replace('|', "\\|"))
    }
}

/// The page of `d`. `note` is a paragraph placed under the description (where the
/// declarations live and how the page is regenerated).
pub fn variables_page(d: &ModelDescription, note: &str) -> String {
    let mut p = format!("# {}\n\n{}\n\n{note}\n\n", d.model_name, d.description);
    let interfaces: Vec<&str> = [
        d.co_simulation.as_ref().map(|_| "co-simulation"),
        d.model_exchange.as_ref().map(|_| "model exchange"),
    ]
    .into_iter()
    .flatten()
    .collect();
    p.push_str(&format!(
        "FMI 2.0, {}; guid `{}`; {} variables.",
        interfaces.join(" and "),
        d.guid,
        d.variables.len()
    ));
    if let Some(e) = &d.default_experiment {
        p.push_str(&format!(
            " Default experiment: {} s to {} s",
            fmt_real(e.start_time),
            fmt_real(e.stop_time)
        ));
        if let Some(step) = e.step_size {
            p.push_str(&format!(", step {} s", fmt_real(step)));
        }
        p.push('.');
    }
    p.push_str("\n\n## Variables\n\n");
    p.push_str("| name | type | causality | variability | start | unit | description |\n");
    p.push_str("| --- | --- | --- | --- | --- | --- | --- |\n");
    for v in &d.variables {
        let (start, unit) = start_and_unit(v);
        p.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            code(&v.name),
            v.var_type(),
            v.causality.as_str(),
            v.variability.as_str(),
            code(&start),
            cell(&unit),
            cell(&v.description)
        ));
    }
    p.push_str("\n## Log categories\n\n");
    p.push_str("`fmi2SetDebugLogging` accepts these; `loggingOn` at instantiation switches all of them.\n\n");
    p.push_str("| category | description |\n| --- | --- |\n");
    for c in &d.log_categories {
        p.push_str(&format!(
            "| {} | {} |\n",
            code(&c.name),
            cell(&c.description)
        ));
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variable::ScalarVariable;

    fn lag() -> ModelDescription {
        ModelDescription::builder("Lag", "lag")
            .description("a lag")
            .default_experiment(0.0, 2.0, 0.01)
            .log_category("logLag", "the lag's own | messages")
            .variable(
                ScalarVariable::real_parameter("tau", 0, 1e-5, "s", "time constant")
                    .min(1e-6)
                    .max(10.0)
                    .range_in_description(),
            )
            .variable(ScalarVariable::real_input("u", 1, 0.0, "", "input |u| < 1"))
            .variable(ScalarVariable::real_output("y", 2, "", "output a_b*c"))
            .variable(ScalarVariable::integer_parameter("n", 0, 3, "count"))
            .output_dependencies("y", &[])
            .build()
            .expect("valid")
    }

    #[test]
    fn every_variable_is_a_row_with_its_start_unit_and_accepted_range() {
        let d = lag();
        let page = variables_page(&d, "Generated.");
        assert!(
            page.starts_with("# Lag\n\na lag\n\nGenerated.\n\n"),
            "{page}"
        );
        assert!(page.contains(&format!("guid `{}`", d.guid)), "{page}");
        assert!(
            page.contains("Default experiment: 0 s to 2 s, step 0.01 s."),
            "{page}"
        );
        let rows: Vec<&str> = page.lines().filter(|l| l.starts_with("| `")).collect();
        // Four variables and the layer's six log categories plus the model's one.
        assert_eq!(rows.len(), 4 + 7, "{page}");
        assert_eq!(
            rows[0],
            "| `tau` | Real | parameter | fixed | `1e-5` | s | time constant; accepted [1e-6, 10] s |"
        );
        assert_eq!(
            rows[1],
            "| `u` | Real | input | continuous | `0` |  | input \\|u\\| &lt; 1 |"
        );
        assert_eq!(
            rows[2],
            "| `y` | Real | output | continuous |  |  | output a\\_b\\*c |"
        );
        assert_eq!(
            rows[3],
            "| `n` | Integer | parameter | fixed | `3` |  | count |"
        );
        assert!(
            rows.contains(&"| `logLag` | the lag's own \\| messages |"),
            "{page}"
        );
    }

    #[test]
    fn a_start_value_reads_as_in_the_xml() {
        let d = lag();
        let xml = d.to_xml();
        for v in &d.variables {
            let (start, _) = start_and_unit(v);
            if !start.is_empty() {
                assert!(
                    xml.contains(&format!("start=\"{start}\"")),
                    "{}: {start}",
                    v.name
                );
            }
        }
    }
}

//! modelDescription.xml: write -> read back -> equal; guid stable and content-sensitive;
//! every declaration rule broken on purpose fails the build with a message naming it.

mod common;

use common::lag_description;
use netpocket_fmi::guid::{content_guid, is_guid_form};
use netpocket_fmi::{
    Causality, Initial, Model, ModelDescription, ScalarVariable, TypedAttributes, Variability,
};

#[test]
fn xml_round_trip_is_equal() {
    let d = common::Lag::description();
    let xml = d.to_xml();
    let back = ModelDescription::from_xml(&xml).expect("parses");
    assert_eq!(&back, d);
    assert_eq!(back.to_xml(), xml);
    // The structure the layer derived: outputs y (index 6, depends on the state x, index 7)
    // and events (9), derivative der(x) (8) of state 7, initial unknowns y, der(x), events.
    assert_eq!(back.model_structure.outputs.len(), 2);
    assert_eq!(back.model_structure.outputs[1].index, 9);
    assert_eq!(back.model_structure.outputs[1].dependencies, None);
    assert_eq!(back.model_structure.outputs[0].index, 6);
    assert_eq!(back.model_structure.outputs[0].dependencies, Some(vec![7]));
    assert_eq!(back.model_structure.derivatives[0].index, 8);
    let di = back.variables[7].real().unwrap().derivative;
    assert_eq!(di, Some(7));
    let iu: Vec<usize> = back
        .model_structure
        .initial_unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    assert_eq!(iu, vec![6, 8, 9]);
    for needle in [
        "fmiVersion=\"2.0\"",
        "variableNamingConvention=\"structured\"",
        "<ModelExchange modelIdentifier=\"lag\"",
        "<CoSimulation modelIdentifier=\"lag\"",
        "canHandleVariableCommunicationStepSize=\"true\"",
        "providesDirectionalDerivative=\"false\"",
        "canRunAsynchronuously=\"false\"",
        "<Category name=\"logStatusError\"",
        "<DefaultExperiment startTime=\"0\" stopTime=\"2\" stepSize=\"0.01\"/>",
        "numberOfEventIndicators=\"1\"",
        "start=\"lag 100%\"",
    ] {
        assert!(xml.contains(needle), "missing {needle} in\n{xml}");
    }
    // Schema order of the top-level elements.
    let pos = |s: &str| xml.find(s).unwrap_or_else(|| panic!("{s}"));
    let order = [
        "<ModelExchange",
        "<CoSimulation",
        "<UnitDefinitions",
        "<LogCategories",
        "<DefaultExperiment",
        "<ModelVariables",
        "<ModelStructure",
    ];
    for w in order.windows(2) {
        assert!(pos(w[0]) < pos(w[1]), "{} before {}", w[0], w[1]);
    }
}

#[test]
fn reals_round_trip_bit_exactly() {
    let values = [
        1e-3,
        0.1 + 0.2,
        1.0 / 3.0,
        6.02214076e23,
        -4.9e-324,
        1e300,
        12736.0,
        -0.0,
    ];
    let mut b = ModelDescription::builder("R", "r");
    for (i, v) in values.iter().enumerate() {
        b = b.variable(ScalarVariable::real_parameter(
            &format!("p[{}]", i + 1),
            i as u32,
            *v,
            "",
            "",
        ));
    }
    let d = b.build().unwrap();
    let back = ModelDescription::from_xml(&d.to_xml()).unwrap();
    for (v, want) in back.variables.iter().zip(values) {
        let got = v.real().unwrap().start.unwrap();
        assert_eq!(got.to_bits(), want.to_bits(), "{want}");
    }
}

#[test]
fn guid_is_stable_and_content_sensitive() {
    let a = lag_description().build().unwrap();
    let b = lag_description().build().unwrap();
    assert_eq!(a.guid, b.guid);
    assert!(is_guid_form(&a.guid), "{}", a.guid);
    assert_eq!(content_guid(&a), a.guid);
    // Read back: the guid recomputed from the parsed description matches.
    let back = ModelDescription::from_xml(&a.to_xml()).unwrap();
    assert_eq!(content_guid(&back), a.guid);
    // Any content change changes it.
    let changed = [
        lag_description().description("other text").build().unwrap(),
        lag_description()
            .variable(ScalarVariable::real_output("z", 99, "", ""))
            .build()
            .unwrap(),
        lag_description()
            .default_experiment(0.0, 3.0, 0.01)
            .build()
            .unwrap(),
        ModelDescription::builder("Lag", "lag2")
            .variable(ScalarVariable::real_input("u", 4, 0.0, "", "input"))
            .build()
            .unwrap(),
    ];
    let mut guids: Vec<&str> = changed.iter().map(|d| d.guid.as_str()).collect();
    guids.push(&a.guid);
    let n = guids.len();
    guids.sort();
    guids.dedup();
    assert_eq!(guids.len(), n, "all guids distinct");
    // A changed start value too.
    let mut d = a.clone();
    if let TypedAttributes::Real(r) = &mut d.variables[0].attributes {
        r.start = Some(2.0);
    }
    assert_ne!(content_guid(&d), a.guid);
}

fn fails(b: netpocket_fmi::DescriptionBuilder, needle: &str) {
    match b.build() {
        Ok(_) => panic!("expected an error containing '{needle}'"),
        Err(e) => assert!(e.0.contains(needle), "error '{}' lacks '{needle}'", e.0),
    }
}

fn base() -> netpocket_fmi::DescriptionBuilder {
    ModelDescription::builder("T", "t")
}

#[test]
fn declaration_validation_rejects_each_broken_rule() {
    let p = |n: &str, vr| ScalarVariable::real_parameter(n, vr, 1.0, "", "");
    fails(
        base().variable(p("a", 0)).variable(p("a", 1)),
        "'a' declared twice",
    );
    fails(
        base().variable(p("a", 0)).variable(p("b", 0)),
        "value reference 0 already used by 'a'",
    );
    fails(
        base().variable(p("1bad", 0)),
        "'1bad': not a structured name",
    );
    // Causality/variability combinations (FMI 2.0 table, cases a-e).
    let combo = |c, v, ini, start: Option<f64>| {
        base().variable(ScalarVariable::custom(
            "x",
            0,
            c,
            v,
            ini,
            TypedAttributes::Real(netpocket_fmi::RealAttributes {
                start,
                ..Default::default()
            }),
            "",
        ))
    };
    fails(
        combo(Causality::Parameter, Variability::Constant, None, Some(1.0)),
        "'x': causality 'parameter' with variability 'constant'",
    );
    fails(
        combo(Causality::Input, Variability::Fixed, None, Some(1.0)),
        "causality 'input' with variability 'fixed'",
    );
    fails(
        combo(
            Causality::Parameter,
            Variability::Continuous,
            None,
            Some(1.0),
        ),
        "is not allowed",
    );
    fails(
        combo(Causality::Independent, Variability::Discrete, None, None),
        "is not allowed",
    );
    fails(
        combo(Causality::Output, Variability::Fixed, None, None),
        "is not allowed",
    );
    // Initial rules.
    fails(
        combo(
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Calculated),
            None,
        ),
        "initial 'calculated' is not allowed",
    );
    fails(
        combo(
            Causality::Input,
            Variability::Continuous,
            Some(Initial::Exact),
            Some(0.0),
        ),
        "initial 'exact' is not allowed",
    );
    fails(
        combo(
            Causality::CalculatedParameter,
            Variability::Fixed,
            Some(Initial::Exact),
            Some(0.0),
        ),
        "initial 'exact' is not allowed",
    );
    // Start required / forbidden.
    fails(
        combo(Causality::Parameter, Variability::Fixed, None, None),
        "a start value is required",
    );
    fails(
        combo(Causality::Input, Variability::Continuous, None, None),
        "a start value is required",
    );
    fails(
        combo(Causality::Output, Variability::Continuous, None, Some(1.0)),
        "a start value is not allowed",
    );
    fails(
        combo(
            Causality::Independent,
            Variability::Continuous,
            None,
            Some(0.0),
        ),
        "a start value is not allowed",
    );
    fails(
        combo(
            Causality::CalculatedParameter,
            Variability::Fixed,
            None,
            Some(0.0),
        ),
        "a start value is not allowed",
    );
    // Bounds, finiteness, units, types.
    fails(base().variable(p("a", 0).min(2.0)), "start 1 outside");
    fails(
        base().variable(p("a", 0).min(3.0).max(2.0)),
        "min 3 > max 2",
    );
    fails(
        base().variable(ScalarVariable::real_parameter("a", 0, f64::NAN, "", "")),
        "start is not finite",
    );
    fails(
        base().variable(ScalarVariable::real_parameter("a", 0, 1.0, "furlong", "")),
        "unit 'furlong' is not declared",
    );
    fails(
        base().variable(p("a", 0).declared_type("Torque")),
        "declaredType 'Torque' is not declared",
    );
    fails(
        base().real_type("Torque", "Torque", "lbf"),
        "unit 'lbf' is not declared",
    );
    fails(
        base().variable(
            ScalarVariable::integer_parameter("n", 0, 5, "")
                .min(0.0)
                .max(3.0),
        ),
        "start 5 outside",
    );
    // Non-Real continuous.
    fails(
        base().variable(
            ScalarVariable::integer_output("n", 0, "").with_variability(Variability::Continuous),
        ),
        "only Real variables may be continuous",
    );
    // Dependencies and states.
    let io = || {
        base()
            .variable(ScalarVariable::real_input("u", 0, 0.0, "", ""))
            .variable(ScalarVariable::real_output("y", 1, "", ""))
            .variable(p("k", 2))
    };
    fails(
        io().output_dependencies("y", &["k"]),
        "depends on 'k', which is neither an input nor a continuous state",
    );
    fails(
        io().output_dependencies("y", &["nope"]),
        "undeclared variable 'nope'",
    );
    fails(io().output_dependencies("u", &[]), "'u' is not an output");
    fails(
        io().continuous_state("k", "y"),
        "must be a continuous Real variable",
    );
    fails(
        base()
            .variable(ScalarVariable::real_state("x", 0, 0.0, "", ""))
            .variable(ScalarVariable::real_local("der(x)", 1, "", ""))
            .continuous_state("x", "der(x)"),
        "continuous states declared without the ModelExchange interface",
    );
    fails(
        base().co_simulation(false),
        "neither CoSimulation nor ModelExchange",
    );
    fails(
        ModelDescription::builder("T", "bad-id"),
        "not a C identifier",
    );
    fails(
        base().default_experiment(1.0, 0.0, 0.1),
        "DefaultExperiment",
    );
    fails(
        base().log_category("logEvents", "dup"),
        "log category 'logEvents' declared twice",
    );
    // And a good one passes.
    assert!(io().output_dependencies("y", &["u"]).build().is_ok());
}

#[test]
fn reader_rejects_malformed_xml() {
    let d = common::Lag::description();
    let xml = d.to_xml();
    assert!(ModelDescription::from_xml("<notFmi/>").is_err());
    assert!(
        ModelDescription::from_xml(&xml.replace("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\""))
            .is_err()
    );
    assert!(ModelDescription::from_xml(
        &xml.replace("causality=\"input\"", "causality=\"sideways\"")
    )
    .is_err());
    let bad_index = xml.replace("<Unknown index=\"6\"", "<Unknown index=\"60\"");
    assert!(ModelDescription::from_xml(&bad_index)
        .unwrap_err()
        .0
        .contains("index 60"));
    assert!(ModelDescription::from_xml(&xml[..xml.len() / 2]).is_err());
}

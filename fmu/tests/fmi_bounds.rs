//! Declared bounds = accepted bounds, through the C ABI as an importer calls it. FMI 2.0
//! bounds are inclusive (section 2.2.7): every Real and Integer parameter and input must
//! accept its declared `min` and `max` (at the setter and at initialisation), and the value
//! just beyond must be refused at the setter naming the variable.

use netpocket::fmi_binding::NetPocket;
use netpocket_fmi::conformance::{assert_declared_bounds, assert_refused_naming, Setting};

fn real(name: &str, x: f64) -> (String, Setting) {
    (name.to_string(), Setting::Real(x))
}

/// The pocket of the largest declared geometry: 50 m ring side (circumradius 65.3 m,
/// inradius 60.4 m), 100 m rods closing to 50 m (closed depth 98.8 m).
fn widest_pocket() -> Vec<(String, Setting)> {
    vec![
        real("ring.side", 50.0),
        real("rod.length", 100.0),
        real("rod.r_tip_closed", 50.0),
    ]
}

/// The joint constraints a bound alone would break, satisfied by the other parameters (each
/// a constraint the variable's description states).
fn context(name: &str, bound: Setting) -> Vec<(String, Setting)> {
    let Setting::Real(b) = bound else {
        return Vec::new();
    };
    let base = name.split('[').next().unwrap_or(name);
    match base {
        // Principal moments: the triangle inequality holds for three equal moments.
        "sc.inertia" | "target.inertia" => {
            (1..=3).map(|i| real(&format!("{base}[{i}]"), b)).collect()
        }
        // A quaternion component of 1.001 with the others 0 has a norm within 1e-3 of 1.
        "sc.q0" | "target.q0" => (1..=4)
            .filter(|i| format!("{base}[{i}]") != name)
            .map(|i| real(&format!("{base}[{i}]"), 0.0))
            .collect(),
        // A 0.5 m ring (inradius 0.60 m) holds a 0.1 m target.
        "ring.side" if b < 1.0 => vec![real("target.radius", 0.1)],
        // A 50 m ring: 20 m rods reach 50 m tips from its 65.3 m circumradius.
        "ring.side" => vec![real("rod.length", 20.0), real("rod.r_tip_closed", 50.0)],
        // 1 m rods reach 7 m tips from the 7.55 m circumradius; the 0.84 m deep closed pocket
        // holds a 0.3 m target.
        "rod.length" if b < 2.0 => vec![real("rod.r_tip_closed", 7.0), real("target.radius", 0.3)],
        // 50 m tips lie inside the 52.3 m circumradius of a 40 m ring.
        "rod.r_tip_closed" if b > 10.0 => vec![real("ring.side", 40.0)],
        "net.thread_diameter" if b > 0.01 => vec![real("net.mesh_spacing", 0.2)],
        "net.mesh_spacing" if b < 0.01 => vec![real("net.thread_diameter", 1e-4)],
        "target.radius" if b > 10.0 => widest_pocket(),
        // The box and cylinder dimensions count with their shape.
        "target.half_extents" | "target.half_height" => {
            let shape = if base == "target.half_extents" { 1 } else { 2 };
            let mut c = vec![("target.shape".to_string(), Setting::Integer(shape))];
            if b > 10.0 {
                c.extend(widest_pocket());
            }
            c
        }
        _ => Vec::new(),
    }
}

#[test]
fn every_declared_bound_is_accepted_and_the_next_value_refused() {
    assert_declared_bounds::<NetPocket>(&context);
}

/// Values the plant cannot use are refused when set, naming the variable and the value, not
/// later by Newton: an initial position of 1e300 m, an internal step of 5e-324 s, a mass of
/// 0 kg, a contact exponent other than Hertz's 1.5, a force input of 1e300 N.
#[test]
fn a_bad_value_is_refused_at_the_setter_naming_it() {
    for (name, x) in [
        ("sc.r0[1]", 1e300),
        ("solver.step", 5e-324),
        ("sc.mass", 0.0),
        ("contact.exponent", 2.0),
        ("force[2]", 1e300),
    ] {
        assert_refused_naming::<NetPocket>(name, x);
    }
}

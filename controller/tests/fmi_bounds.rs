//! Declared bounds = accepted bounds, through the C ABI as an importer calls it. FMI 2.0
//! bounds are inclusive (section 2.2.7): every Real and Integer parameter and input must
//! accept its declared `min` and `max` (at the setter and at initialisation), and the value
//! just beyond must be refused at the setter naming the variable.

use attitude_controller::fmi_binding::AttitudeController;
use netpocket_fmi::conformance::{assert_declared_bounds, assert_refused_naming, Setting};

/// The joint constraints a bound alone would break, satisfied by the other variables: a
/// quaternion input component at +-1.5 is a quaternion of norm 1.5 with the others at 0,
/// which the widest `q_norm_tol` (0.5) admits.
fn context(name: &str, _bound: Setting) -> Vec<(String, Setting)> {
    let Some(i) = ["q[1]", "q[2]", "q[3]", "q[4]"]
        .iter()
        .position(|q| *q == name)
    else {
        return Vec::new();
    };
    let mut c = vec![("q_norm_tol".to_string(), Setting::Real(0.5))];
    for k in (0..4).filter(|&k| k != i) {
        c.push((format!("q[{}]", k + 1), Setting::Real(0.0)));
    }
    c
}

#[test]
fn every_declared_bound_is_accepted_and_the_next_value_refused() {
    assert_declared_bounds::<AttitudeController>(&context);
}

/// Values the law cannot use are refused when set, naming the variable, not later by the
/// observer or the surface: a body rate of 1e300 rad/s, and the open ends of the strict
/// ranges of the laws (o1 = 1 would make the observer's exponent linear, alpha1 = 1 the
/// surface's).
#[test]
fn a_bad_value_is_refused_at_the_setter_naming_it() {
    for (name, x) in [
        ("w[2]", 1e300),
        ("o1", 1.0),
        ("o1", 0.5),
        ("alpha1", 1.0),
        ("k1", 0.0),
    ] {
        assert_refused_naming::<AttitudeController>(name, x);
    }
}

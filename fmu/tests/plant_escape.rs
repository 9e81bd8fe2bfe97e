//! The 20 s escape scenario on the coarse 2 m mesh (docs/design/system.md §8): the target drifts out along -y
//! at 5 mm/s, the rods close the mouth around it in 10 s, then the spacecraft tows it +1 m
//! along y. A PD loop on the spacecraft (tests/common/pd_loop.rs) holds the attitude and
//! tracks the tow reference. Also: FMU state saved mid-capture resumes bit-identically.

use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::capture::state_bytes::StateWriter;
use netpocket::plant::Plant;

#[path = "common/pd_loop.rs"]
mod pd_loop;
use pd_loop::pd;

/// The 2 m mesh; `NETPOCKET_ESCAPE_BUCKLING` (N/m), when set, saturates the net's compression.
fn coarse() -> PlantParams {
    let mut net = NetParams::with_element_size(2.0);
    if let Some(nb) = std::env::var("NETPOCKET_ESCAPE_BUCKLING")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        net.buckling_load = nb;
    }
    if let Some(sf) = std::env::var("NETPOCKET_ESCAPE_SHEAR")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        net.shear_fraction = sf;
    }
    PlantParams {
        net,
        ..PlantParams::default()
    }
}

fn run(plant: &mut Plant, t_end: f64, dt: f64, mut each: impl FnMut(&Plant)) {
    let n = ((t_end - plant.time()) / dt).round() as usize;
    let t0 = plant.time();
    for k in 1..=n {
        let (f, tq) = pd(plant);
        plant.set_inputs(f, tq).unwrap();
        plant.step_to(t0 + k as f64 * dt).unwrap();
        each(plant);
    }
}

#[test]
#[ignore = "slow: the 20 s scenario takes about 4 min in release (cargo test --release -p netpocket --test plant_escape -- --ignored); CI runs the same scenario through fmpy (tests/test_plant_fmu.py::test_escape_scenario_captures_and_tows_the_target)"]
fn escape_target_is_captured_enclosed_and_towed() {
    let mut plant = Plant::new(coarse()).unwrap();
    let mut first_contact = None;
    let mut max_points = 0;
    let mut target_y_at_tow = 0.0;
    let mut sc_y_at_tow = 0.0;
    let clock = std::time::Instant::now();
    run(&mut plant, 20.0, 0.05, |p| {
        let c = &p.outputs().contact;
        if c.points > 0 && first_contact.is_none() {
            first_contact = Some(p.time());
        }
        max_points = max_points.max(c.points);
        if (p.time() - 10.0).abs() < 1e-9 {
            target_y_at_tow = p.state().target.r.y;
            sc_y_at_tow = p.state().sc.r.y;
        }
        if (p.time() * 20.0).round() as i64 % 5 == 0 {
            eprintln!(
                "t {:5.2} target {:?} sc {:?} w {:?} E {:?} contact {} pts {:.1} N pen {:.4} wall {:?} {:?}",
                p.time(),
                p.state().target.r.as_slice(),
                p.state().sc.r.as_slice(),
                p.state().sc.w.as_slice(),
                p.energies(),
                c.points,
                c.force.norm(),
                c.max_penetration,
                clock.elapsed(),
                p.stats()
            );
        }
    });
    let s = plant.state();
    let t_contact = first_contact.expect("the net touches the target during the capture");
    assert!(t_contact < 10.0, "first contact at {t_contact} s");
    // Enclosed: in the spacecraft frame the target centre lies on the axis side of every closed
    // rod and between the root ring and the rod tips.
    let rel = s.sc.q.inverse_transform_vector(&(s.target.r - s.sc.r));
    let radial = (rel.x * rel.x + rel.z * rel.z).sqrt();
    let g = &plant.params.rods;
    let tip = g.rod_point(0, g.rod_length, 20.0).position;
    assert!(
        rel.y < -g.y_root && rel.y > tip.y,
        "target at y {} in the body frame",
        rel.y
    );
    let cone_radius =
        g.circumradius() + (rel.y + g.y_root) / (tip.y + g.y_root) * (0.6 - g.circumradius());
    assert!(
        radial < cone_radius,
        "target {radial} m off axis, the closed rods at {cone_radius} m"
    );
    // Towed: during the tow the target moves along +y with the spacecraft.
    let dy_t = s.target.r.y - target_y_at_tow;
    let dy_sc = s.sc.r.y - sc_y_at_tow;
    eprintln!("tow: spacecraft {dy_sc:.3} m, target {dy_t:.3} m; first contact {t_contact:.2} s");
    assert!(dy_sc > 0.8, "spacecraft towed {dy_sc} m");
    assert!(
        dy_t > 0.5 * dy_sc,
        "target moved {dy_t} m while the spacecraft moved {dy_sc} m"
    );
}

#[test]
fn state_saved_mid_capture_resumes_bit_identically() {
    let mut a = Plant::new(PlantParams {
        target: netpocket::capture::params::TargetParams {
            r0: [0.0, -7.0, 0.0],
            ..Default::default()
        },
        ..coarse()
    })
    .unwrap();
    run(&mut a, 1.0, 0.1, |_| {});
    let mut w = StateWriter::default();
    a.write_state(&mut w);
    let mut b = Plant::new(a.params.clone()).unwrap();
    b.read_state(&w.bytes).unwrap();
    run(&mut a, 1.5, 0.1, |_| {});
    run(&mut b, 1.5, 0.1, |_| {});
    assert_eq!(a.state(), b.state());
    assert_eq!(a.outputs(), b.outputs());
    assert_eq!(a.torque_estimate(), b.torque_estimate());
    let bad = b.read_state(&w.bytes[..w.bytes.len() / 2]);
    assert!(bad.is_err());
}

//! The capture under the shared PD loop (`tests/common/pd_loop.rs`, the controller's default
//! tow), printing where the target is in the pocket every `print` seconds: time, spacecraft
//! and target y (m), depth and radial offset in the pocket (m), target-minus-spacecraft
//! velocity along y_B (m/s), the largest net-target and face-target forces since the last line
//! (N), the contact points and the cord tension (N).
//!
//! `cargo run --release -p netpocket --example capture_trace -- key=value ...` with keys
//! `es` (element size, m; default 1), `t_end` (s, 20), `dt` (communication step, s, 0.05),
//! `print` (s, 0.25), `winch` (0/1), `wt`, `wstart`, `wramp` (cord tension N, start s, ramp s),
//! `tx`, `ty`, `tvx`, `tvy`, `twy` (target start position m, velocity m/s, spin rad/s),
//! `band`, `comp`, `nb`, `beta` (the net's slack band, compression fraction, buckling load
//! N/m, Rayleigh damping s), `rho` (the step's rho_inf),
//! `rtip` (m), `e` (restitution), `mu` (friction), `vs` (stick speed, m/s), `h` (internal
//! step, s), `anderson`, `samples`, `vtk=DIR` (ParaView frames every 0.5 s), `nodes=1`
//! (print the net node nearest to the target; `node=K` a given one), `trace=1` (every Newton
//! iteration to stderr), `rows=R1,R2,..` (the net node, coordinate and node sets of each
//! Newton row, printed at the start) and `fdcheck=1` (compare the Newton matrix with central
//! differences of the residual at the end), `load=FILE` (start from a state that `save=FILE`
//! wrote at the end of an earlier run of the same parameters; `t_end` stays absolute).
use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::plant::Plant;

use nalgebra::Vector3;

#[path = "../tests/common/pd_loop.rs"]
#[allow(dead_code)]
mod pd_loop;

fn main() {
    let args: std::collections::HashMap<String, f64> = std::env::args()
        .skip(1)
        .filter_map(|a| {
            let (k, v) = a.split_once('=')?;
            Some((k.to_string(), v.parse().ok()?))
        })
        .collect();
    let get = |k: &str, d: f64| *args.get(k).unwrap_or(&d);
    let net = NetParams::with_element_size(get("es", 1.0));
    let mut p = PlantParams {
        net,
        ..PlantParams::default()
    };
    p.net.slack_band = get("band", p.net.slack_band);
    p.net.rayleigh_beta = get("beta", p.net.rayleigh_beta);
    p.solver.rho_inf = get("rho", p.solver.rho_inf);
    p.net.compression_fraction = get("comp", p.net.compression_fraction);
    p.net.buckling_load = get("nb", p.net.buckling_load);
    p.winch.enabled = get("winch", 1.0) > 0.5;
    p.winch.hold_tension = get("wt", p.winch.hold_tension);
    p.winch.t_start = get("wstart", p.winch.t_start);
    p.winch.ramp = get("wramp", p.winch.ramp);
    p.target.r0[0] = get("tx", p.target.r0[0]);
    p.target.r0[1] = get("ty", p.target.r0[1]);
    p.target.v0[0] = get("tvx", p.target.v0[0]);
    p.target.v0[1] = get("tvy", p.target.v0[1]);
    p.target.w0[1] = get("twy", p.target.w0[1]);
    p.rods.r_tip_closed = get("rtip", p.rods.r_tip_closed);
    p.contact.restitution = get("e", p.contact.restitution);
    p.solver.step = get("h", p.solver.step);
    p.contact.stick_speed = get("vs", p.contact.stick_speed);
    p.contact.friction = get("mu", p.contact.friction);
    p.solver.anderson_depth = get("anderson", p.solver.anderson_depth as f64) as usize;
    p.contact.samples_per_edge = get("samples", p.contact.samples_per_edge as f64) as usize;
    p.solver.trace = get("trace", 0.0) > 0.5;
    if let Some(dir) = std::env::args().find_map(|a| a.strip_prefix("vtk=").map(String::from)) {
        p.vtk.dir = dir;
        p.vtk.interval = 0.5;
    }
    let mut plant = Plant::new(p).unwrap();
    let path_arg = |key: &str| {
        std::env::args().find_map(|a| a.strip_prefix(&format!("{key}=")).map(String::from))
    };
    if let Some(file) = path_arg("load") {
        let bytes = std::fs::read(&file).expect("load: readable state file");
        plant
            .read_state(&bytes)
            .expect("load: a state of these parameters");
    }
    if let Some(rows) = std::env::args().find_map(|a| a.strip_prefix("rows=").map(String::from)) {
        describe_rows(&plant, &rows);
    }
    let t_end = get("t_end", 20.0);
    let dt = get("dt", 0.05);
    let every = get("print", 0.25);
    let n = (t_end / dt).round() as usize;
    let k0 = (plant.time() / dt).round() as usize;
    let clock = std::time::Instant::now();
    let mut max_f: f64 = 0.0;
    let mut max_face: f64 = 0.0;
    println!("t sc_y tg_y depth radial dvy Fc_max Fface_max pts winchT");
    for k in k0 + 1..=n {
        let (f, tq) = pd_loop::pd(&plant);
        plant.set_inputs(f, tq).unwrap();
        if let Err(e) = plant.step_to(k as f64 * dt) {
            println!("{e}");
            break;
        }
        let o = plant.outputs();
        max_f = max_f
            .max(o.contact.force.norm())
            .max(plant.interval_peaks().contact_force);
        max_face = max_face.max(o.face_force);
        let t = k as f64 * dt;
        if ((t / every).round() * every - t).abs() < 1e-9 {
            let s = plant.state();
            let pocket = plant.pocket_position();
            let (mut dmin, mut kmin) = (f64::INFINITY, 0);
            for k in 0..s.x.len() / 9 {
                let r = Vector3::new(s.x[9 * k], s.x[9 * k + 1], s.x[9 * k + 2]);
                let d = (r - s.target.r).norm();
                if d < dmin {
                    dmin = d;
                    kmin = k;
                }
            }
            if get("nodes", 0.0) > 0.5 {
                let k = if get("node", -1.0) >= 0.0 {
                    get("node", 0.0) as usize
                } else {
                    kmin
                };
                println!(
                    "  nearest node {k} at {dmin:.4} m: {:?}",
                    &s.x[9 * k..9 * k + 3]
                );
            }
            println!(
                "{t:.2} {:.4} {:.4} {:.3} {:.3} {:.4} {:.1} {:.1} {} {:.1}",
                s.sc.r.y,
                s.target.r.y,
                pocket.depth,
                pocket.radial,
                pocket.velocity.y,
                max_f,
                max_face,
                o.contact.points,
                o.winch_tension
            );
            max_f = 0.0;
            max_face = 0.0;
        }
    }
    if let Some(file) = path_arg("save") {
        let mut w = netpocket::capture::state_bytes::StateWriter::default();
        plant.write_state(&mut w);
        std::fs::write(&file, &w.bytes).expect("save: writable state file");
    }
    if get("fdcheck", 0.0) > 0.5 {
        fd_check(&plant);
    }
    let st = plant.stats();
    println!(
        "wall {:.1} s, iterations {}, factorisations {}, retries {}",
        clock.elapsed().as_secs_f64(),
        st.newton_iterations,
        st.factorisations,
        st.retries
    );
}

/// Prints the net node, its coordinate (r, r_x, r_y) and component, its reference position and
/// its node sets for each Newton row of the comma-separated list `rows` (rows past the net's
/// are the spacecraft's and the target's velocities).
fn describe_rows(plant: &Plant, rows: &str) {
    let mesh = plant.mesh();
    for row in rows
        .split(',')
        .filter_map(|r| r.trim().parse::<usize>().ok())
    {
        let slot = plant.free_slot(row / 3);
        if slot == usize::MAX {
            println!("row {row}: a rigid body's velocity row");
            continue;
        }
        let (node, coord) = (slot / 3, ["r", "r_x", "r_y"][slot % 3]);
        let sets: Vec<&str> = mesh
            .node_sets
            .iter()
            .filter(|(_, v)| v.contains(&node))
            .map(|(k, _)| k.as_str())
            .collect();
        println!(
            "row {row}: node {node} {coord}[{}] at {:?} in {sets:?}",
            row % 3,
            &mesh.reference[node][..3]
        );
    }
}

/// Compares the assembled Newton matrix with central differences of the residual at Newton's
/// start of the next step, printing the largest mismatches.
fn fd_check(plant: &Plant) {
    let u0 = plant.newton_start();
    let (n, trip) = plant.newton_matrix_at(&u0);
    let mut a = std::collections::HashMap::new();
    for (i, j, v) in trip {
        *a.entry((i, j)).or_insert(0.0) += v;
    }
    let mut worst: Vec<(f64, usize, usize, f64, f64)> = Vec::new();
    for j in 0..n {
        let du = 1e-7 * (1.0 + u0[j].abs());
        let mut up = u0.clone();
        let mut um = u0.clone();
        up[j] += du;
        um[j] -= du;
        let rp = plant.newton_residual(&up);
        let rm = plant.newton_residual(&um);
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * du);
            let an = *a.get(&(i, j)).unwrap_or(&0.0);
            let err = (fd - an).abs();
            if err > 1e-3 * (1.0 + fd.abs().max(an.abs())) {
                worst.push((err, i, j, an, fd));
            }
        }
    }
    worst.sort_by(|x, y| y.0.partial_cmp(&x.0).unwrap());
    println!("fd check: n {n}, {} mismatches", worst.len());
    for w in worst.iter().take(30) {
        println!(
            "  row {} col {}: analytic {:.6e} fd {:.6e}",
            w.1, w.2, w.3, w.4
        );
    }
}

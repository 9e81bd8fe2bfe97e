//! The capture under the shared PD loop (`tests/common/pd_loop.rs`, the controller's default
//! tow), printing where the target is in the pocket every `print` seconds: time, spacecraft
//! and target y (m), depth and radial offset in the pocket (m), target-minus-spacecraft
//! velocity along y_B (m/s), the largest net-target and face-target forces since the last line
//! (N), the contact points and the cord tension (N); at the end the wall time and the Newton
//! iterations, factorisations and retries of the run.
//!
//! `cargo run --release -p netpocket --example capture_trace -- key=value ...`; `--help` lists
//! the keys ([`KEYS`]): the mesh, the run's length and steps, the winch, the target's start,
//! contact, net and solver parameters, the roundoff ensemble member of the escape bench,
//! ParaView frames, the nearest net node, the Newton trace (to stderr), the Newton rows, a
//! finite-difference check of the Newton matrix at the end, and the plant's state saved at a
//! time (`save`, `t_save`) and resumed from (`load`, with the same mesh and parameters). The
//! defaults are the escape scenario on the 1 m mesh; `es=2` is the 2 m mesh of the escape
//! bench.
use std::collections::HashMap;
use std::process::ExitCode;

use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::capture::state_bytes::StateWriter;
use netpocket::plant::Plant;

use nalgebra::Vector3;

#[path = "../tests/common/pd_loop.rs"]
#[allow(dead_code)]
mod pd_loop;

/// Every key, with its meaning and default (`--help`); a key not listed is refused.
const KEYS: [(&str, &str); 42] = [
    ("es", "element size of the net, m (1)"),
    ("t_end", "end of the run, s (20)"),
    ("dt", "communication step, s (0.05)"),
    ("print", "interval of the printed lines, s (0.25)"),
    ("winch", "winch cords on, 0/1 (1)"),
    ("wt", "cord hold tension, N (winch.hold_tension)"),
    ("wstart", "cord tension start, s (winch.t_start)"),
    ("wramp", "cord tension ramp, s (winch.ramp)"),
    ("tx", "target start x, m"),
    ("ty", "target start y, m"),
    ("tvx", "target start velocity x, m/s"),
    ("tvy", "target start velocity y, m/s"),
    ("twy", "target spin about y, rad/s"),
    (
        "member",
        "the escape bench's roundoff ensemble member k: target speed x (1 + (k-1) 1e-9) (1)",
    ),
    ("rtip", "rod tip radius closed, m (rods.r_tip_closed)"),
    ("e", "contact restitution (contact.restitution)"),
    ("mu", "contact friction coefficient (contact.friction)"),
    ("vs", "contact stick speed, m/s (contact.stick_speed)"),
    ("kc", "contact stiffness (contact.stiffness)"),
    ("exp", "contact exponent (contact.exponent)"),
    (
        "samples",
        "contact samples per element edge (contact.samples_per_edge)",
    ),
    ("nb", "net buckling load, N/m (net.buckling_load)"),
    ("shear", "net shear fraction (net.shear_fraction)"),
    ("sb", "net slack band (net.slack_band)"),
    ("cf", "net compression fraction (net.compression_fraction)"),
    ("beta", "net Rayleigh beta, s (net.rayleigh_beta)"),
    ("h", "internal step, s (solver.step)"),
    ("ri", "rho_inf of the theta-method (solver.rho_inf)"),
    ("nt", "Newton residual tolerance (solver.newton_tol)"),
    (
        "dxt",
        "Newton increment tolerance, m (solver.newton_dx_tol)",
    ),
    (
        "mi",
        "Newton iterations per step attempt (solver.max_newton_iter)",
    ),
    ("anderson", "Anderson mixing depth (solver.anderson_depth)"),
    ("th", "threads of the element loop (solver.threads)"),
    ("vtk", "directory of ParaView frames every 0.5 s (none)"),
    (
        "nodes",
        "1: with each line, the net node nearest to the target (0)",
    ),
    ("node", "K: with nodes=1, net node K instead of the nearest"),
    (
        "trace",
        "1: the Newton solver's trace to stderr, one line per event (0)",
    ),
    (
        "rows",
        "R1,R2,..: the net node, coordinate and node sets of each Newton row, at the start",
    ),
    (
        "fdcheck",
        "1: the Newton matrix against central differences of the residual, at the end (0)",
    ),
    ("save", "FILE: the plant's state at t_save written to FILE"),
    ("t_save", "the communication point of save, s"),
    (
        "load",
        "FILE: start from a state save wrote (same es and parameters); the run ends at t_end",
    ),
];

/// The keys whose value is text, not a number.
const TEXT_KEYS: [&str; 4] = ["vtk", "rows", "save", "load"];

/// The arguments: numbers by key, and the text ones ([`TEXT_KEYS`]).
struct Args {
    numbers: HashMap<String, f64>,
    text: HashMap<String, String>,
}

impl Args {
    /// Parses `key=value` arguments; Err names a malformed or unknown one.
    fn parse(args: impl Iterator<Item = String>) -> Result<Self, String> {
        let mut a = Args {
            numbers: HashMap::new(),
            text: HashMap::new(),
        };
        for arg in args {
            let (k, v) = arg
                .split_once('=')
                .ok_or_else(|| format!("'{arg}' is not key=value"))?;
            if !KEYS.iter().any(|(n, _)| *n == k) {
                return Err(format!("unknown key '{k}'"));
            }
            if TEXT_KEYS.contains(&k) {
                a.text.insert(k.into(), v.into());
            } else {
                let x = v
                    .parse()
                    .map_err(|_| format!("{k}={v}: the value is not a number"))?;
                a.numbers.insert(k.into(), x);
            }
        }
        Ok(a)
    }

    fn get(&self, k: &str, default: f64) -> f64 {
        *self.numbers.get(k).unwrap_or(&default)
    }

    /// Sets `field` to the value of `k` if it was given.
    fn set(&self, field: &mut f64, k: &str) {
        *field = self.get(k, *field);
    }

    /// Sets the count `field` to the value of `k` if it was given.
    fn set_count(&self, field: &mut usize, k: &str) {
        *field = self.get(k, *field as f64) as usize;
    }
}

fn usage() -> String {
    let mut u = String::from(
        "capture_trace [key=value ...]: the capture under the PD loop, a line every `print` s\n",
    );
    for (k, d) in KEYS {
        u.push_str(&format!("  {k:<9}{d}\n"));
    }
    u
}

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    if argv.iter().any(|a| a == "-h" || a == "--help") {
        print!("{}", usage());
        return ExitCode::SUCCESS;
    }
    match Args::parse(argv.into_iter()) {
        Ok(args) => {
            run(&args);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprint!("capture_trace: {e}\n{}", usage());
            ExitCode::from(2)
        }
    }
}

/// The plant's parameters from the arguments.
fn params(args: &Args) -> PlantParams {
    let mut p = PlantParams {
        net: NetParams::with_element_size(args.get("es", 1.0)),
        ..PlantParams::default()
    };
    p.winch.enabled = args.get("winch", 1.0) > 0.5;
    args.set(&mut p.winch.hold_tension, "wt");
    args.set(&mut p.winch.t_start, "wstart");
    args.set(&mut p.winch.ramp, "wramp");
    args.set(&mut p.target.r0[0], "tx");
    args.set(&mut p.target.r0[1], "ty");
    args.set(&mut p.target.v0[0], "tvx");
    args.set(&mut p.target.v0[1], "tvy");
    args.set(&mut p.target.w0[1], "twy");
    if let Some(&member) = args.numbers.get("member") {
        let shift = 1.0 + (member.max(1.0) - 1.0) * 1e-9;
        p.target.v0 = p.target.v0.map(|v| v * shift);
    }
    args.set(&mut p.rods.r_tip_closed, "rtip");
    args.set(&mut p.contact.restitution, "e");
    args.set(&mut p.contact.friction, "mu");
    args.set(&mut p.contact.stick_speed, "vs");
    args.set(&mut p.contact.stiffness, "kc");
    args.set(&mut p.contact.exponent, "exp");
    args.set_count(&mut p.contact.samples_per_edge, "samples");
    args.set(&mut p.net.buckling_load, "nb");
    args.set(&mut p.net.shear_fraction, "shear");
    args.set(&mut p.net.slack_band, "sb");
    args.set(&mut p.net.compression_fraction, "cf");
    args.set(&mut p.net.rayleigh_beta, "beta");
    args.set(&mut p.solver.step, "h");
    args.set(&mut p.solver.rho_inf, "ri");
    args.set(&mut p.solver.newton_tol, "nt");
    args.set(&mut p.solver.newton_dx_tol, "dxt");
    args.set_count(&mut p.solver.max_newton_iter, "mi");
    args.set_count(&mut p.solver.anderson_depth, "anderson");
    args.set_count(&mut p.solver.threads, "th");
    if let Some(dir) = args.text.get("vtk") {
        p.vtk.dir = dir.clone();
        p.vtk.interval = 0.5;
    }
    p
}

fn run(args: &Args) {
    let get = |k: &str, d: f64| args.get(k, d);
    let mut plant = Plant::new(params(args)).unwrap();
    if let Some(file) = args.text.get("load") {
        let bytes = std::fs::read(file).unwrap_or_else(|e| panic!("cannot read {file}: {e}"));
        plant.read_state(&bytes).unwrap();
        println!("loaded {file} at t {} s", plant.time());
    }
    if let Some(rows) = args.text.get("rows") {
        describe_rows(&plant, rows);
    }
    let t_end = get("t_end", 20.0);
    let dt = get("dt", 0.05);
    let every = get("print", 0.25);
    let trace = get("trace", 0.0) > 0.5;
    let t0 = plant.time();
    let n = ((t_end - t0) / dt).round() as usize;
    let clock = std::time::Instant::now();
    let mut max_f: f64 = 0.0;
    let mut max_face: f64 = 0.0;
    println!("t sc_y tg_y depth radial dvy Fc_max Fface_max pts winchT");
    for k in 1..=n {
        let (f, tq) = pd_loop::pd(&plant);
        plant.set_inputs(f, tq).unwrap();
        let t = t0 + k as f64 * dt;
        let stepped = if trace {
            plant.step_to_traced(t, &mut |line| eprintln!("{line}"))
        } else {
            plant.step_to(t)
        };
        if let Err(e) = stepped {
            println!("{e}");
            break;
        }
        let o = plant.outputs();
        max_f = max_f
            .max(o.contact.force.norm())
            .max(plant.interval_peaks().contact_force);
        max_face = max_face.max(o.face_force);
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
        if let (Some(file), Some(&ts)) = (args.text.get("save"), args.numbers.get("t_save")) {
            if (t - ts).abs() < 1e-9 {
                let mut w = StateWriter::default();
                plant.write_state(&mut w);
                std::fs::write(file, &w.bytes)
                    .unwrap_or_else(|e| panic!("cannot write {file}: {e}"));
                println!("saved {file} at t {t} s");
            }
        }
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

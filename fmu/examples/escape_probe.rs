//! Diagnostic: the escape scenario with the PD loop of tests/plant_escape.rs; saves the plant
//! state at T_SAVE to STATE_FILE, or (LOAD=1) resumes from it, in communication steps of DT
//! (s, 0.05) up to T_END. Parameters: ES, NB, SHEAR, SB, CF, BETA (net.rayleigh_beta), VS, MU, KC (contact.stiffness), EXP (contact.exponent), RE, RI, NT, DXT
//! (newton_dx_tol), MI, AD (anderson_depth), H, TH (threads), MEMBER (the bench's roundoff
//! ensemble member: target speed x (1 + (MEMBER - 1) 1e-9)). T_STOP: after loading, one `step_to(T_STOP)` (the start
//! of a failing internal step) and the state there. At the end (CMP_H overrides the step they
//! use): FD=1 checks the Newton matrix's columns against finite differences, NEWTON_CMP=1 runs
//! full Newton with the analytic and the finite-difference matrix (CMP_IT iterations, 12; with
//! REGIMES=1 it also names the Gauss points whose thread-law regime changed between iterates,
//! see [`regime_changes`]), NEWTON_PATH=1 replays the
//! solver's reuse-then-refactor path, LINE=1 samples the residual between two full-Newton
//! iterates (LINE_IT, 5) for kinks (see the functions' docs); PRINT_W=1 prints the spacecraft's
//! rate after every communication step; PRINT_DV=1 (with DT=0.005) the five largest velocity
//! changes of the net's DOFs per interval and the share of the previous one's they reverse
//! (-1: chatter); PRINT_V0=1 the committed approach speeds of the points
//! in contact every 0.25 s; ALPHA_SCAN=1 scans the first full-Newton step of the next step
//! (see [`alpha_scan`]); TAYLOR=1 measures how far the analytic matrix predicts the residual
//! along full-Newton steps, which columns are off and where the largest increments sit (see
//! [`taylor_check`]).
use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::capture::state_bytes::StateWriter;
use netpocket::plant::Plant;

#[path = "../tests/common/pd_loop.rs"]
mod pd_loop;
use pd_loop::pd;

fn env(k: &str) -> Option<f64> {
    std::env::var(k).ok().and_then(|v| v.parse().ok())
}

/// Sets `field` to the environment variable `key` when it holds a number.
fn set(field: &mut f64, key: &str) {
    if let Some(v) = env(key) {
        *field = v;
    }
}

fn main() {
    let mut net = NetParams::with_element_size(env("ES").unwrap_or(2.0));
    net.buckling_load = env("NB").unwrap_or(5.0);
    net.shear_fraction = env("SHEAR").unwrap_or(1e-3);
    set(&mut net.slack_band, "SB");
    set(&mut net.compression_fraction, "CF");
    set(&mut net.rayleigh_beta, "BETA");
    let mut p = PlantParams {
        net,
        ..PlantParams::default()
    };
    set(&mut p.contact.stick_speed, "VS");
    set(&mut p.contact.restitution, "RE");
    set(&mut p.contact.friction, "MU");
    set(&mut p.contact.stiffness, "KC");
    set(&mut p.contact.exponent, "EXP");
    set(&mut p.solver.rho_inf, "RI");
    set(&mut p.solver.newton_tol, "NT");
    set(&mut p.solver.newton_dx_tol, "DXT");
    set(&mut p.solver.step, "H");
    p.solver.trace = std::env::var_os("NETPOCKET_TRACE").is_some();
    if let Some(v) = env("TH") {
        p.solver.threads = v as usize;
    }
    if let Some(v) = env("AD") {
        p.solver.anderson_depth = v as usize;
    }
    if let Some(v) = env("MI") {
        p.solver.max_newton_iter = v as usize;
    }
    if let Some(member) = env("MEMBER") {
        // The bench's and the roundoff sweep's ensemble member: the target's speed x
        // (1 + (member - 1) 1e-9).
        let shift = 1.0 + (member.max(1.0) - 1.0) * 1e-9;
        p.target.v0 = p.target.v0.map(|v| v * shift);
    }
    let file = std::env::var("STATE_FILE").unwrap_or("/tmp/escape_state.bin".into());
    let mut plant = Plant::new(p).unwrap();
    if let Ok(path) = std::env::var("FMU_STATE") {
        // A state written by fmi2SerializeFMUstate (tools/dump_fmu_state.py): its plant with the
        // FMU's inputs; REPLAY_TO: one step_to there (the discarded step's end).
        plant = plant_of_fmu_state(&std::fs::read(&path).unwrap());
        println!("FMU state at t {}", plant.time());
        if let Some(v) = env("AD") {
            plant.params.solver.anderson_depth = v as usize;
        }
        if let Some(t) = env("REPLAY_TO") {
            if let Err(e) = plant.step_to(t) {
                println!("{e}");
            }
            println!("stats {:?}", plant.stats());
            if let Some(h) = env("CMP_H") {
                plant.params.solver.step = h;
            }
            if std::env::var_os("FD").is_some() {
                fd_check(&plant);
            }
            if std::env::var_os("NEWTON_CMP").is_some() {
                newton_compare(&plant);
            }
            if std::env::var_os("LINE").is_some() {
                residual_line(&plant);
            }
            if std::env::var_os("ELEMENTS").is_some() {
                element_extremes(&plant);
            }
            return;
        }
    }
    if std::env::var_os("LOAD").is_some() {
        plant.read_state(&std::fs::read(&file).unwrap()).unwrap();
        let st = plant.stats();
        println!(
            "loaded at t {}: it {} fac {} retries {}",
            plant.time(),
            st.newton_iterations,
            st.factorisations,
            st.retries
        );
    }
    if let Some(t) = env("T_STOP") {
        // Straight to an internal time (a failing step's start), inputs from the PD loop.
        let (f, tq) = pd(&plant);
        plant.set_inputs(f, tq).unwrap();
        if let Err(e) = plant.step_to(t) {
            println!("{e}");
        }
        let s = plant.state();
        let o = plant.outputs();
        println!(
            "at t {:.6}: sc w {:?} v {:?}; target r {:?} v {:?} w {:?}; inputs f {:?} tq {:?}; net force on sc {:?} torque {:?}; contact {:?}",
            plant.time(), s.sc.w.as_slice(), s.sc.v.as_slice(), s.target.r.as_slice(), s.target.v.as_slice(), s.target.w.as_slice(),
            s.force.as_slice(), s.torque.as_slice(), o.net_force_on_sc.as_slice(), o.net_torque_on_sc.as_slice(), o.contact
        );
        let r = plant.newton_residual(&plant.newton_start());
        println!("border residual at start {:?}", &r[r.len() - 12..]);
    }
    let t_save = env("T_SAVE");
    let t_end = env("T_END").unwrap_or(20.0);
    let clock = std::time::Instant::now();
    let t0 = plant.time();
    let dt = env("DT").unwrap_or(0.05);
    let n = ((t_end - t0) / dt).round() as usize;
    let print_dv = std::env::var_os("PRINT_DV").is_some();
    let mut last_dv: Vec<f64> = Vec::new();
    for k in 1..=n {
        let v_before = print_dv.then(|| plant.state().v.clone());
        let (f, tq) = pd(&plant);
        plant.set_inputs(f, tq).unwrap();
        if let Err(e) = plant.step_to(t0 + k as f64 * dt) {
            println!("{e}");
            break;
        }
        let s = plant.state();
        if let Some(v_before) = &v_before {
            // The largest velocity changes of the net's DOFs over the interval, and the share of
            // the previous interval's change they reverse (chatter: -1).
            let dv: Vec<f64> = s.v.iter().zip(v_before).map(|(a, b)| a - b).collect();
            let mut idx: Vec<usize> = (0..dv.len()).collect();
            idx.sort_by(|&a, &b| dv[b].abs().total_cmp(&dv[a].abs()));
            let top: Vec<String> = idx[..5]
                .iter()
                .map(|&i| {
                    let ratio = last_dv.get(i).map_or(0.0, |p| dv[i] / p);
                    format!(
                        "dof {i} (node {} slot {}) {:+.3e} ratio {ratio:+.2}",
                        i / 9,
                        (i % 9) / 3,
                        dv[i]
                    )
                })
                .collect();
            println!("t {:.4} dv {}", s.t, top.join("; "));
            last_dv = dv;
        }
        if std::env::var_os("PRINT_W").is_some() {
            println!(
                "t {:.4} w_sc {:+.6e} {:+.6e} {:+.6e} it {}",
                s.t,
                s.sc.w.x,
                s.sc.w.y,
                s.sc.w.z,
                plant.stats().newton_iterations
            );
        }
        if k % 5 == 0 && std::env::var_os("PRINT_V0").is_some() {
            // The committed approach speeds of the points in contact (m/s).
            let mut v0: Vec<f64> = plant
                .contact_memory()
                .into_iter()
                .filter(|v| *v > 0.0)
                .collect();
            v0.sort_by(|a, b| a.total_cmp(b));
            println!(
                "t {:.2} approach speeds {:?}",
                s.t,
                v0.iter().map(|v| format!("{v:.1e}")).collect::<Vec<_>>()
            );
        }
        if k % 5 == 0 {
            let c = &plant.outputs().contact;
            println!("t {:5.2} tgt y {:+.4} v {:+.4} sc y {:+.4} pts {} F {:.1} pen {:.2e} face {:.1} wall {:.1?} it {} fac {} rejected it {} fac {} retries {}",
                s.t, s.target.r.y, s.target.v.y, s.sc.r.y, c.points, c.force.norm(), c.max_penetration, plant.outputs().face_force,
                clock.elapsed(), plant.stats().newton_iterations, plant.stats().factorisations,
                plant.stats().rejected_iterations, plant.stats().rejected_factorisations, plant.stats().retries);
        }
        if let Some(ts) = t_save {
            if (s.t - ts).abs() < 1e-9 {
                let mut w = StateWriter::default();
                plant.write_state(&mut w);
                std::fs::write(&file, &w.bytes).unwrap();
                println!("saved at {}", s.t);
            }
        }
    }
    if std::env::var_os("FD").is_some() {
        fd_check(&plant);
    }
    if std::env::var_os("NEWTON_PATH").is_some() {
        newton_path(&plant);
    }
    if let Some(h) = env("CMP_H") {
        // The step of the diagnostics below (the plant's own steps used H).
        plant.params.solver.step = h;
    }
    if std::env::var_os("NEWTON_CMP").is_some() {
        newton_compare(&plant);
    }
    if std::env::var_os("LINE").is_some() {
        residual_line(&plant);
    }
    if std::env::var_os("ALPHA_SCAN").is_some() {
        alpha_scan(&plant);
    }
    if std::env::var_os("TAYLOR").is_some() {
        taylor_check(&plant);
    }
}

/// Smoothness of the residual along full-Newton directions (TAYLOR=1): full Newton with the
/// analytic matrix from the next step's start; at iterations LINE_IT (5) to LINE_IT + 3 the
/// remainder `e(a) = |r(u - a d) - (1 - a) r(u)|` for a = 1 .. 1e-5 (a smooth residual and an
/// exact matrix give `e / a^2` constant as `a` falls; a kink or a matrix error, `e / a`); at the
/// last, the nodes of the largest increments with their elements' shape, and the columns where
/// the matrix times the increment differs from central differences.
pub fn taylor_check(plant: &Plant) {
    use nalgebra::DVector;
    let mut memory = plant.contact_memory();
    let mut u = plant.newton_start();
    let its = env("LINE_IT").unwrap_or(5.0) as usize;
    for it in 0..its + 4 {
        let r = DVector::from_vec(plant.newton_residual_with_memory(&u, &mut memory));
        let a = analytic_matrix(plant, &u, &mut memory);
        let d = a.clone().lu().solve(&r).expect("singular");
        let lin = (&a * &d - &r).amax() / r.amax();
        println!(
            "it {it} |r| {:.3e} at {} |d| {:.3e} at {} linear-solve rel residual {lin:.1e}",
            r.amax(),
            r.iamax(),
            d.amax(),
            d.iamax()
        );
        if it >= its {
            for k in 0..6 {
                let al = 10f64.powi(-k);
                let up: Vec<f64> = u.iter().zip(d.iter()).map(|(x, di)| x - al * di).collect();
                let ra =
                    DVector::from_vec(plant.newton_residual_with_memory(&up, &mut memory.clone()));
                let e = &ra - &r * (1.0 - al);
                println!(
                    "   a {al:.0e}: e {:.3e} at {}  e/a {:.3e}  e/a^2 {:.3e}",
                    e.amax(),
                    e.iamax(),
                    e.amax() / al,
                    e.amax() / (al * al)
                );
            }
        }
        if it == its + 3 {
            // Where the largest net increments are: node, vector, and its elements' shape.
            let mesh = plant.mesh();
            let x = &plant.state().x;
            let n_net = u.len() - 12;
            let mut idx: Vec<usize> = (0..n_net).collect();
            idx.sort_by(|&p, &q| d[q].abs().total_cmp(&d[p].abs()));
            for &j in idx.iter().take(6) {
                let slot = plant.free_slot(j / 3);
                let node = slot / 3;
                print!(
                    "   dof {j}: node {node} vector {} comp {} d {:.3e} x {:?};",
                    slot % 3,
                    j % 3,
                    d[j],
                    &x[3 * slot..3 * slot + 3]
                );
                for (el, me) in mesh.elements.iter().enumerate() {
                    if me.nodes.contains(&node) {
                        let (area, eps_min, _, _) = element_shape(plant, el);
                        print!(" el {el} area {area:.2e} eps_min {eps_min:.2e}");
                    }
                }
                println!();
            }
            // Which columns carry the error: (A - FD)_col_j d_j, summed per group of columns.
            let fd = fd_matrix(plant, &u, &mut memory);
            let n = u.len();
            let groups = [
                ("net", 0, n - 12),
                ("sc v", n - 12, n - 9),
                ("sc w", n - 9, n - 6),
                ("target v", n - 6, n - 3),
                ("target w", n - 3, n),
            ];
            for (name, c0, c1) in groups {
                let mut c = DVector::<f64>::zeros(n);
                for j in c0..c1 {
                    for i in 0..n {
                        c[i] += (a[(i, j)] - fd[(i, j)]) * d[j];
                    }
                }
                println!(
                    "   columns {name}: (A - FD) d largest {:.3e} at row {}",
                    c.amax(),
                    c.iamax()
                );
            }
            let mut per_col: Vec<(f64, usize)> = (0..n)
                .map(|j| {
                    let m = (0..n).fold(0.0f64, |m, i| {
                        m.max(((a[(i, j)] - fd[(i, j)]) * d[j]).abs())
                    });
                    (m, j)
                })
                .collect();
            per_col.sort_by(|x, y| y.0.partial_cmp(&x.0).unwrap());
            for &(m, j) in per_col.iter().take(10) {
                let i = (0..n)
                    .max_by(|&x, &y| {
                        (a[(x, j)] - fd[(x, j)])
                            .abs()
                            .partial_cmp(&(a[(y, j)] - fd[(y, j)]).abs())
                            .unwrap()
                    })
                    .unwrap();
                println!("   col {j}: |(A-FD) d_j| {m:.3e}, d_j {:.3e}; worst row {i}: A {:.6e} FD {:.6e}", d[j], a[(i, j)], fd[(i, j)]);
            }
        }
        for (ui, di) in u.iter_mut().zip(d.iter()) {
            *ui -= di;
        }
    }
}

/// Per element, the smallest area ratio `|r_x x r_y| / |r0_x x r0_y|`, the strain range and the
/// largest |curvature| over its Gauss points at the current state (ELEMENTS=1): the ten most
/// collapsed elements.
fn element_extremes(plant: &Plant) {
    let mut rows: Vec<_> = (0..plant.mesh().elements.len())
        .map(|el| {
            let (area, eps_min, eps_max, kap) = element_shape(plant, el);
            (area, el, eps_min, eps_max, kap)
        })
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    for r in rows.iter().take(10) {
        println!(
            "element {}: area ratio min {:.3e}, strain {:.3e} .. {:.3e}, |kappa| max {:.3e} 1/m",
            r.1, r.0, r.2, r.3, r.4
        );
    }
}

/// Element `el` at the current state, over its Gauss points: the smallest area ratio
/// `|r_x x r_y| / |r0_x x r0_y|`, the smallest and largest thread strain and the largest
/// |curvature| (1/m).
fn element_shape(plant: &Plant, el: usize) -> (f64, f64, f64, f64) {
    let mesh = plant.mesh();
    let table = &mesh.tables[mesh.elements[el].table];
    let reference = &mesh.element_references[el];
    let e = mesh.element_coords(&plant.state().x, el);
    let (mut area, mut eps_min, mut eps_max, mut kap) = (f64::MAX, f64::MAX, f64::MIN, 0.0f64);
    for g in 0..table.gauss.len() {
        let (eps, k) = netpocket::ancf::element::gauss_point_strains(table, reference, &e, g);
        // |r_x x r_y| over its reference value, from the metric.
        let m = &reference.metric[g];
        let (xx, yy, xy) = (2.0 * eps[0] + m[0], 2.0 * eps[1] + m[1], eps[2] + m[2]);
        area = area.min(((xx * yy - xy * xy) / (m[0] * m[1] - m[2] * m[2])).sqrt());
        eps_min = eps_min.min(eps[0]).min(eps[1]);
        eps_max = eps_max.max(eps[0]).max(eps[1]);
        kap = kap.max(k.iter().fold(0.0f64, |m, v| m.max(v.abs())));
    }
    (area, eps_min, eps_max, kap)
}

/// The plant of a serialized NetPocket FMU state (its guid read from the bytes themselves).
fn plant_of_fmu_state(bytes: &[u8]) -> Plant {
    use netpocket_fmi::model::Model;
    let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let guid = std::str::from_utf8(&bytes[20..20 + len]).unwrap();
    let ctx = netpocket_fmi::model::InstantiateContext {
        instance_name: "replay".into(),
        kind: netpocket_fmi::model::FmuKind::CoSimulation,
        resource_dir: None,
        logging_on: false,
    };
    let template = netpocket::fmi_binding::NetPocket::instantiate(&ctx).unwrap();
    let (_, model) = netpocket_fmi::fmu_state::deserialize(bytes, guid, template).unwrap();
    model.plant().expect("an initialised plant").clone()
}

/// Full Newton for a few iterations, then the residual sampled along the segment between the
/// last two iterates (LINE=1): spikes of its second difference locate kinks of the residual.
pub fn residual_line(plant: &Plant) {
    use nalgebra::DVector;
    let mut memory = plant.contact_memory();
    let mut u = plant.newton_start();
    let its = env("LINE_IT").unwrap_or(5.0) as usize;
    let mut prev = u.clone();
    for _ in 0..its {
        let r = DVector::from_vec(plant.newton_residual_with_memory(&u, &mut memory));
        let a = analytic_matrix(plant, &u, &mut memory);
        let d = a.lu().solve(&r).expect("singular");
        prev = u.clone();
        for (ui, di) in u.iter_mut().zip(d.iter()) {
            *ui -= di;
        }
    }
    let n = 400;
    let rows: Vec<Vec<f64>> = (0..=n)
        .map(|k| {
            let s = k as f64 / n as f64;
            let up: Vec<f64> = prev.iter().zip(&u).map(|(a, b)| a + s * (b - a)).collect();
            plant.newton_residual_with_memory(&up, &mut memory.clone())
        })
        .collect();
    let m0 = prev.len() - 12;
    println!("border unknowns from {:?}", &prev[m0..]);
    println!("border unknowns to   {:?}", &u[m0..]);
    let dmax = prev
        .iter()
        .zip(&u)
        .take(m0)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    println!("largest net velocity change {dmax:.3e} m/s");
    if let Some(row) = env("LINE_ROW") {
        let row = row as usize;
        for k in (0..=n).step_by(20) {
            println!(
                "s {:.3} row {row} {:.6e}",
                k as f64 / n as f64,
                rows[k][row]
            );
        }
    }
    let m = rows[0].len();
    // Per row, the largest second difference along the segment; report the worst rows.
    let mut worst: Vec<(f64, usize, usize)> = (0..m)
        .map(|i| {
            let mut best = (0.0f64, 0usize);
            for k in 1..n {
                let d2 = (rows[k + 1][i] - 2.0 * rows[k][i] + rows[k - 1][i]).abs();
                if d2 > best.0 {
                    best = (d2, k);
                }
            }
            (best.0, i, best.1)
        })
        .collect();
    worst.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    for &(d2, i, k) in worst.iter().take(12) {
        println!(
            "row {i}: max |second difference| {d2:.3e} at s = {:.4}; row from {:.4e} to {:.4e}",
            k as f64 / n as f64,
            rows[0][i],
            rows[n][i]
        );
    }
}

/// FD check of the Newton matrix at the start of the next step (FD=1).
#[allow(dead_code)]
pub fn fd_check(plant: &Plant) {
    let mut u0 = plant.newton_start();
    let amp = env("FD_PERTURB").unwrap_or(0.0);
    for (k, x) in u0.iter_mut().enumerate() {
        *x += amp * ((k as f64 * 12.9898).sin() * 43758.5453).fract();
    }
    let (n, trip) = plant.newton_matrix_at(&u0);
    let mut a = vec![0.0; n * n];
    for (i, j, v) in trip {
        a[i * n + j] += v;
    }
    let r0 = plant.newton_residual(&u0);
    let mut cols: Vec<usize> = (n - 12..n).collect();
    cols.extend(
        (0..n - 12).step_by(if std::env::var_os("FD_ALL").is_some() {
            1
        } else {
            37
        }),
    );
    for &j in &cols {
        let eps = 1e-6 * (1.0 + u0[j].abs());
        let mut up = u0.clone();
        up[j] += eps;
        let mut um = u0.clone();
        um[j] -= eps;
        let rp = plant.newton_residual(&up);
        let rm = plant.newton_residual(&um);
        let mut worst = (0usize, 0.0f64, 0.0, 0.0);
        let mut colmax: f64 = 0.0;
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * eps);
            colmax = colmax.max(fd.abs()).max(a[i * n + j].abs());
            let d = (fd - a[i * n + j]).abs();
            if d > worst.1 {
                worst = (i, d, fd, a[i * n + j]);
            }
        }
        let _ = &r0;
        println!(
            "col {j}: worst row {} |fd-J| {:.3e} (fd {:.4e} J {:.4e}) col max {:.3e}",
            worst.0, worst.1, worst.2, worst.3, colmax
        );
    }
}

/// The dense Newton matrix at `u` with the step's approach speeds `memory` (filled in for
/// points met for the first time, as in the plant's own iteration).
fn analytic_matrix(plant: &Plant, u: &[f64], memory: &mut [f64]) -> nalgebra::DMatrix<f64> {
    let (n, trip) = plant.newton_matrix_with_memory(u, memory);
    dense(n, &trip)
}

/// The `n x n` matrix of `(row, col, value)` triplets (summed).
fn dense(n: usize, trip: &[(usize, usize, f64)]) -> nalgebra::DMatrix<f64> {
    let mut a = nalgebra::DMatrix::zeros(n, n);
    for &(i, j, v) in trip {
        a[(i, j)] += v;
    }
    a
}

/// The central-difference matrix of the residual at `u`, the approach speeds frozen at `u`'s.
fn fd_matrix(plant: &Plant, u: &[f64], memory: &mut [f64]) -> nalgebra::DMatrix<f64> {
    plant.newton_residual_with_memory(u, memory);
    let n = u.len();
    let mut a = nalgebra::DMatrix::zeros(n, n);
    for j in 0..n {
        let eps = 1e-6 * (1.0 + u[j].abs());
        let mut up = u.to_vec();
        up[j] += eps;
        let rp = plant.newton_residual_with_memory(&up, &mut memory.to_vec());
        up[j] -= 2.0 * eps;
        let rm = plant.newton_residual_with_memory(&up, &mut memory.to_vec());
        for i in 0..n {
            a[(i, j)] = (rp[i] - rm[i]) / (2.0 * eps);
        }
    }
    a
}

/// Full Newton from the next step's start (NEWTON_CMP=1), once with the analytic matrix and
/// once with the central-difference one, the approach speeds frozen as in the plant: the
/// residual per iteration (quadratic convergence of both = an exact Jacobian).
pub fn newton_compare(plant: &Plant) {
    use nalgebra::DVector;
    for (name, use_fd) in [("analytic", false), ("fd", true)] {
        let mut memory = plant.contact_memory();
        let mut u = plant.newton_start();
        let mut prev_regimes: Vec<[u8; 2]> = Vec::new();
        for it in 0..env("CMP_IT").unwrap_or(12.0) as usize {
            let r = DVector::from_vec(plant.newton_residual_with_memory(&u, &mut memory));
            println!("{name} it {it} |r| {:.3e} at {}", r.amax(), r.iamax());
            if std::env::var_os("REGIMES").is_some() {
                regime_changes(plant, &u, &mut prev_regimes);
            }
            let a = if use_fd {
                fd_matrix(plant, &u, &mut memory)
            } else {
                analytic_matrix(plant, &u, &mut memory)
            };
            let d = a.lu().solve(&r).expect("singular");
            for (ui, di) in u.iter_mut().zip(d.iter()) {
                *ui -= di;
            }
        }
    }
}

/// The thread law's regime of both directions at every Gauss point of the θ-point of `u`
/// (0 plateau, 1 compressive knee, 2 slack band, 3 taut; knee `N_b / (c A11)` and band
/// `net.slack_band`), and the Gauss points (element, point) that changed regime since `prev`;
/// a star marks an element with a node held by the spacecraft (root ring or rod seam).
fn regime_changes(plant: &Plant, u: &[f64], prev: &mut Vec<[u8; 2]>) {
    let net = &plant.params.net;
    let knee = net.buckling_load / (net.compression_fraction * net.membrane_stiffness());
    let band = net.slack_band;
    let regime = |e: f64| -> u8 {
        if e < -3.0 * knee {
            0
        } else if e < 0.0 {
            1
        } else if e < band {
            2
        } else {
            3
        }
    };
    let now: Vec<[u8; 2]> = plant
        .theta_strains(u)
        .iter()
        .map(|e| [regime(e[0]), regime(e[1])])
        .collect();
    if prev.len() == now.len() {
        // Elements with a node held by the spacecraft (ring or rod seam) are starred.
        let n_free = (u.len() - 12) / 3;
        let mut free = vec![false; plant.state().x.len() / 3];
        for k in 0..n_free {
            free[plant.free_slot(k)] = true;
        }
        let held = |el: usize| {
            plant.mesh().elements[el]
                .nodes
                .iter()
                .any(|&n| (3 * n..3 * n + 3).any(|s| !free[s]))
        };
        let changed: Vec<String> = now
            .iter()
            .zip(prev.iter())
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| {
                let star = if held(i / 9) { "*" } else { "" };
                format!("{}{star}.{}:{:?}->{:?}", i / 9, i % 9, b, a)
            })
            .collect();
        let mut counts = [0usize; 4];
        for r in now.iter().flatten() {
            counts[*r as usize] += 1;
        }
        println!(
            "  regimes {counts:?}; changed {}: {}",
            changed.len(),
            changed.join(" ")
        );
    }
    *prev = now;
}

/// The solver's path at one step (NEWTON_PATH=1): a fresh matrix at the start, three steps with
/// it reused, then the fresh Newton step at that iterate solved with the plant's bordered solver,
/// a dense LU of the analytic matrix and a dense LU of the central-difference matrix, and how
/// far the membrane strains move in that step (crossings of the tension-only law's switches).
pub fn newton_path(plant: &Plant) {
    use nalgebra::DVector;
    use netpocket::plant::linear_solver::{Factorised, SymbolicCache};
    let cache = SymbolicCache::default();
    let mut memory = plant.contact_memory();
    let mut u = plant.newton_start();
    let n = u.len();
    let (_, t0) = plant.newton_matrix_with_memory(&u, &mut memory);
    let f0 = Factorised::new(n, &t0, &cache).unwrap();
    for it in 0..3 {
        let mut r = plant.newton_residual_with_memory(&u, &mut memory);
        println!(
            "reuse it {it} |r| {:.3e}",
            DVector::from_vec(r.clone()).amax()
        );
        f0.solve(&mut r).unwrap();
        for (ui, d) in u.iter_mut().zip(&r) {
            *ui -= d;
        }
    }
    let r = plant.newton_residual_with_memory(&u, &mut memory);
    let rv = DVector::from_vec(r.clone());
    println!("at iterate |r| {:.3e}", rv.amax());
    let (_, t1) = plant.newton_matrix_with_memory(&u, &mut memory);
    let a = dense(n, &t1);
    let fd = fd_matrix(plant, &u, &mut memory);
    let mut d_plant = r.clone();
    Factorised::new(n, &t1, &cache)
        .unwrap()
        .solve(&mut d_plant)
        .unwrap();
    let sv = a.clone().svd(false, false).singular_values;
    println!(
        "analytic matrix: sigma max {:.3e} min {:.3e}",
        sv.max(),
        sv.min()
    );
    let d_plant = DVector::from_vec(d_plant);
    let after =
        |d: &DVector<f64>| -> Vec<f64> { u.iter().zip(d.iter()).map(|(a, b)| a - b).collect() };
    // Membrane strains along the plant's step: the tension-only law switches at 0 (slack), at
    // net.slack_band (taut), and saturates below -N_b / (c A11) (buckled).
    let net = &plant.params.net;
    let buckled = -net.buckling_load / (net.compression_fraction * net.membrane_stiffness());
    let (ea, eb) = (
        plant.theta_strains(&u),
        plant.theta_strains(&after(&d_plant)),
    );
    let mut crossings = [0usize; 3];
    let mut biggest = (0usize, 0.0f64);
    for (g, (x, y)) in ea.iter().zip(&eb).enumerate() {
        for c in 0..2 {
            let (p, q) = (x[c], y[c]);
            crossings[0] += usize::from((p > 0.0) != (q > 0.0));
            crossings[1] += usize::from((p > net.slack_band) != (q > net.slack_band));
            crossings[2] += usize::from((p < buckled) != (q < buckled));
            if (p - q).abs() > biggest.1 {
                biggest = (g, (p - q).abs());
            }
        }
    }
    println!(
        "Gauss points crossing 0: {}, the slack band: {}, the buckling strain {buckled:.2e}: {}; largest strain change {:.3e} (point {}: {:?} -> {:?})",
        crossings[0], crossings[1], crossings[2], biggest.1, biggest.0, ea[biggest.0], eb[biggest.0]
    );
    for (name, d) in [
        ("plant", d_plant.clone()),
        ("dense", a.lu().solve(&rv).unwrap()),
        ("fd", fd.lu().solve(&rv).unwrap()),
    ] {
        let r1 =
            DVector::from_vec(plant.newton_residual_with_memory(&after(&d), &mut memory.clone()));
        println!(
            "{name}: |delta| {:.3e} at {} -> |r| {:.3e} at {}",
            d.amax(),
            d.iamax(),
            r1.amax(),
            r1.iamax()
        );
    }
}

/// Where the first full-Newton step of the next internal step goes wrong (ALPHA_SCAN=1).
///
/// With `Δ` the full-Newton increment at the step's start `u0` (dense LU of the analytic
/// matrix), it prints: the converged step's largest velocity change per slot kind (the plant's
/// own solver, for scale); the eight largest entries of `Δ` with their slot, node and the strain
/// range of the node's elements; `|r(u0 - Δ)|` with every net entry of `Δ` clipped to ±cap; and
/// for `α = 2^-k` the residual by block against the linear model's `(1 - α) |r0|`, with how many
/// Gauss-point thread strains change regime (compressed `e <= 0`, the tension ramp
/// `0 < e < net.slack_band`, taut) between `u0` and `u0 - α Δ`.
pub fn alpha_scan(plant: &Plant) {
    use nalgebra::DVector;
    let mut memory = plant.contact_memory();
    let u0 = plant.newton_start();
    let n = u0.len();
    let n_net = n - 12;
    let r0 = DVector::from_vec(plant.newton_residual_with_memory(&u0, &mut memory));
    let d = analytic_matrix(plant, &u0, &mut memory)
        .lu()
        .solve(&r0)
        .expect("singular");
    let e0 = plant.theta_strains(&u0);
    let residual_at = |u: &[f64]| {
        let mut mem = memory.clone();
        DVector::from_vec(plant.newton_residual_with_memory(u, &mut mem))
    };

    // The converged step, for scale: global slot coordinate (i / 3) % 3 is 0 for positions.
    let mut next = plant.clone();
    next.step_to(plant.time() + plant.params.solver.step)
        .unwrap();
    let (v0, v1) = (&plant.state().v, &next.state().v);
    let (mut pos, mut grad) = (0.0f64, 0.0f64);
    for i in 0..v0.len() {
        let dv = (v1[i] - v0[i]).abs();
        if (i / 3) % 3 == 0 {
            pos = pos.max(dv);
        } else {
            grad = grad.max(dv);
        }
    }
    println!("converged step: max |dv| position slots {pos:.3e} m/s, slope slots {grad:.3e} 1/s");

    // The largest increments: unknowns 3k..3k+3 are the free slot plant.free_slot(k).
    let mesh = plant.mesh();
    let mut order: Vec<usize> = (0..n_net).collect();
    order.sort_by(|&a, &b| d[b].abs().total_cmp(&d[a].abs()));
    for &i in order.iter().take(8) {
        let slot = plant.free_slot(i / 3);
        let node = slot / 3;
        let elements: Vec<String> = (0..mesh.elements.len())
            .filter(|&el| mesh.elements[el].nodes.contains(&node))
            .map(|el| {
                let gauss = &e0[9 * el..9 * el + 9];
                let lo = gauss.iter().fold(f64::MAX, |m, e| m.min(e[0]).min(e[1]));
                let hi = gauss.iter().fold(f64::MIN, |m, e| m.max(e[0]).max(e[1]));
                format!("{el} [{lo:.1e}, {hi:.1e}]")
            })
            .collect();
        println!(
            "increment {i}: {:.2e} (residual {:.2e}) slot {slot} = node {node} {}, component {}; elements (strain range) {}",
            d[i],
            r0[i],
            ["r", "r_x", "r_y"][slot % 3],
            i % 3,
            elements.join(", ")
        );
    }

    for cap in [f64::INFINITY, 30.0, 10.0, 3.0, 1.0] {
        let u: Vec<f64> = (0..n)
            .map(|i| {
                u0[i]
                    - if i < n_net {
                        d[i].clamp(-cap, cap)
                    } else {
                        d[i]
                    }
            })
            .collect();
        let clipped = d.iter().take(n_net).filter(|x| x.abs() > cap).count();
        let r = residual_at(&u);
        println!(
            "net increments clipped to {cap}: {clipped} clipped, |r| {:.3e} at {}",
            r.amax(),
            r.iamax()
        );
    }

    let band = plant.params.net.slack_band;
    let regime = |e: f64| usize::from(e > 0.0) + usize::from(e >= band);
    for k in 0..14 {
        let alpha = 0.5f64.powi(k);
        let u: Vec<f64> = u0
            .iter()
            .zip(d.iter())
            .map(|(x, di)| x - alpha * di)
            .collect();
        let r = residual_at(&u);
        // changes[a + b - 1]: compressed <-> ramp, compressed <-> taut, ramp <-> taut.
        let mut changes = [0usize; 3];
        let mut max_de = 0.0f64;
        for (p, q) in e0.iter().zip(&plant.theta_strains(&u)) {
            for c in 0..2 {
                let (a, b) = (regime(p[c]), regime(q[c]));
                if a != b {
                    changes[a + b - 1] += 1;
                }
                max_de = max_de.max((p[c] - q[c]).abs());
            }
        }
        let block = |a: usize, b: usize| r.rows(a, b - a).amax();
        println!(
            "alpha 2^-{k}: |r| {:.3e} (linear model {:.3e}): net {:.2e}, spacecraft v {:.2e} w {:.2e}, target {:.2e}; regime changes compressed-ramp {}, compressed-taut {}, ramp-taut {}; max |d eps| {max_de:.2e}",
            r.amax(),
            (1.0 - alpha) * r0.amax(),
            block(0, n_net),
            block(n_net, n_net + 3),
            block(n_net + 3, n_net + 6),
            block(n_net + 6, n),
            changes[0],
            changes[1],
            changes[2]
        );
    }
}

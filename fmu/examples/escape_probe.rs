//! Diagnostic: the escape scenario with the PD loop of tests/plant_escape.rs; saves the plant
//! state at T_SAVE to STATE_FILE, or (LOAD=1) resumes from it. Env: NB, SHEAR, SB, CF, T_END.
use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::capture::state_bytes::StateWriter;
use netpocket::plant::Plant;

#[path = "../tests/common/pd_loop.rs"]
mod pd_loop;
use pd_loop::pd;

fn env(k: &str) -> Option<f64> {
    std::env::var(k).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let mut net = NetParams::with_element_size(env("ES").unwrap_or(2.0));
    net.buckling_load = env("NB").unwrap_or(5.0);
    net.shear_fraction = env("SHEAR").unwrap_or(1e-3);
    if let Some(v) = env("SB") {
        net.slack_band = v;
    }
    if let Some(v) = env("CF") {
        net.compression_fraction = v;
    }
    let mut p = PlantParams {
        net,
        ..PlantParams::default()
    };
    if let Some(v) = env("VS") {
        p.contact.stick_speed = v;
    }
    if let Some(v) = env("MU") {
        p.contact.friction = v;
    }
    if let Some(v) = env("NT") {
        p.solver.newton_tol = v;
    }
    if let Some(v) = env("MI") {
        p.solver.max_newton_iter = v as usize;
    }
    if let Some(v) = env("H") {
        p.solver.step = v;
    }
    let file = std::env::var("STATE_FILE").unwrap_or("/tmp/escape_state.bin".into());
    let mut plant = Plant::new(p).unwrap();
    if std::env::var_os("LOAD").is_some() {
        plant.read_state(&std::fs::read(&file).unwrap()).unwrap();
    }
    let t_save = env("T_SAVE");
    let t_end = env("T_END").unwrap_or(20.0);
    let clock = std::time::Instant::now();
    let t0 = plant.time();
    let n = ((t_end - t0) / 0.05).round() as usize;
    for k in 1..=n {
        let (f, tq) = pd(&plant);
        plant.set_inputs(f, tq).unwrap();
        if let Err(e) = plant.step_to(t0 + k as f64 * 0.05) {
            println!("{e}");
            break;
        }
        let s = plant.state();
        if k % 5 == 0 {
            let c = &plant.outputs().contact;
            println!("t {:5.2} tgt y {:+.4} v {:+.4} sc y {:+.4} pts {} F {:.1} pen {:.2e} wall {:.1?} it {} fac {} retries {}",
                s.t, s.target.r.y, s.target.v.y, s.sc.r.y, c.points, c.force.norm(), c.max_penetration,
                clock.elapsed(), plant.stats().newton_iterations, plant.stats().factorisations, plant.stats().retries);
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

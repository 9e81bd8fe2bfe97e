//! Bench binary: wall time, CPU time and real-time factor of the 20 s escape scenario
//! (system.md) on the 2 m, 1 m and 0.5 m meshes, with the escape test's PD loop on the
//! spacecraft (tests/common/pd_loop.rs).
//! `cargo bench -p netpocket --bench escape [-- 2 1 0.5]` (element sizes in m; default 2 1).
//! `NETPOCKET_BENCH_WALL` (s, default 900): a run still going after this wall time stops and
//! reports how far it got; `NETPOCKET_BENCH_COMPRESSION` overrides `net.compression_fraction`;
//! `NETPOCKET_BENCH_REPEAT` (default 1) runs each mesh that many times and prints the minimum
//! and median of the wall and CPU times.
//!
//! Why CPU time and repeats: on the project's shared 2-core machine the wall time of one and
//! the same run (same iterations, same factorisations, bit-identical trajectory) scatters by
//! more than 10 % from run to run and by up to 2x from day to day. The Newton iteration and
//! factorisation counts are deterministic and compare across machines; the CPU time (user +
//! system of the process, all threads) is what the run cost on this one.

use std::time::Instant;

use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::plant::Plant;

#[path = "../tests/common/pd_loop.rs"]
mod pd_loop;
use pd_loop::pd;

/// User + system CPU time of this process so far (s), all threads (getrusage).
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } != 0 {
        return f64::NAN;
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + 1e-6 * t.tv_usec as f64;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}

/// The minimum and the median of `v` (not empty).
fn min_median(v: &[f64]) -> (f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    let median = if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    };
    (s[0], median)
}

fn main() {
    let sizes: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![2.0, 1.0]
    } else {
        sizes
    };
    let t_end = 20.0;
    let dt = 0.05;
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let wall_cap = env("NETPOCKET_BENCH_WALL").unwrap_or(900.0);
    let compression = env("NETPOCKET_BENCH_COMPRESSION");
    for size in sizes {
        let mut params = PlantParams {
            net: NetParams::with_element_size(size),
            ..PlantParams::default()
        };
        if let Some(c) = compression {
            params.net.compression_fraction = c;
        }
        let repeat = env("NETPOCKET_BENCH_REPEAT").map_or(1, |r| r.max(1.0) as usize);
        let (mut walls, mut cpus) = (Vec::new(), Vec::new());
        for run in 1..=repeat {
            let mut plant = match Plant::new(params.clone()) {
                Ok(p) => p,
                Err(e) => {
                    println!("mesh {size} m: refused: {e}");
                    break;
                }
            };
            let clock = Instant::now();
            let cpu0 = cpu_seconds();
            let n = (t_end / dt) as usize;
            let mut failed = None;
            for k in 1..=n {
                let (f, tq) = pd(&plant);
                plant.set_inputs(f, tq).expect("finite PD inputs");
                if let Err(e) = plant.step_to(k as f64 * dt) {
                    failed = Some(e.to_string());
                    break;
                }
                if clock.elapsed().as_secs_f64() > wall_cap {
                    failed = Some(format!("wall time cap {wall_cap} s reached"));
                    break;
                }
            }
            let wall = clock.elapsed().as_secs_f64();
            let cpu = cpu_seconds() - cpu0;
            walls.push(wall);
            cpus.push(cpu);
            let st = plant.stats();
            println!(
                "escape 20 s, mesh {size} m ({} net DOF, compression fraction {}), run {run} of {repeat}: wall {wall:.1} s, CPU {cpu:.1} s ({} threads), real-time factor {:.3} (sim/wall), steps {}, newton {}, LU {}, retries {}{}",
                plant.mesh().dof_count(),
                plant.params.net.compression_fraction,
                plant.params.solver.threads,
                plant.time() / wall,
                st.steps,
                st.newton_iterations,
                st.factorisations,
                st.retries,
                failed.map(|e| format!(", STOPPED at {:.2} s: {e}", plant.time())).unwrap_or_default()
            );
        }
        if walls.len() > 1 {
            let ((w_min, w_med), (c_min, c_med)) = (min_median(&walls), min_median(&cpus));
            println!(
                "mesh {size} m over {} runs: wall min {w_min:.1} s, median {w_med:.1} s; CPU min {c_min:.1} s, median {c_med:.1} s",
                walls.len()
            );
        }
    }
}

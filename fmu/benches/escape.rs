//! Bench binary: wall time, CPU time and real-time factor of the 20 s escape scenario
//! (docs/design/system.md §8) on the 2 m, 1 m and 0.5 m meshes, with the escape test's PD loop on the
//! spacecraft (tests/common/pd_loop.rs).
//! `cargo bench -p netpocket --bench escape [-- 2 1 0.5]` (element sizes in m; default 2 1).
//! `NETPOCKET_BENCH_WALL` (s, default 900): a run still going after this wall time stops and
//! reports how far it got; `NETPOCKET_BENCH_COMPRESSION` overrides `net.compression_fraction`;
//! `NETPOCKET_BENCH_REPEAT` (default 1) runs each mesh that many times and prints the minimum
//! and median of the wall and CPU times. `NETPOCKET_BENCH_ENSEMBLE=m` makes those repeats a
//! roundoff ensemble instead, from member `m` (1 is the scenario itself): member `k` starts the
//! target at `(1 + (k-1) 1e-9)` times its speed (as `tools/sweeps/escape_roundoff.toml`), a
//! change no scenario could specify that still moves the count of hard Newton steps over 20 s
//! by +-15 %: one run's cost is a sample.
//!
//! Each run also prints a table of its three segments (free flight of the net before the first
//! contact, capture in contact up to the tow's start, tow): simulated, wall and CPU time, wall
//! time per simulated second, and the Newton iterations and factorisations per internal step.
//!
//! Why CPU time and repeats: on the project's shared 2-core machine the wall time of one and
//! the same run (same iterations, same factorisations, bit-identical trajectory) scatters by
//! more than 10 % from run to run and by up to 2x from day to day. The Newton iteration and
//! factorisation counts are deterministic and compare across machines; the CPU time (user +
//! system of the process, all threads) is what the run cost on this one.

use std::time::Instant;

use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::capture::sequence::Phase;
use netpocket::plant::{Plant, SolverStats};

#[path = "../tests/common/pd_loop.rs"]
mod pd_loop;
use pd_loop::pd;

/// The run's segments in the bench's table: the net's free flight before the first contact,
/// the capture with the target in contact (up to the tow's start) and the tow.
const SEGMENT_NAMES: [&str; 3] = [
    "free flight (before contact)",
    "capture (in contact)",
    "tow",
];

/// Time and solver work spent in one segment of the run.
#[derive(Clone, Copy, Default)]
struct Segment {
    /// Simulated time (s).
    sim: f64,
    /// Wall time (s).
    wall: f64,
    /// CPU time, all threads (s).
    cpu: f64,
    /// Internal steps, Newton iterations and factorisations (of completed steps).
    steps: u64,
    newton: u64,
    lu: u64,
    /// Newton iterations and factorisations of failed step attempts.
    rejected_newton: u64,
    rejected_lu: u64,
}

impl Segment {
    /// Adds one communication step that took `wall` and `cpu` seconds to advance `sim` seconds,
    /// with the solver statistics before (`s0`) and after (`s1`) it.
    fn add(&mut self, sim: f64, wall: f64, cpu: f64, s0: &SolverStats, s1: &SolverStats) {
        self.sim += sim;
        self.wall += wall;
        self.cpu += cpu;
        self.steps += s1.steps - s0.steps;
        self.newton += s1.newton_iterations - s0.newton_iterations;
        self.lu += s1.factorisations - s0.factorisations;
        self.rejected_newton += s1.rejected_iterations - s0.rejected_iterations;
        self.rejected_lu += s1.rejected_factorisations - s0.rejected_factorisations;
    }
}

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
        let ensemble = env("NETPOCKET_BENCH_ENSEMBLE").map(|m| m.max(1.0) as usize);
        let (mut walls, mut cpus) = (Vec::new(), Vec::new());
        for run in 1..=repeat {
            let mut run_params = params.clone();
            if let Some(first) = ensemble {
                let member = first + run - 1;
                let shift = 1.0 + (member - 1) as f64 * 1e-9;
                run_params.target.v0 = run_params.target.v0.map(|v| v * shift);
            }
            let mut plant = match Plant::new(run_params) {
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
            let mut segments = [Segment::default(); 3];
            let mut touched = false;
            for k in 1..=n {
                let (f, tq) = pd(&plant);
                plant.set_inputs(f, tq).expect("finite PD inputs");
                let (t0, w0, c0) = (plant.time(), clock.elapsed().as_secs_f64(), cpu_seconds());
                let s0 = plant.stats().clone();
                let result = plant.step_to(k as f64 * dt);
                touched |= plant.outputs().contact.points > 0;
                let seg = match (touched, plant.phase()) {
                    (_, Phase::Tow) => 2,
                    (true, Phase::Capture) => 1,
                    (false, Phase::Capture) => 0,
                };
                segments[seg].add(
                    plant.time() - t0,
                    clock.elapsed().as_secs_f64() - w0,
                    cpu_seconds() - c0,
                    &s0,
                    plant.stats(),
                );
                if let Err(e) = result {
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
                "escape 20 s, mesh {size} m ({} net DOF, compression fraction {}), run {run} of {repeat}{}: wall {wall:.1} s, CPU {cpu:.1} s ({} threads), real-time factor {:.3} (sim/wall), steps {}, newton {}, LU {}, retries {} (their newton {}, LU {}){}",
                plant.mesh().dof_count(),
                plant.params.net.compression_fraction,
                ensemble.map(|m| format!(" (ensemble member {})", m + run - 1)).unwrap_or_default(),
                plant.params.solver.threads,
                plant.time() / wall,
                st.steps,
                st.newton_iterations,
                st.factorisations,
                st.retries,
                st.rejected_iterations,
                st.rejected_factorisations,
                failed.map(|e| format!(", STOPPED at {:.2} s: {e}", plant.time())).unwrap_or_default()
            );
            println!("  segment                         sim s   wall s   CPU s  wall/sim   steps  newton/step  LU/step  rejected newton/step  LU/step");
            for (name, g) in SEGMENT_NAMES.iter().zip(&segments) {
                if g.steps > 0 {
                    println!(
                        "  {name:<30} {:>6.2} {:>8.1} {:>7.1} {:>9.2} {:>7} {:>12.2} {:>8.2} {:>21.2} {:>8.2}",
                        g.sim,
                        g.wall,
                        g.cpu,
                        g.wall / g.sim,
                        g.steps,
                        g.newton as f64 / g.steps as f64,
                        g.lu as f64 / g.steps as f64,
                        g.rejected_newton as f64 / g.steps as f64,
                        g.rejected_lu as f64 / g.steps as f64,
                    );
                }
            }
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

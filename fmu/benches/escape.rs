//! Bench binary: wall time and real-time factor of the 20 s escape scenario (system.md) on the
//! 2 m, 1 m and 0.5 m meshes, with the escape test's PD loop on the spacecraft
//! (tests/common/pd_loop.rs).
//! `cargo bench -p netpocket --bench escape [-- 2 1 0.5]` (element sizes in m; default 2 1).
//! `NETPOCKET_BENCH_WALL` (s, default 900): a run still going after this wall time stops and
//! reports how far it got; `NETPOCKET_BENCH_COMPRESSION` overrides `net.compression_fraction`.

use std::time::Instant;

use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::plant::Plant;

#[path = "../tests/common/pd_loop.rs"]
mod pd_loop;
use pd_loop::pd;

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
        let mut plant = match Plant::new(params) {
            Ok(p) => p,
            Err(e) => {
                println!("mesh {size} m: refused: {e}");
                continue;
            }
        };
        let clock = Instant::now();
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
        let st = plant.stats();
        println!(
            "escape 20 s, mesh {size} m ({} net DOF, compression fraction {}): wall {wall:.1} s, real-time factor {:.3} (sim/wall), steps {}, newton {}, LU {}, retries {}{}",
            plant.mesh().dof_count(),
            plant.params.net.compression_fraction,
            plant.time() / wall,
            st.steps,
            st.newton_iterations,
            st.factorisations,
            st.retries,
            failed.map(|e| format!(", STOPPED at {:.2} s: {e}", plant.time())).unwrap_or_default()
        );
    }
}

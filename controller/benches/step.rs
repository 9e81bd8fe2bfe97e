//! Cost of one controller evaluation: a 1 ms and a 10 ms co-simulation step (observer RK4 at
//! 1 ms inside), the output evaluation alone, and the model-exchange derivative, in mode 5.

use std::hint::black_box;

use attitude_controller::{Controller, ControllerParams, Inputs, Mode};
use criterion::{criterion_group, criterion_main, Criterion};

fn inputs() -> Inputs {
    Inputs {
        q: [0.999_999_9, 1e-4, -2e-4, 3e-4],
        w: [1e-4, -2e-4, 5e-5],
        r: [0.01, 0.3, -0.02],
        v: [0.0, 0.05, 0.0],
        torque_est: [3.0, -12.0, 5.0],
    }
}

fn bench(c: &mut Criterion) {
    let x = inputs();
    for mode in [Mode::FfFtsmcEso, Mode::Smc] {
        let params = ControllerParams {
            mode,
            ..ControllerParams::default()
        };
        let mut ctl = Controller::new(params).unwrap();
        ctl.initialise(&x).unwrap();
        let mut t = 2.0;
        c.bench_function(&format!("step 1 ms, mode {}", mode.index()), |b| {
            b.iter(|| {
                let out = ctl.step(t, 1e-3, black_box(&x)).unwrap();
                t += 1e-3;
                black_box(out)
            })
        });
    }
    let mut ctl = Controller::new(ControllerParams::default()).unwrap();
    ctl.initialise(&x).unwrap();
    let mut t = 2.0;
    c.bench_function("step 10 ms (10 observer sub-steps), mode 5", |b| {
        b.iter(|| {
            let out = ctl.step(t, 1e-2, black_box(&x)).unwrap();
            t += 1e-2;
            black_box(out)
        })
    });
    c.bench_function("outputs, mode 5", |b| {
        b.iter(|| black_box(ctl.outputs(3.0, black_box(&x)).unwrap()))
    });
    c.bench_function("derivatives (model exchange), mode 5", |b| {
        b.iter(|| black_box(ctl.derivatives(3.0, black_box(&x)).unwrap()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

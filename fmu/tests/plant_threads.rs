//! `solver.threads` only changes how the net's element loop is shared out, not the arithmetic:
//! the element runs are fixed and summed in order, so a plant on 1, 2 or 3 threads reaches the
//! bit-identical state (the property a restored FMU state relies on), through contact.

use netpocket::capture::params::{NetParams, PlantParams, TargetParams};
use netpocket::capture::state_bytes::StateWriter;
use netpocket::plant::Plant;

/// The state bytes after 0.3 s of a target thrown into the coarse pocket's +x panel.
fn state_after(threads: usize) -> (Vec<u8>, usize) {
    let mut p = PlantParams {
        net: NetParams::with_element_size(2.0),
        ..PlantParams::default()
    };
    p.solver.threads = threads;
    let radius = p.target.shape.bounding_radius();
    p.target = TargetParams {
        r0: [p.rods.inradius() - radius - 0.02, -7.0, 0.0],
        v0: [0.5, 0.0, 0.0],
        ..p.target.clone()
    };
    let mut plant = Plant::new(p).unwrap();
    let mut contact_steps = 0;
    for k in 1..=30 {
        plant.step_to(0.01 * k as f64).unwrap();
        contact_steps += usize::from(plant.outputs().contact.points > 0);
    }
    let mut w = StateWriter::default();
    plant.write_state(&mut w);
    (w.bytes, contact_steps)
}

#[test]
fn thread_count_does_not_change_a_bit() {
    let (one, contact) = state_after(1);
    assert!(contact > 0, "the run never touched the target");
    for threads in [2, 3] {
        assert!(
            state_after(threads).0 == one,
            "{threads} threads differ from 1"
        );
    }
}

#[test]
fn zero_threads_are_refused_by_name() {
    let mut p = PlantParams::default();
    p.solver.threads = 0;
    let err = Plant::new(p).unwrap_err().to_string();
    assert!(err.contains("solver.threads"), "{err}");
}

//! `solver.threads` only changes how the net's element loop is shared out, not the arithmetic:
//! the element runs are fixed and summed in order, so a plant on 1, 2 or 3 threads reaches the
//! bit-identical state (the property a restored FMU state relies on), through contact.

use netpocket::capture::params::PlantParams;
use netpocket::capture::state_bytes::StateWriter;
use netpocket::plant::Plant;

#[path = "common/thrown.rs"]
mod thrown;
use thrown::{run_thrown, thrown_params};

/// The state bytes after 0.3 s of the thrown target, and the steps in contact.
fn state_after(threads: usize) -> (Vec<u8>, usize) {
    let (plant, contact_steps) = run_thrown(thrown_params(|p| p.solver.threads = threads));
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

//! Persistent helper threads for the element loop's fork-join.
//!
//! With `solver.threads` > 1 the net's element loop is shared between the calling thread and
//! helpers ([`super::ELEMENT_RUNS`] fixed runs, summed in run order, so the result does not
//! depend on the thread count). A helper is started on first use and kept for the life of the
//! plant: it sleeps in a blocking channel receive between jobs (it never spins, so instances
//! side by side in one host do not steal each other's cores), and its thread-local buffers (the
//! element tangent's pairs, the matrix kernels' packing space) are set up once.
//!
//! It replaces a `std::thread::scope` spawn per evaluation, which cost more than the shared
//! work saved. On the 2 m escape scenario's 7.5-7.6 s window (the Newton trace's timers,
//! medians), a residual evaluation took on two threads 669 us with a
//! spawn per call, 449-469 us with the helper, and 509-544 us on one thread; the element
//! tangents of a factorisation took 2.53 ms, 1.97-1.99 ms and 2.28-2.42 ms. The 7.5-7.75 s
//! window ran in 6.75-6.83 s of wall time with the helper against 7.35-7.36 s with the spawns
//! (7.03-7.38 s on one thread; two alternating runs each, same iteration counts to the digit).
//!
//! The gain is capped by the machine, not by the split: on this project's 2-vCPU box each
//! element run takes 1.6-1.8x as long while the other thread is busy (residual runs 116-123 us
//! against 73-79 us alone, tangent runs 846-966 us against 485-549 us), and a throughput-bound
//! SIMD loop (independent multiply-adds in L1) takes 2.0x as long when two copies run at once,
//! where a latency-bound one takes 1.0x: the two vCPUs share one core's floating-point units
//! (SMT siblings).
//!
//! Jobs own what they use (`'static`: the mesh and the coordinates behind `Arc`s), so no
//! lifetime is erased; a job's panic is caught on the helper and resumed on the caller.

use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender};
use std::sync::Mutex;
use std::thread::JoinHandle;

type Job = Box<dyn FnOnce() + Send + 'static>;

/// One helper thread and the channel it takes jobs from.
struct Helper {
    jobs: Option<Sender<Job>>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for Helper {
    fn drop(&mut self) {
        // Closing the channel ends the helper's receive loop.
        self.jobs.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The helper threads of one plant, started on demand (none until a job asks for one).
#[derive(Default)]
pub struct Helpers {
    helpers: Mutex<Vec<Helper>>,
}

impl std::fmt::Debug for Helpers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.helpers.lock().map_or(0, |h| h.len());
        write!(f, "Helpers({n} threads)")
    }
}

impl Clone for Helpers {
    /// A clone starts its own helpers when it needs them (threads are not shared).
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// The result of a job handed to a helper, to be collected with [`Pending::wait`].
pub struct Pending<R> {
    result: PendingResult<R>,
}

enum PendingResult<R> {
    Running(Receiver<std::thread::Result<R>>),
    /// Run on the caller (no helper thread could be started).
    Done(std::thread::Result<R>),
}

impl<R> Pending<R> {
    /// The job's result; a panic in the job is resumed here.
    pub fn wait(self) -> R {
        let result = match self.result {
            PendingResult::Running(rx) => rx
                .recv()
                .unwrap_or_else(|_| panic!("element helper thread ended without a result")),
            PendingResult::Done(r) => r,
        };
        result.unwrap_or_else(|payload| resume_unwind(payload))
    }
}

impl Helpers {
    /// Runs `job` on helper `index` (started if it is not running yet) and returns at once. If
    /// no thread can be started, the job runs here before this returns.
    pub fn run<R: Send + 'static>(
        &self,
        index: usize,
        job: impl FnOnce() -> R + Send + 'static,
    ) -> Pending<R> {
        let (tx, rx) = sync_channel(1);
        let wrapped: Job = Box::new(move || {
            let _ = tx.send(catch_unwind(AssertUnwindSafe(job)));
        });
        match self.sender(index) {
            Some(jobs) => match jobs.send(wrapped) {
                Ok(()) => Pending {
                    result: PendingResult::Running(rx),
                },
                Err(returned) => {
                    // The helper has gone: run the job here.
                    (returned.0)();
                    Pending {
                        result: PendingResult::Done(rx.recv().expect("the job just ran")),
                    }
                }
            },
            None => {
                wrapped();
                Pending {
                    result: PendingResult::Done(rx.recv().expect("the job just ran")),
                }
            }
        }
    }

    /// The job channel of helper `index`, starting helpers up to it; `None` if a thread cannot
    /// be started.
    fn sender(&self, index: usize) -> Option<Sender<Job>> {
        let mut helpers = self.helpers.lock().ok()?;
        while helpers.len() <= index {
            let (tx, rx) = channel::<Job>();
            let thread = std::thread::Builder::new()
                .name(format!("netpocket-elements-{}", helpers.len() + 1))
                .spawn(move || {
                    while let Ok(job) = rx.recv() {
                        job();
                    }
                })
                .ok()?;
            helpers.push(Helper {
                jobs: Some(tx),
                thread: Some(thread),
            });
        }
        helpers[index].jobs.clone()
    }

    /// Number of helper threads started.
    pub fn started(&self) -> usize {
        self.helpers.lock().map_or(0, |h| h.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_run_on_one_persistent_thread_each_and_return_their_results() {
        let helpers = Helpers::default();
        let mut names = Vec::new();
        for k in 0..5u64 {
            let a = helpers.run(0, move || (k * k, std::thread::current().id()));
            let b = helpers.run(1, move || (k + 1, std::thread::current().id()));
            let ((ka, ta), (kb, tb)) = (a.wait(), b.wait());
            assert_eq!((ka, kb), (k * k, k + 1));
            assert_ne!(ta, std::thread::current().id());
            assert_ne!(ta, tb);
            names.push((ta, tb));
        }
        assert_eq!(helpers.started(), 2);
        assert!(
            names.iter().all(|n| *n == names[0]),
            "threads reused: {names:?}"
        );
    }

    #[test]
    fn a_panicking_job_panics_the_caller_and_the_helper_keeps_serving() {
        let helpers = Helpers::default();
        let caught = catch_unwind(AssertUnwindSafe(|| {
            helpers
                .run(0, || -> u32 { panic!("element kernel failed") })
                .wait()
        }));
        let payload = caught.expect_err("the job's panic reaches the caller");
        assert_eq!(
            payload.downcast_ref::<&str>(),
            Some(&"element kernel failed")
        );
        assert_eq!(helpers.run(0, || 7).wait(), 7);
        assert_eq!(helpers.started(), 1);
    }

    #[test]
    fn a_clone_has_its_own_helpers() {
        let helpers = Helpers::default();
        assert_eq!(helpers.run(0, || 1).wait(), 1);
        let copy = helpers.clone();
        assert_eq!(copy.started(), 0);
        assert_eq!(copy.run(0, || 2).wait(), 2);
        drop(helpers);
        assert_eq!(copy.run(0, || 3).wait(), 3);
    }
}

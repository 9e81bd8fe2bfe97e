//! A thread an FMU instance owns, on which the instance's calls run when the model asks for it
//! ([`crate::Model::OWN_THREAD`]); joined in `fmi2FreeInstance`.
//!
//! Why: a Rust `thread_local!` whose value needs dropping registers its destructor with glibc
//! (`__cxa_thread_atexit_impl`, tied to the library that holds the code), and glibc does not
//! unmap a library on `dlclose` while a live thread still holds such a destructor. A model
//! whose dependencies keep per-thread buffers (faer's matrix product keeps two, the net
//! kernel one, std's channels and `thread::spawn` one each) would otherwise register them on
//! the importer's threads, which outlive the instance, and the library would stay mapped for
//! the rest of the process (a host that reloads a rebuilt FMU keeps running the old code).
//! On a thread the instance owns those destructors run when it is joined.
//!
//! The thread is started with `pthread_create`, not `std::thread::spawn`: std's spawn reads
//! its spawn hooks from a thread-local of the *calling* thread, which would register a
//! destructor on the importer's thread again. The caller and the thread meet on a mutex and a
//! condition variable (futexes, no thread-local state), not on a channel (std's blocking
//! receive stores the waiting thread's handle in a thread-local).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};

/// Stack size of the owned thread, bytes: 8 MiB, glibc's default stack for the main thread
/// (`ulimit -s` 8192 KiB), so a model has the stack it had when run on an importer's main
/// thread. Only the pages it touches become resident.
const STACK_BYTES: usize = 8 << 20;

/// A borrowed job with its lifetime erased: [`OwnedThread::run`] does not return before the
/// job has run, so the borrow outlives every use.
#[derive(Clone, Copy)]
struct Job(*mut (dyn FnMut() + 'static));

// SAFETY: the job is run on the owned thread while its owner waits in `OwnedThread::run`,
// whose contract makes what the job touches usable from that thread.
unsafe impl Send for Job {}

enum Slot {
    /// Nothing to do.
    Idle,
    /// A job for the thread.
    Job(Job),
    /// The job has run.
    Done,
    /// The thread is to end.
    Quit,
}

struct Shared {
    slot: Mutex<Slot>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // Jobs run outside the lock, so it is never poisoned by a job's panic.
        self.slot.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn wait<'a>(&self, g: MutexGuard<'a, Slot>) -> MutexGuard<'a, Slot> {
        self.changed.wait(g).unwrap_or_else(PoisonError::into_inner)
    }
}

/// A thread that runs borrowed jobs one at a time for its owner; joined on drop.
pub struct OwnedThread {
    shared: Arc<Shared>,
    thread: libc::pthread_t,
}

impl OwnedThread {
    /// Starts the thread; `None` if the system refuses a new thread (the caller then runs its
    /// jobs itself).
    pub fn start() -> Option<Self> {
        let shared = Arc::new(Shared {
            slot: Mutex::new(Slot::Idle),
            changed: Condvar::new(),
        });
        let arg = Arc::into_raw(Arc::clone(&shared)) as *mut libc::c_void;
        let mut attr = std::mem::MaybeUninit::<libc::pthread_attr_t>::uninit();
        let mut thread = std::mem::MaybeUninit::<libc::pthread_t>::uninit();
        // SAFETY: attr is initialised before use and destroyed after; `arg` is a strong count
        // of `shared` that `thread_main` takes over, or that is given back here on failure.
        unsafe {
            let mut rc = libc::pthread_attr_init(attr.as_mut_ptr());
            if rc == 0 {
                libc::pthread_attr_setstacksize(attr.as_mut_ptr(), STACK_BYTES);
                rc = libc::pthread_create(thread.as_mut_ptr(), attr.as_ptr(), thread_main, arg);
                libc::pthread_attr_destroy(attr.as_mut_ptr());
            }
            if rc != 0 {
                drop(Arc::from_raw(arg as *const Shared));
                return None;
            }
            Some(OwnedThread {
                shared,
                thread: thread.assume_init(),
            })
        }
    }

    /// Runs `job` on the owned thread and returns when it has run. A panic in `job` is caught
    /// there (the job should catch its own to see it).
    ///
    /// # Safety
    /// Everything `job` touches must be usable from another thread while this one waits: no
    /// thread-affine state (the importer's logger is called on the importer's thread, after
    /// the job, see [`crate::logger::Logger::defer`]).
    pub unsafe fn run(&self, job: &mut dyn FnMut()) {
        let short: *mut (dyn FnMut() + '_) = job;
        // SAFETY: only the lifetime changes (same fat pointer); this function waits below until
        // the thread reports the job done, so the erased borrow is not used after it ends.
        let erased: *mut (dyn FnMut() + 'static) = unsafe { std::mem::transmute(short) };
        let mut slot = self.shared.lock();
        *slot = Slot::Job(Job(erased));
        self.shared.changed.notify_all();
        while !matches!(*slot, Slot::Done) {
            slot = self.shared.wait(slot);
        }
        *slot = Slot::Idle;
    }
}

impl Drop for OwnedThread {
    fn drop(&mut self) {
        *self.shared.lock() = Slot::Quit;
        self.shared.changed.notify_all();
        // SAFETY: a thread this value started and nobody else joins or detaches. Once the
        // join returns the thread has ended, and its thread-local destructors have run.
        unsafe {
            libc::pthread_join(self.thread, std::ptr::null_mut());
        }
    }
}

/// The owned thread's loop: runs each job it is given until told to quit.
extern "C" fn thread_main(arg: *mut libc::c_void) -> *mut libc::c_void {
    // SAFETY: the strong count `OwnedThread::start` handed over.
    let shared = unsafe { Arc::from_raw(arg as *const Shared) };
    loop {
        let mut slot = shared.lock();
        let job = loop {
            match *slot {
                Slot::Job(j) => break Some(j),
                Slot::Quit => break None,
                Slot::Idle | Slot::Done => slot = shared.wait(slot),
            }
        };
        drop(slot);
        let Some(Job(job)) = job else {
            return std::ptr::null_mut();
        };
        // SAFETY: the owner waits in `run` until Done, so the job is alive and not used
        // elsewhere. A panic must not unwind out of this `extern "C"` entry.
        let _ = catch_unwind(AssertUnwindSafe(|| unsafe { (*job)() }));
        *shared.lock() = Slot::Done;
        shared.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_run_in_order_on_one_other_thread_and_see_borrowed_data() {
        let t = OwnedThread::start().expect("a thread can be started");
        let caller = std::thread::current().id();
        let mut seen = Vec::new();
        let mut ids = Vec::new();
        for k in 0..5 {
            let mut job = || {
                seen.push(k * k);
                ids.push(std::thread::current().id());
            };
            // SAFETY: the job touches only `seen` and `ids`, plain data.
            unsafe { t.run(&mut job) };
        }
        assert_eq!(seen, [0, 1, 4, 9, 16]);
        assert!(ids.iter().all(|&i| i == ids[0] && i != caller), "{ids:?}");
    }

    #[test]
    fn a_panicking_job_leaves_the_thread_usable() {
        let t = OwnedThread::start().expect("a thread can be started");
        let mut hit = false;
        let mut bad = || panic!("a job's panic");
        // SAFETY: the job touches nothing.
        unsafe { t.run(&mut bad) };
        let mut good = || hit = true;
        // SAFETY: the job touches only `hit`.
        unsafe { t.run(&mut good) };
        assert!(hit);
    }

    #[test]
    fn a_thread_local_destructor_runs_when_the_thread_is_joined() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static DROPPED: AtomicUsize = AtomicUsize::new(0);
        struct Counted;
        impl Drop for Counted {
            fn drop(&mut self) {
                DROPPED.fetch_add(1, Ordering::SeqCst);
            }
        }
        thread_local! {
            static BUFFER: Counted = const { Counted };
        }
        let t = OwnedThread::start().expect("a thread can be started");
        let mut touch = || BUFFER.with(|_| ());
        // SAFETY: the job touches only its own thread-local.
        unsafe { t.run(&mut touch) };
        assert_eq!(DROPPED.load(Ordering::SeqCst), 0);
        drop(t);
        assert_eq!(DROPPED.load(Ordering::SeqCst), 1);
    }
}

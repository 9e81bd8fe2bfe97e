//! Lazily built statics that are freed when the FMU's library is unloaded.
//!
//! A `static OnceLock<T>` is never dropped: its heap allocations (a model description is
//! about 50-90 KB of names, units and descriptions) stay behind in the importer's process
//! after `dlclose`, once per load. A [`LibraryStatic`] records itself when it is first built,
//! and [`release_all`], which [`crate::export_fmi2!`] puts in the library's `.fini_array`
//! (run by `dlclose` when the library is unmapped, and at process exit), frees every one.
//!
//! Freeing is skipped while an instance is alive ([`live_instances`]): a process that exits
//! with instances not freed may still have a thread inside the FMU, which must not find the
//! description gone; the operating system reclaims the memory then anyway.

use std::sync::atomic::{AtomicPtr, AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};

/// Instances created and not yet freed (all models of this library).
static LIVE_INSTANCES: AtomicUsize = AtomicUsize::new(0);

/// The statics built so far, to free at unload.
static BUILT: Mutex<Vec<&'static (dyn Release + Sync)>> = Mutex::new(Vec::new());

/// Instances of this library alive now.
pub fn live_instances() -> usize {
    LIVE_INSTANCES.load(Ordering::SeqCst)
}

/// Counts an instance created (`fmi2Instantiate`).
pub(crate) fn instance_created() {
    LIVE_INSTANCES.fetch_add(1, Ordering::SeqCst);
}

/// Counts an instance freed (`fmi2FreeInstance`).
pub(crate) fn instance_freed() {
    LIVE_INSTANCES.fetch_sub(1, Ordering::SeqCst);
}

trait Release {
    /// Drops the value, if built; the static is empty again afterwards.
    ///
    /// # Safety
    /// No reference handed out by `get_or_init` may be used afterwards.
    unsafe fn release(&self);
}

/// A value built on first use, shared by every instance, and freed by [`release_all`].
pub struct LibraryStatic<T> {
    value: AtomicPtr<T>,
    building: Mutex<()>,
}

impl<T> LibraryStatic<T> {
    /// An empty static.
    pub const fn new() -> Self {
        Self {
            value: AtomicPtr::new(std::ptr::null_mut()),
            building: Mutex::new(()),
        }
    }
}

impl<T> Default for LibraryStatic<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Send + Sync + 'static> LibraryStatic<T> {
    /// The value, built by `build` on the first call (one caller builds, others wait).
    pub fn get_or_init(&'static self, build: impl FnOnce() -> T) -> &'static T {
        let p = self.value.load(Ordering::Acquire);
        if !p.is_null() {
            // SAFETY: set from Box::into_raw below, freed only at unload.
            return unsafe { &*p };
        }
        let _g = self.building.lock().unwrap_or_else(PoisonError::into_inner);
        let p = self.value.load(Ordering::Acquire);
        if !p.is_null() {
            // SAFETY: as above.
            return unsafe { &*p };
        }
        let p = Box::into_raw(Box::new(build()));
        BUILT
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(self);
        self.value.store(p, Ordering::Release);
        // SAFETY: just allocated.
        unsafe { &*p }
    }
}

impl<T: Send + Sync> Release for LibraryStatic<T> {
    unsafe fn release(&self) {
        let p = self.value.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if !p.is_null() {
            // SAFETY: from Box::into_raw in get_or_init; the caller guarantees no use after.
            drop(unsafe { Box::from_raw(p) });
        }
    }
}

/// Frees every [`LibraryStatic`] built so far, unless an instance is alive; the unload hook
/// [`crate::export_fmi2!`] installs. Returns how many were freed.
///
/// # Safety
/// No code of this library may run afterwards except through a new `get_or_init` (true at
/// unload: the library's code is about to be unmapped; at process exit: no instance is alive,
/// so no FMI call is under way).
pub unsafe fn release_all() -> usize {
    if live_instances() != 0 {
        return 0;
    }
    let built = std::mem::take(&mut *BUILT.lock().unwrap_or_else(PoisonError::into_inner));
    for s in &built {
        // SAFETY: the caller's contract.
        unsafe { s.release() };
    }
    built.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_once_then_freed_and_built_again() {
        use std::sync::atomic::AtomicUsize;
        static BUILDS: AtomicUsize = AtomicUsize::new(0);
        static DROPS: AtomicUsize = AtomicUsize::new(0);
        struct Value(u32);
        impl Drop for Value {
            fn drop(&mut self) {
                DROPS.fetch_add(1, Ordering::SeqCst);
            }
        }
        static S: LibraryStatic<Value> = LibraryStatic::new();
        let build = || {
            BUILDS.fetch_add(1, Ordering::SeqCst);
            Value(7)
        };
        assert_eq!(S.get_or_init(build).0, 7);
        assert_eq!(S.get_or_init(build).0, 7);
        assert_eq!(BUILDS.load(Ordering::SeqCst), 1);
        // SAFETY: no reference from S is used after this.
        unsafe { S.release() };
        assert_eq!(DROPS.load(Ordering::SeqCst), 1);
        assert_eq!(S.get_or_init(build).0, 7);
        assert_eq!(BUILDS.load(Ordering::SeqCst), 2);
    }

    #[test]
    fn nothing_is_freed_while_an_instance_is_alive() {
        instance_created();
        // SAFETY: skipped (an instance is alive), so nothing is freed.
        assert_eq!(unsafe { release_all() }, 0);
        instance_freed();
    }
}

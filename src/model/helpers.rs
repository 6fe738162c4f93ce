//! Helper threads kept for a model's element waves.
//!
//! A wave of element computations is shared by the calling thread and a few helpers. Spawning
//! the helpers for every wave (`std::thread::scope`) maps and unmaps a stack, a signal stack
//! and a guard page each time (about ten system calls per thread): the 8×8 roof's whole run
//! (`stimshell run studies/panel_snap_through.json`, 331 waves) took 0.52–0.53 s CPU and
//! 0.36–0.39 s wall that way against 0.50–0.51 s and 0.35–0.36 s with these helpers (six
//! paired runs, two threads); rayon's pool spins between waves instead. The helpers are
//! started once, sleep on a condition variable between waves, and stop with the model.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, TryLockError};
use std::thread::JoinHandle;

/// A job shared with the helpers: the caller's closure with its lifetime erased. Sound because
/// [`Helpers::run`] does not return (nor unwind) before every helper it handed the job to has
/// finished it (see [`Wait`]).
#[derive(Clone, Copy)]
struct Job(*const (dyn Fn() + Sync + 'static));

// SAFETY: the closure behind the pointer is `Sync` and outlives every use (see `Job`).
unsafe impl Send for Job {}

#[derive(Default)]
struct Slot {
    job: Option<Job>,
    busy: bool,
    panicked: bool,
    quit: bool,
}

#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // A helper's panic is caught outside the lock, so a poisoned slot is still consistent.
        self.slot.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

struct Helper {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
}

impl Helper {
    fn start() -> std::io::Result<Self> {
        let shared = Arc::new(Shared::default());
        let theirs = Arc::clone(&shared);
        let handle = std::thread::Builder::new().name("stimshell-wave".into()).spawn(move || serve(&theirs))?;
        Ok(Helper { shared, handle: Some(handle) })
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        self.shared.lock().quit = true;
        self.shared.changed.notify_all();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// A helper's loop: wait for a job, run it, report, until told to quit.
fn serve(shared: &Shared) {
    loop {
        let job = {
            let mut slot = shared.lock();
            while slot.job.is_none() && !slot.quit {
                slot = shared.changed.wait(slot).unwrap_or_else(|poisoned| poisoned.into_inner());
            }
            if slot.quit {
                return;
            }
            slot.job.take().expect("a job was handed over")
        };
        // SAFETY: the caller waits for `busy` to clear before the closure goes out of scope.
        let outcome = catch_unwind(AssertUnwindSafe(|| unsafe { (*job.0)() }));
        let mut slot = shared.lock();
        slot.busy = false;
        slot.panicked |= outcome.is_err();
        drop(slot);
        shared.changed.notify_all();
    }
}

/// Waits, also while unwinding from the caller's own share, until the helpers handed a job
/// have finished it, so that no helper runs the job once its closure is gone.
struct Wait<'a>(&'a [Helper]);

impl Drop for Wait<'_> {
    fn drop(&mut self) {
        for h in self.0 {
            let mut slot = h.shared.lock();
            while slot.busy {
                slot = h.shared.changed.wait(slot).unwrap_or_else(|poisoned| poisoned.into_inner());
            }
        }
    }
}

/// Helper threads for one model, started at the first wave that asks for them.
#[derive(Default)]
pub struct Helpers(Mutex<Vec<Helper>>);

impl Helpers {
    /// Runs `work` on the calling thread and on `count` helpers at once and returns when all
    /// have finished (`work` takes its share of the wave itself, e.g. from a queue of tasks).
    /// Where the helpers are in use by another thread or cannot be started, scoped threads run
    /// it instead. A panic in a helper's share is raised here.
    pub fn run(&self, count: usize, work: &(dyn Fn() + Sync)) {
        if count == 0 {
            return work();
        }
        let mut helpers = match self.0.try_lock() {
            Ok(h) => h,
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => return scoped(count, work),
        };
        while helpers.len() < count {
            match Helper::start() {
                Ok(h) => helpers.push(h),
                Err(_) => return scoped(count, work),
            }
        }
        let used = &helpers[..count];
        // SAFETY: `Wait` keeps this frame alive until every helper handed the job is done.
        let job = Job(unsafe { std::mem::transmute::<*const (dyn Fn() + Sync + '_), *const (dyn Fn() + Sync)>(work) });
        for h in used {
            let mut slot = h.shared.lock();
            (slot.job, slot.busy) = (Some(job), true);
            drop(slot);
            h.shared.changed.notify_all();
        }
        let wait = Wait(used);
        work();
        drop(wait);
        // Every helper's flag is cleared (no short circuit), so none leaks into the next wave.
        let panicked = used.iter().fold(false, |any, h| std::mem::take(&mut h.shared.lock().panicked) | any);
        assert!(!panicked, "a helper thread of an element wave panicked");
    }
}

/// [`Helpers::run`] on threads scoped to the call.
fn scoped(count: usize, work: &(dyn Fn() + Sync)) {
    std::thread::scope(|scope| {
        for _ in 0..count {
            scope.spawn(work);
        }
        work();
    });
}

#[cfg(test)]
mod tests {
    use super::Helpers;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Barrier;

    /// Every share runs once per wave, on distinct threads at once (a barrier of 1 + count
    /// parties only opens if they run concurrently), wave after wave on the same helpers.
    #[test]
    fn each_wave_runs_on_the_caller_and_every_helper_at_once() {
        let helpers = Helpers::default();
        for count in [0, 1, 3, 2] {
            let (runs, barrier) = (AtomicUsize::new(0), Barrier::new(count + 1));
            helpers.run(count, &|| {
                barrier.wait();
                runs.fetch_add(1, Ordering::SeqCst);
            });
            assert_eq!(runs.load(Ordering::SeqCst), count + 1);
        }
        assert_eq!(helpers.0.lock().unwrap().len(), 3, "helpers are kept, not started again");
    }

    /// A panic in a helper's share is raised by `run` after all shares finished, and the
    /// helpers serve the next wave.
    #[test]
    fn a_helpers_panic_is_raised_and_the_helpers_still_serve() {
        let helpers = Helpers::default();
        let caller = std::thread::current().id();
        let finished = AtomicUsize::new(0);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            helpers.run(2, &|| {
                if std::thread::current().id() != caller {
                    panic!("a share fails");
                }
                finished.fetch_add(1, Ordering::SeqCst);
            })
        }));
        assert!(outcome.is_err(), "the helper's panic reaches the caller");
        assert_eq!(finished.load(Ordering::SeqCst), 1);
        let runs = AtomicUsize::new(0);
        helpers.run(2, &|| {
            runs.fetch_add(1, Ordering::SeqCst);
        });
        assert_eq!(runs.load(Ordering::SeqCst), 3);
    }

    /// Two threads running waves on the same helpers at once: one uses them, the other scoped
    /// threads; both waves complete in full.
    #[test]
    fn concurrent_waves_on_one_model_both_complete() {
        let helpers = Helpers::default();
        let runs = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    for _ in 0..50 {
                        helpers.run(1, &|| {
                            runs.fetch_add(1, Ordering::SeqCst);
                        });
                    }
                });
            }
        });
        assert_eq!(runs.load(Ordering::SeqCst), 2 * 50 * 2);
    }
}

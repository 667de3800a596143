//! A fixed set of worker threads for the fork–join phases of the threaded
//! fluid step ([`crate::numerics::fluid::FluidSolver::set_threads`]).
//!
//! Spawning threads for every phase costs about 30 µs each on the 2-vCPU
//! machine of docs/PERFORMANCE.md, three phases a step; the workers here are
//! started once and wait for work, spinning briefly (the phases of one step
//! follow each other within microseconds) and then sleeping on a condition
//! variable. [`Pool::for_each`] hands item `t` to thread `t` (item 0 to the
//! caller) and returns when every item is done, so the items may borrow
//! from the caller's stack. Nothing is allocated per call.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Most threads a pool runs (the caller included).
pub const MAX_THREADS: usize = 8;

/// How long an idle worker spins before it sleeps.
const SPIN: Duration = Duration::from_micros(500);

/// A job: `call(t)` for the worker `t`. The pointer is valid while the
/// [`Pool::for_each`] that published it runs, and that call waits for every
/// worker to finish with it.
#[derive(Clone, Copy)]
struct Job(*const (dyn Fn(usize) + Sync));

// SAFETY: the closure behind the pointer is `Sync`, and it is only called
// while the publishing `for_each` keeps it alive (see `Job`).
unsafe impl Send for Job {}

struct Shared {
    /// Incremented for each job; workers run a job once per generation.
    generation: AtomicU64,
    job: Mutex<Option<Job>>,
    wake: Condvar,
    /// Workers still running the current job.
    remaining: AtomicUsize,
    panicked: AtomicBool,
    exit: AtomicBool,
}

/// Worker threads for fork–join loops over a few items.
pub struct Pool {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pool({} threads)", self.threads())
    }
}

impl Pool {
    /// A pool of `threads` threads: the caller and `threads − 1` workers
    /// (`threads` is clamped to `1..=MAX_THREADS`).
    pub fn new(threads: usize) -> Self {
        let threads = threads.clamp(1, MAX_THREADS);
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            job: Mutex::new(None),
            wake: Condvar::new(),
            remaining: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            exit: AtomicBool::new(false),
        });
        let workers = (1..threads)
            .map(|t| {
                let sh = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("biofilm-ib fluid {t}"))
                    .spawn(move || worker(&sh, t))
                    .expect("spawning a worker thread")
            })
            .collect();
        Pool { shared, workers }
    }

    /// Threads, the caller included.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Calls `work(&mut items[t])` on thread `t` for every item (item 0 on
    /// the calling thread) and returns when all are done. `items.len()`
    /// must equal [`Pool::threads`]. A panic in a worker is raised here.
    ///
    /// `&mut self`: one call at a time, never from inside a job — the
    /// workers' bookkeeping (`remaining`, one generation per call) relies on
    /// it, and the borrow checker enforces it.
    pub fn for_each<T: Send>(&mut self, items: &mut [T], work: &(dyn Fn(&mut T) + Sync)) {
        assert_eq!(items.len(), self.threads(), "one item per thread");
        if self.workers.is_empty() {
            work(&mut items[0]);
            return;
        }
        struct Items<T>(*mut T);
        // SAFETY: each worker touches only its own item `t`, and `T: Send`.
        unsafe impl<T: Send> Sync for Items<T> {}
        let base = Items(items.as_mut_ptr());
        let call = move |t: usize| {
            let base = &base;
            // SAFETY: `t < items.len()`, and no two threads get the same `t`.
            work(unsafe { &mut *base.0.add(t) })
        };
        let call: &(dyn Fn(usize) + Sync) = &call;
        // SAFETY (lifetime erased): this function does not return before
        // every worker has finished the job (`remaining` reaches 0), so the
        // closure and the items it borrows outlive every use.
        let job = Job(unsafe {
            std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const (dyn Fn(usize) + Sync)>(
                call,
            )
        });
        let sh = &*self.shared;
        sh.remaining.store(self.workers.len(), Ordering::Relaxed);
        {
            let mut slot = sh.job.lock().unwrap_or_else(|e| e.into_inner());
            *slot = Some(job);
            sh.generation.fetch_add(1, Ordering::Release);
        }
        sh.wake.notify_all();
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| call(0)));
        let mut spins = 0u32;
        while sh.remaining.load(Ordering::Acquire) != 0 {
            spins += 1;
            if spins < 1 << 16 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        *sh.job.lock().unwrap_or_else(|e| e.into_inner()) = None;
        let worker_panicked = sh.panicked.swap(false, Ordering::Relaxed);
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        if worker_panicked {
            panic!("a worker thread of the fluid step panicked");
        }
    }
}

/// A worker: waits for each new generation, runs its part of the job.
fn worker(sh: &Shared, t: usize) {
    let mut seen = 0u64;
    loop {
        // Spin for a while, then sleep until the next job (or exit).
        let start = Instant::now();
        let mut n = 0u32;
        while sh.generation.load(Ordering::Acquire) == seen && !sh.exit.load(Ordering::Acquire) {
            n += 1;
            if n.is_multiple_of(256) && start.elapsed() > SPIN {
                let mut slot = sh.job.lock().unwrap_or_else(|e| e.into_inner());
                while sh.generation.load(Ordering::Acquire) == seen
                    && !sh.exit.load(Ordering::Acquire)
                {
                    slot = sh.wake.wait(slot).unwrap_or_else(|e| e.into_inner());
                }
                break;
            }
            std::hint::spin_loop();
        }
        if sh.exit.load(Ordering::Acquire) {
            return;
        }
        seen = sh.generation.load(Ordering::Acquire);
        let job = *sh.job.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(Job(f)) = job {
            // SAFETY: see `Job`; the publisher waits for `remaining`.
            let f = unsafe { &*f };
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(t))).is_err() {
                sh.panicked.store(true, Ordering::Relaxed);
            }
        }
        sh.remaining.fetch_sub(1, Ordering::Release);
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        {
            let _slot = self.shared.job.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.exit.store(true, Ordering::Release);
        }
        self.shared.wake.notify_all();
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_is_done_once_per_call() {
        for threads in 1..=4 {
            let mut pool = Pool::new(threads);
            let mut items = vec![0u64; threads];
            for round in 1..=200u64 {
                pool.for_each(&mut items, &|x: &mut u64| *x += 1);
                assert!(
                    items.iter().all(|&x| x == round),
                    "{threads} threads, round {round}"
                );
            }
        }
    }

    #[test]
    fn a_worker_panic_reaches_the_caller_and_the_pool_goes_on() {
        let mut pool = Pool::new(2);
        let mut items = [0usize, 1];
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.for_each(&mut items, &|x: &mut usize| assert_eq!(*x, 0, "item"));
        }));
        assert!(r.is_err());
        let mut items = [5usize, 6];
        pool.for_each(&mut items, &|x: &mut usize| *x *= 2);
        assert_eq!(items, [10, 12]);
        // Both the caller's item and the worker's panic: the caller's panic
        // is raised, and the next call is clean.
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.for_each(&mut items, &|_: &mut usize| panic!("both"));
        }));
        assert!(r.is_err());
        pool.for_each(&mut items, &|x: &mut usize| *x += 1);
        assert_eq!(items, [11, 13]);
    }

    #[test]
    fn sleeping_workers_wake_for_the_next_call() {
        let mut pool = Pool::new(3);
        let mut items = [0u32; 3];
        for round in 1..=5 {
            std::thread::sleep(2 * SPIN);
            pool.for_each(&mut items, &|x: &mut u32| *x += 1);
            assert_eq!(items, [round; 3]);
        }
    }
}

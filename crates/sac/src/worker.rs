//! A second thread for the update, so that on two cores each half of the batch runs on its own.
//!
//! On two threads the update splits the batch into two shards (`crate::shard`): the first runs
//! on the caller's thread and the second on this worker, each with its own libtorch (and MKL)
//! threads. That keeps both cores busy through the small operations between the matrix products
//! too, which libtorch's intra-op threads would leave to one core.

use std::any::Any;
use std::sync::atomic::AtomicUsize;
use std::sync::mpsc;

/// Threads for the update, as set by [`crate::set_threads`]: 1 runs the whole batch on the
/// caller's thread; 2 or more split it between two threads, each with half of them for libtorch.
pub(crate) static THREADS: AtomicUsize = AtomicUsize::new(1);

/// libtorch threads per update thread for a thread budget of `threads`.
pub(crate) fn intra_op_threads(threads: usize) -> usize {
    (threads / 2).max(1)
}

/// Runs elementwise work over `0..n` (the split changes no bit): `f(job(0, n))` here without a
/// worker, else `f(job(0, n / 2))` here and `f(job(n / 2, n - n / 2))` on `worker`.
pub(crate) fn on_halves<T: Send + 'static>(
    worker: Option<&Worker>,
    n: i64,
    job: impl Fn(i64, i64) -> T,
    f: fn(T),
) {
    match worker {
        Some(worker) if n >= 2 => {
            let _ = worker.join(f, job(0, n / 2), job(n / 2, n - n / 2));
        }
        _ => f(job(0, n)),
    }
}

type Job = Box<dyn FnOnce() -> Box<dyn Any + Send> + Send>;

/// The worker thread: it runs one job at a time and sends back its result.
pub(crate) struct Worker {
    jobs: mpsc::Sender<Job>,
    results: mpsc::Receiver<std::thread::Result<Box<dyn Any + Send>>>,
    /// The thread budget it was started for.
    threads: usize,
}

impl std::fmt::Debug for Worker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Worker")
            .field("threads", &self.threads)
            .finish()
    }
}

impl Worker {
    /// Starts the worker for a budget of `threads`.
    pub(crate) fn start(threads: usize) -> Self {
        let (jobs, inbox) = mpsc::channel::<Job>();
        let (outbox, results) = mpsc::channel();
        // The caller's libtorch thread count (set by `set_threads`), which libtorch and MKL keep
        // per thread; setting the same count on the worker leaves the global one unchanged.
        let intra = tch::get_num_threads();
        std::thread::Builder::new()
            .name("sac-update".into())
            .spawn(move || {
                // libtorch's and MKL's thread counts are per thread: set this one's.
                tch::set_num_threads(intra);
                let _no_grad = tch::no_grad_guard();
                while let Some(job) = receive(&inbox) {
                    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                    if outbox.send(result).is_err() {
                        break;
                    }
                }
            })
            .expect("spawn the update worker thread");
        Self {
            jobs,
            results,
            threads,
        }
    }

    /// The thread budget it was started for.
    pub(crate) fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f(here)` on this thread and `f(there)` on the worker, and returns both results.
    /// A panic in either job is raised here, once both have finished.
    pub(crate) fn join<T, R>(&self, f: fn(T) -> R, here: T, there: T) -> (R, R)
    where
        T: Send + 'static,
        R: Send + 'static,
    {
        self.jobs
            .send(Box::new(move || Box::new(f(there)) as Box<dyn Any + Send>))
            .expect("the update worker is running");
        // Collect the worker's result even if this side panics, so that no stale result is
        // left for the next join.
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(here)));
        let theirs = receive(&self.results).expect("the update worker is running");
        match (mine, theirs) {
            (Ok(mine), Ok(theirs)) => (
                mine,
                *theirs.downcast::<R>().expect("the job's result type"),
            ),
            (Err(panic), _) | (_, Err(panic)) => std::panic::resume_unwind(panic),
        }
    }
}

/// How long a thread waiting for the other spins before it blocks.
///
/// Waking a blocked thread cost this VM about 0.2 ms (the idle virtual CPU is descheduled), and
/// one update joins the two threads seven times (the two phases, the gradient sums, Adam, Polyak);
/// when it blocked, two threads were barely faster than one. Spinning through an update and the
/// environment steps between updates keeps both threads awake; after 5 ms without work
/// (evaluation, checkpoints) the worker blocks.
const SPIN: std::time::Duration = std::time::Duration::from_millis(5);

/// The next message, spinning for up to [`SPIN`] before blocking; `None` once the sender is gone.
fn receive<T>(rx: &mpsc::Receiver<T>) -> Option<T> {
    let start = std::time::Instant::now();
    loop {
        for _ in 0..64 {
            match rx.try_recv() {
                Ok(message) => return Some(message),
                Err(mpsc::TryRecvError::Disconnected) => return None,
                Err(mpsc::TryRecvError::Empty) => std::hint::spin_loop(),
            }
        }
        if start.elapsed() > SPIN {
            return rx.recv().ok();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joins_both_results_in_order() {
        let w = Worker::start(2);
        let (a, b) = w.join(|x: u64| x * 10, 1, 2);
        assert_eq!((a, b), (10, 20));
        // The worker stays up for the next job.
        assert_eq!(w.join(|x: i32| -x, 3, 4), (-3, -4));
    }

    #[test]
    fn a_panic_on_the_worker_reaches_the_caller() {
        let w = Worker::start(2);
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            w.join(
                |x: u32| {
                    assert!(x < 5, "job {x} failed");
                    x
                },
                1,
                7,
            )
        }));
        assert!(caught.is_err());
        assert_eq!(w.join(|x: u32| x + 1, 1, 2), (2, 3), "the worker survives");
        // A panic on this side leaves no stale result behind either.
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            w.join(
                |x: u32| {
                    assert!(x > 5, "job {x} failed");
                    x
                },
                1,
                7,
            )
        }));
        assert!(caught.is_err());
        assert_eq!(w.join(|x: u32| x * 3, 1, 2), (3, 6));
    }

    #[test]
    fn thread_budget_splits_between_the_critics() {
        assert_eq!(intra_op_threads(1), 1);
        assert_eq!(intra_op_threads(2), 1);
        assert_eq!(intra_op_threads(3), 1);
        assert_eq!(intra_op_threads(8), 4);
    }
}

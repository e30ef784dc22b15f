//! The update's threads: the batch on one thread, or split between two.
//!
//! [`Executor`] belongs to the learner (`Sac`) and holds its thread budget
//! ([`SacConfig::threads`](crate::SacConfig::threads)). On one thread everything runs in turn on
//! the caller's. On two or more the update splits the batch into two shards
//! (`crate::agent::update`): the first runs on the caller's thread and the second on a worker
//! thread, each with its own libtorch (and MKL) threads, and the elementwise steps (gradient
//! sums, Adam, Polyak) split in halves the same way. That keeps both cores busy through the
//! small operations between the matrix products too, which libtorch's intra-op threads would
//! leave to one core.

use std::any::Any;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

use crate::nn::gemm;

/// libtorch threads per update thread for a thread budget of `threads`.
pub(crate) fn intra_op_threads(threads: usize) -> usize {
    (threads / 2).max(1)
}

/// Runs the update's work on the caller's thread alone, or on it and a worker thread.
#[derive(Debug)]
pub(crate) struct Executor {
    /// The thread budget: 1 runs everything here; 2 or more use a worker as well.
    threads: usize,
    /// The second thread, started the first time a batch splits.
    worker: Option<Worker>,
}

impl Executor {
    /// An executor for a budget of `threads` (at least 1). It sets the calling thread's libtorch
    /// thread count to its share of the budget ([`intra_op_threads`]): this is the thread that
    /// is to update.
    pub(crate) fn new(threads: usize) -> Self {
        let threads = threads.max(1);
        tch::set_num_threads(intra_op_threads(threads) as i32);
        Self {
            threads,
            worker: None,
        }
    }

    /// The row blocks `(start, len)` a batch of `rows` splits into: two halves with a budget of
    /// two threads or more (once there are two rows), the whole batch otherwise. The first split
    /// in two starts the worker thread.
    pub(crate) fn split(&mut self, rows: i64) -> Vec<(i64, i64)> {
        if self.threads < 2 || rows < 2 {
            return vec![(0, rows)];
        }
        if self.worker.is_none() {
            self.worker = Some(Worker::start(intra_op_threads(self.threads)));
        }
        vec![(0, rows / 2), (rows / 2, rows - rows / 2)]
    }

    /// The jobs the worker thread has run to completion, 0 while it has not started: how a
    /// caller (a test) learns that work really went to the second thread, whatever the numbers.
    pub(crate) fn worker_jobs(&self) -> u64 {
        self.worker.as_ref().map_or(0, Worker::jobs_run)
    }

    /// Runs `f` on each job, in order; with two jobs and a worker, the second on the worker.
    pub(crate) fn on_shards<T, R>(&self, f: fn(T) -> R, jobs: Vec<T>) -> Vec<R>
    where
        T: Send + 'static,
        R: Send + 'static,
    {
        match (&self.worker, <[T; 2]>::try_from(jobs)) {
            (Some(worker), Ok([a, b])) => {
                let (a, b) = worker.join(f, a, b);
                vec![a, b]
            }
            (_, Ok(two)) => two.into_iter().map(f).collect(),
            (_, Err(jobs)) => jobs.into_iter().map(f).collect(),
        }
    }

    /// Runs work that splits into parts without changing a bit: `f(part(0, 1))` here without a
    /// worker, else `f(part(0, 2))` here and `f(part(1, 2))` on the worker, `part(i, k)` being
    /// the `i`-th of `k` parts (see [`half`]).
    pub(crate) fn on_parts<T: Send + 'static>(&self, part: impl Fn(usize, usize) -> T, f: fn(T)) {
        match &self.worker {
            Some(worker) => {
                let _ = worker.join(f, part(0, 2), part(1, 2));
            }
            None => f(part(0, 1)),
        }
    }
}

/// The `i`-th of `k` (1 or 2) row blocks `(start, len)` of `0..n`: the whole, or its halves.
pub(crate) fn half(n: i64, i: usize, k: usize) -> (i64, i64) {
    match (i, k) {
        (0, 1) => (0, n),
        (0, 2) => (0, n / 2),
        (1, 2) => (n / 2, n - n / 2),
        _ => unreachable!("part {i} of {k}"),
    }
}

type Job = Box<dyn FnOnce() -> Box<dyn Any + Send> + Send>;

/// The worker thread: it runs one job at a time and sends back its result.
struct Worker {
    jobs: mpsc::Sender<Job>,
    results: mpsc::Receiver<std::thread::Result<Box<dyn Any + Send>>>,
    /// The libtorch threads it runs with.
    intra_op_threads: usize,
    /// The jobs the thread has finished, counted by the thread itself.
    jobs_run: Arc<AtomicU64>,
}

impl std::fmt::Debug for Worker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Worker")
            .field("intra_op_threads", &self.intra_op_threads)
            .field("jobs_run", &self.jobs_run())
            .finish()
    }
}

impl Worker {
    /// Starts the worker with `intra_op_threads` libtorch threads, the count the caller's
    /// thread has (libtorch and MKL keep it per thread; setting the same count on the worker
    /// leaves the global one unchanged).
    fn start(intra_op_threads: usize) -> Self {
        let (jobs, inbox) = mpsc::channel::<Job>();
        let (outbox, results) = mpsc::channel();
        let intra = intra_op_threads as i32;
        let jobs_run = Arc::new(AtomicU64::new(0));
        let counter = Arc::clone(&jobs_run);
        std::thread::Builder::new()
            .name("sac-update".into())
            .spawn(move || {
                // libtorch's and MKL's thread counts are per thread: set this one's.
                tch::set_num_threads(intra);
                let _no_grad = tch::no_grad_guard();
                while let Some(job) = receive(&inbox) {
                    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                    // Before the result goes out, so the caller that receives it sees the count.
                    counter.fetch_add(1, Ordering::Release);
                    if outbox.send(result).is_err() {
                        break;
                    }
                }
            })
            .expect("spawn the update worker thread");
        Self {
            jobs,
            results,
            intra_op_threads,
            jobs_run,
        }
    }

    /// The jobs this worker has run (panicked ones included).
    fn jobs_run(&self) -> u64 {
        self.jobs_run.load(Ordering::Acquire)
    }

    /// Runs `f(here)` on this thread and `f(there)` on the worker, and returns both results.
    /// A panic in either job is raised here, once both have finished.
    fn join<T, R>(&self, f: fn(T) -> R, here: T, there: T) -> (R, R)
    where
        T: Send + 'static,
        R: Send + 'static,
    {
        // The worker computes its products with the library the caller's are forced to, if any
        // (`sac::with_mkl_only`), so that both halves of an update are computed alike.
        let forced = gemm::forced();
        self.jobs
            .send(Box::new(move || {
                Box::new(gemm::forced_as(forced, || f(there))) as Box<dyn Any + Send>
            }))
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
/// one update joins the two threads four times (the critic phase, the critics' Adam with the
/// gradient sum, the actor phase, the actor's Adam with the Polyak update);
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
        let w = Worker::start(1);
        assert_eq!(w.jobs_run(), 0);
        let (a, b) = w.join(|x: u64| x * 10, 1, 2);
        assert_eq!((a, b), (10, 20));
        assert_eq!(w.jobs_run(), 1, "the second job ran on the worker");
        // The worker stays up for the next job.
        assert_eq!(w.join(|x: i32| -x, 3, 4), (-3, -4));
        assert_eq!(w.jobs_run(), 2);
    }

    #[test]
    fn the_worker_computes_with_the_library_the_caller_is_forced_to() {
        use crate::nn::gemm::{Library, forced, forced_as};
        let w = Worker::start(1);
        let both = forced_as(Some(Library::Mkl), || w.join(|()| forced(), (), ()));
        assert_eq!(both, (Some(Library::Mkl), Some(Library::Mkl)));
        // Once the caller's forcing has ended, both halves follow the rule again.
        assert_eq!(w.join(|()| forced(), (), ()), (None, None));
    }

    #[test]
    fn a_panic_on_the_worker_reaches_the_caller() {
        let w = Worker::start(1);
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
    fn one_thread_never_starts_the_worker() {
        let mut one = Executor::new(1);
        assert_eq!(one.split(8), [(0, 8)]);
        one.on_parts(|i, k| half(8, i, k), |_| ());
        assert_eq!(one.on_shards(|x: i32| x, vec![1, 2]), [1, 2]);
        assert_eq!(one.worker_jobs(), 0);

        let mut two = Executor::new(2);
        assert_eq!(two.split(1), [(0, 1)], "one row does not split");
        assert_eq!(two.worker_jobs(), 0);
        assert_eq!(two.split(8), [(0, 4), (4, 4)]);
        assert_eq!(two.on_shards(|x: i32| x * 2, vec![1, 2]), [2, 4]);
        two.on_parts(|i, k| half(8, i, k), |_| ());
        assert_eq!(two.worker_jobs(), 2, "one shard job and one part job");
    }

    #[test]
    fn thread_budget_splits_between_the_critics() {
        assert_eq!(intra_op_threads(1), 1);
        assert_eq!(intra_op_threads(2), 1);
        assert_eq!(intra_op_threads(3), 1);
        assert_eq!(intra_op_threads(8), 4);
    }
}

//! Progress of long work (Monte Carlo runs, output-error iterations, discover's candidates,
//! pipeline steps, large files read), reported to the one [`Reporter`] the program installs.
//! The library only reports; how it shows (live bars on a terminal, occasional plain lines in a
//! log, nothing at all) is the program's choice, as the `log` crate leaves logging to the
//! program. With no reporter installed (the library used from other code, the tests) every
//! call is a no-op.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// Where progress goes. Implementations must be cheap per call and safe to call from many
/// threads at once (Monte Carlo runs finish in parallel).
pub trait Reporter: Send + Sync {
    /// Task `id` started: what it is and, when known, how many units it has.
    fn start(&self, id: u64, name: &str, total: Option<u64>);
    /// `done` units of task `id` are finished (never decreasing); `message` says how it goes
    /// (may be empty).
    fn update(&self, id: u64, done: u64, message: &str);
    /// Task `id` ended.
    fn finish(&self, id: u64);
    /// A status line that belongs with the progress (a pipeline step's outcome).
    fn note(&self, line: &str);
}

static REPORTER: OnceLock<Box<dyn Reporter>> = OnceLock::new();
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// Installs the program's reporter; only the first call has an effect (returns whether it did).
pub fn install(r: Box<dyn Reporter>) -> bool {
    REPORTER.set(r).is_ok()
}

fn reporter() -> Option<&'static dyn Reporter> {
    REPORTER.get().map(|b| b.as_ref())
}

/// A status line to the reporter (none installed: nothing).
pub fn note(line: &str) {
    if let Some(r) = reporter() {
        r.note(line);
    }
}

/// One long piece of work; it ends when dropped. Counting is atomic, so parallel workers can
/// share one task by reference.
#[derive(Debug)]
pub struct Task {
    id: u64,
    done: AtomicU64,
}

impl Task {
    /// Starts the task `name` of `total` units (None: unknown, a spinner).
    pub fn new(name: &str, total: Option<u64>) -> Task {
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        if let Some(r) = reporter() {
            r.start(id, name, total);
        }
        Task {
            id,
            done: AtomicU64::new(0),
        }
    }

    /// One more unit done.
    pub fn inc(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(r) = reporter() {
            r.update(self.id, done, "");
        }
    }

    /// `done` units finished so far, with a message on how it goes.
    pub fn set(&self, done: u64, message: &str) {
        self.done.fetch_max(done, Ordering::Relaxed);
        if let Some(r) = reporter() {
            r.update(self.id, self.done.load(Ordering::Relaxed), message);
        }
    }
}

impl Drop for Task {
    fn drop(&mut self) {
        if let Some(r) = reporter() {
            r.finish(self.id);
        }
    }
}

/// Files at least this large (bytes) show a task while they are read.
pub const LARGE_FILE: u64 = 32 << 20;

/// A task "reading FILE" while a file of at least [`LARGE_FILE`] bytes is read (None for a
/// smaller one, or one whose size is unknown).
pub fn reading(path: &std::path::Path) -> Option<Task> {
    let len = std::fs::metadata(path).ok()?.len();
    (len >= LARGE_FILE).then(|| Task::new(&format!("reading {}", path.display()), None))
}

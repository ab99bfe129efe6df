//! How the binary shows the library's progress ([`mavid::progress`]) on stderr: live bars
//! (indicatif) when stderr is a terminal, occasional plain lines when it is a file or a pipe
//! (a task that lasts at least [`PLAIN_AFTER`], then at most every [`PLAIN_EVERY_PERCENT`]
//! percent and [`PLAIN_MIN_GAP`] apart, and one line when it ends), nothing with `--quiet`.
//! Nothing goes to stdout, so `--json` output is never mixed with it.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use mavid::progress::Reporter;
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A task shorter than this prints no plain line at all.
const PLAIN_AFTER: Duration = Duration::from_secs(2);
/// Plain lines of a task with a known total come at most every this many percent ...
const PLAIN_EVERY_PERCENT: u64 = 10;
/// ... and at least this far apart (also the gap for tasks of unknown length, times 10).
const PLAIN_MIN_GAP: Duration = Duration::from_secs(1);
/// Spinner and bar redraw interval of the terminal bars.
const TICK: Duration = Duration::from_millis(120);

/// Installs the reporter `--quiet` and stderr call for (none with `quiet`).
pub fn install(quiet: bool) {
    if quiet {
        return;
    }
    if std::io::stderr().is_terminal() {
        mavid::progress::install(Box::new(Bars::default()));
    } else {
        mavid::progress::install(Box::new(Lines::default()));
    }
}

/// Live bars, one per running task.
struct Bars {
    multi: MultiProgress,
    bars: Mutex<HashMap<u64, ProgressBar>>,
}

impl Default for Bars {
    fn default() -> Self {
        Bars {
            multi: MultiProgress::with_draw_target(ProgressDrawTarget::stderr()),
            bars: Mutex::new(HashMap::new()),
        }
    }
}

impl Reporter for Bars {
    fn start(&self, id: u64, name: &str, total: Option<u64>) {
        let pb = match total {
            Some(n) => ProgressBar::new(n).with_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed} {msg}")
                    .expect("a valid template")
                    .progress_chars("#>-"),
            ),
            None => ProgressBar::new_spinner().with_style(
                ProgressStyle::with_template("{prefix} {spinner} {elapsed} {msg}")
                    .expect("a valid template"),
            ),
        };
        pb.set_prefix(format!("mavid: {name}"));
        let pb = self.multi.add(pb);
        pb.enable_steady_tick(TICK);
        self.bars.lock().unwrap().insert(id, pb);
    }

    fn update(&self, id: u64, done: u64, message: &str) {
        if let Some(pb) = self.bars.lock().unwrap().get(&id) {
            // Parallel workers' updates may arrive out of order.
            pb.set_position(done.max(pb.position()));
            if !message.is_empty() {
                pb.set_message(message.to_string());
            }
        }
    }

    fn finish(&self, id: u64) {
        if let Some(pb) = self.bars.lock().unwrap().remove(&id) {
            pb.finish_and_clear();
            self.multi.remove(&pb);
        }
    }

    fn note(&self, line: &str) {
        // Above the bars; printed directly when none is drawn.
        if self.multi.println(line).is_err() {
            eprintln!("{line}");
        }
    }
}

/// What the plain reporter remembers of a running task.
struct LineTask {
    name: String,
    total: Option<u64>,
    started: Instant,
    printed: Option<(Instant, u64)>,
    done: u64,
}

impl LineTask {
    /// Whether a line is due at `done` units, `now`.
    fn due(&self, now: Instant, done: u64) -> bool {
        if now.duration_since(self.started) < PLAIN_AFTER {
            return false;
        }
        let Some((at, last)) = self.printed else {
            return true;
        };
        let gap = now.duration_since(at);
        match self.total {
            Some(n) => {
                gap >= PLAIN_MIN_GAP && done.saturating_sub(last) * 100 >= PLAIN_EVERY_PERCENT * n
            }
            None => gap >= PLAIN_MIN_GAP * 10,
        }
    }

    fn count(&self) -> String {
        match self.total {
            Some(n) => format!("{}/{n} ({}%)", self.done, self.done * 100 / n.max(1)),
            None => self.done.to_string(),
        }
    }
}

/// Plain lines for logs: no carriage returns, no escape codes.
#[derive(Default)]
struct Lines {
    tasks: Mutex<HashMap<u64, LineTask>>,
}

impl Reporter for Lines {
    fn start(&self, id: u64, name: &str, total: Option<u64>) {
        let t = LineTask {
            name: name.to_string(),
            total,
            started: Instant::now(),
            printed: None,
            done: 0,
        };
        self.tasks.lock().unwrap().insert(id, t);
    }

    fn update(&self, id: u64, done: u64, message: &str) {
        let mut tasks = self.tasks.lock().unwrap();
        let Some(t) = tasks.get_mut(&id) else {
            return;
        };
        // Parallel workers' updates may arrive out of order: the count never goes back.
        let done = done.max(t.done);
        t.done = done;
        let now = Instant::now();
        if t.due(now, done) {
            let sep = if message.is_empty() { "" } else { ", " };
            eprintln!("mavid: {}: {}{sep}{message}", t.name, t.count());
            t.printed = Some((now, done));
        }
    }

    fn finish(&self, id: u64) {
        if let Some(t) = self.tasks.lock().unwrap().remove(&id) {
            if t.printed.is_some() {
                let secs = t.started.elapsed().as_secs_f64();
                eprintln!("mavid: {}: done, {} in {secs:.1} s", t.name, t.count());
            }
        }
    }

    fn note(&self, line: &str) {
        eprintln!("{line}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plain_task_takes_updates_out_of_order_and_prints_by_tens_of_percent() {
        let start = Instant::now();
        let t = LineTask {
            name: "runs".into(),
            total: Some(100),
            started: start,
            printed: Some((start, 50)),
            done: 50,
        };
        let later = start + PLAIN_AFTER + PLAIN_MIN_GAP;
        // An update of a worker that finished before the last printed count: no line, no panic.
        assert!(!t.due(later, 49));
        assert!(!t.due(later, 59));
        assert!(t.due(later, 60));
        // Too early for any line.
        let fresh = LineTask { printed: None, ..t };
        assert!(!fresh.due(start, 100));
        assert!(fresh.due(start + PLAIN_AFTER, 1));
    }
}

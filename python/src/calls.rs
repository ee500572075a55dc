//! Long calls from Python: the work runs on graspbed's threads with the GIL released, a
//! progress bar shows on a terminal, and Ctrl-C stops it.
//!
//! Python runs signal handlers only on its main thread and only while that thread runs
//! Python code, so the calling thread does not do the work itself: it hands the work to a
//! scoped thread and waits for it in short slices with the GIL released, re-acquiring it
//! between slices to run `check_signals`. A KeyboardInterrupt there trips the library's
//! cancel hook ([`Progress::cancelled`]); the call stops starting trials, lets those under
//! way finish (well under the 2 s promised) and the KeyboardInterrupt is raised.

use std::sync::mpsc;
use std::time::Duration;

use graspbed::cli::progress::Bar;
use graspbed::progress::{CancelFlag, Progress};
use pyo3::prelude::*;

use crate::errors;

/// How often the waiting thread looks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// The command line's bar, plus a cancel switch the waiting thread flips on Ctrl-C.
pub struct Interruptible {
    bar: Bar,
    stop: CancelFlag,
}

impl Progress for Interruptible {
    fn start(&self, label: &str, total: usize) {
        self.bar.start(label, total);
    }

    fn advance(&self, n: usize) {
        self.bar.advance(n);
    }

    fn note(&self, line: &str) {
        self.bar.note(line);
    }

    fn finish(&self) {
        self.bar.finish();
    }

    fn cancelled(&self) -> bool {
        self.stop.cancelled()
    }
}

/// Runs `work` off the GIL on a graspbed thread (on a pool of `threads` threads when given),
/// counting `unit`s on a progress bar. Ctrl-C cancels it and raises KeyboardInterrupt once it
/// has stopped; a panic inside it is raised as `graspbed.InternalError`.
pub fn long_call<T: Send>(
    py: Python<'_>,
    unit: &'static str,
    threads: Option<usize>,
    work: impl FnOnce(&dyn Progress) -> PyResult<T> + Send,
) -> PyResult<T> {
    let pool = match threads {
        Some(0) => return Err(errors::argument("threads must be at least 1")),
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| errors::argument(format!("cannot start {n} threads: {e}")))?,
        ),
        None => None,
    };
    let progress = Interruptible {
        bar: Bar::new(unit),
        stop: CancelFlag::new(),
    };
    let mut interrupt: Option<PyErr> = None;
    let outcome = std::thread::scope(|scope| {
        let (done, mut finished) = mpsc::channel::<()>();
        let progress = &progress;
        let worker = scope.spawn(move || {
            let run = || graspbed::panic::catch(|| work(progress));
            let result = match &pool {
                Some(pool) => pool.install(run),
                None => run(),
            };
            let _ = done.send(());
            result
        });
        loop {
            // The receiver moves in and out: `detach` wants what it borrows to be Sync.
            let over;
            (over, finished) = py.detach(move || {
                let over = finished.recv_timeout(SIGNAL_POLL).is_ok();
                (over, finished)
            });
            if over || worker.is_finished() {
                break;
            }
            if interrupt.is_none()
                && let Err(e) = py.check_signals()
            {
                progress.stop.cancel();
                interrupt = Some(e);
            }
        }
        py.detach(|| worker.join())
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match outcome {
        Ok(Ok(result)) => result,
        Ok(Err(message)) => Err(errors::panicked(message)),
        Err(_) => Err(errors::panicked("the worker thread died".into())),
    }
}

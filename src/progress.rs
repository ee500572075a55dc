//! Progress of a long call, and the way to stop it: one interface for `run`, `compare`, `gen`,
//! `eval-affordance` and `train`. The library reports units done (trials, samples, batches)
//! and asks [`Progress::cancelled`] between units; the command line draws an indicatif bar,
//! the Python package checks for Ctrl-C, a test counts calls. [`Silent`] reports nothing.
//!
//! A cancelled call stops starting new units, lets those under way finish, and returns
//! [`Cancelled`]; what was written before (samples, checkpoints) stays, as after any stop.

use std::sync::atomic::{AtomicBool, Ordering};

/// Receives progress from a long call and may ask it to stop. Calls come from any of the
/// call's threads, hence `Sync`.
pub trait Progress: Sync {
    /// A stage of `total` units starts (`label` says which: a scenario, `samples`, an epoch).
    fn start(&self, label: &str, total: usize) {
        let _ = (label, total);
    }

    /// `n` more units are done.
    fn advance(&self, n: usize) {
        let _ = n;
    }

    /// A line worth showing beside the count (an epoch's metrics); dropped by default.
    fn note(&self, line: &str) {
        let _ = line;
    }

    /// The stage is over.
    fn finish(&self) {}

    /// Whether the caller wants the call to stop (checked between units).
    fn cancelled(&self) -> bool {
        false
    }
}

/// Reports nothing and never cancels.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}

/// A cancel switch to hand to a long call from another thread: [`CancelFlag::cancel`] makes
/// the call stop at its next unit.
#[derive(Debug, Default)]
pub struct CancelFlag(AtomicBool);

impl CancelFlag {
    /// A switch that is off.
    pub fn new() -> CancelFlag {
        CancelFlag::default()
    }

    /// Asks the call to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

impl Progress for CancelFlag {
    fn cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// The error of a call stopped through [`Progress::cancelled`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cancelled")]
pub struct Cancelled;

//! The cancellation token of a run, and the scope in which every
//! [`Stepper::run`](crate::Stepper::run) on a thread watches it.
//!
//! A caller that steps loops through code it does not control (a campaign
//! running a work's time-domain run) wraps the call in
//! [`Cancel::watch`]: any stepper run on this thread inside the call then
//! checks the token every [`CANCEL_CHECK_STEPS`] steps and stops with
//! [`DynamicsError::Cancelled`](crate::DynamicsError::Cancelled), so a long
//! run stops within milliseconds of the token being set, whatever its
//! length.

use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Steps between two checks of the watched token inside
/// [`Stepper::run`](crate::Stepper::run).
pub const CANCEL_CHECK_STEPS: u64 = 4096;

/// A cancellation token: cheap to clone, shared by every run it is given
/// to. A run checks it between chunks of steps and finishes its files
/// marked interrupted.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Arc<AtomicBool>);

thread_local! {
    /// The token the steppers of this thread watch, if any.
    static WATCHED: RefCell<Option<Cancel>> = const { RefCell::new(None) };
    /// Whether a stepper of this thread stopped for the watched token.
    static STOPPED: Cell<bool> = const { Cell::new(false) };
}

/// Restores the thread's previous watch when a [`Cancel::watch`] ends,
/// also by a panic.
struct Restore {
    previous: Option<Cancel>,
    stopped: bool,
}

impl Drop for Restore {
    fn drop(&mut self) {
        WATCHED.with(|w| *w.borrow_mut() = self.previous.take());
        STOPPED.with(|s| s.set(self.stopped));
    }
}

impl Cancel {
    /// A token nobody has cancelled.
    pub fn new() -> Cancel {
        Cancel::default()
    }

    /// Asks every run holding this token to stop at its next check.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether [`cancel`](Self::cancel) was called.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    /// Runs `f` with every [`Stepper::run`](crate::Stepper::run) of this
    /// thread watching this token (checked every [`CANCEL_CHECK_STEPS`]
    /// steps): `Some` of its result, or `None` if a stepper inside stopped
    /// because the token was set (whatever `f` made of that error, its
    /// result is a run cut short). Watches nest; the previous one is back
    /// when `f` returns or panics.
    pub fn watch<R>(&self, f: impl FnOnce() -> R) -> Option<R> {
        let restore = Restore {
            previous: WATCHED.with(|w| w.borrow_mut().replace(self.clone())),
            stopped: STOPPED.with(|s| s.replace(false)),
        };
        let result = f();
        let stopped = STOPPED.with(|s| s.get());
        drop(restore);
        (!stopped).then_some(result)
    }
}

/// Whether the token this thread's steppers watch is set; notes that a
/// stepper stops for it.
pub(crate) fn stop_requested() -> bool {
    let set = WATCHED.with(|w| w.borrow().as_ref().is_some_and(Cancel::is_cancelled));
    if set {
        STOPPED.with(|s| s.set(true));
    }
    set
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_watch_says_whether_a_stepper_stopped_and_restores_the_outer_one() {
        let (outer, inner) = (Cancel::new(), Cancel::new());
        let r = outer.watch(|| {
            inner.cancel();
            assert_eq!(inner.watch(stop_requested), None);
            // The outer token is not set: nothing stops.
            assert!(!stop_requested());
            7
        });
        assert_eq!(r, Some(7));
        assert!(!stop_requested(), "no watch outside");
    }
}

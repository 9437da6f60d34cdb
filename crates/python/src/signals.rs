//! Ctrl-C during a long computation: the computation runs detached from the interpreter
//! and, at each step its progress callback hears, attaches for a moment to run the
//! handlers of the signals that arrived (Python's `KeyboardInterrupt` for SIGINT). Where
//! one raises, the callback breaks, the computation stops at that step, and the handler's
//! exception is what the call raises. Without this a Ctrl-C waited for the whole
//! computation: minutes on a large edit or spectrum.

use pyo3::prelude::*;
use std::ops::ControlFlow;

/// The first exception a signal handler raised while a computation ran.
#[derive(Default)]
pub struct Signals {
    raised: Option<PyErr>,
}

impl Signals {
    /// Runs the handlers of the signals that arrived: `Break` once one has raised.
    pub fn check(&mut self) -> ControlFlow<()> {
        if self.raised.is_none() {
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.raised = Some(e);
            }
        }
        if self.raised.is_some() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    /// The computation's `outcome`: the handler's exception (`Err(Ok(..))`) where it
    /// stopped for one (`stopped(&e)`: the error of a callback that broke), else its own
    /// result or error (`Err(Err(..))`).
    pub fn outcome<T, E>(self, outcome: Result<T, E>, stopped: impl FnOnce(&E) -> bool) -> Result<T, Result<PyErr, E>> {
        match (outcome, self.raised) {
            (Err(e), Some(raised)) if stopped(&e) => Err(Ok(raised)),
            (outcome, _) => outcome.map_err(Err),
        }
    }
}

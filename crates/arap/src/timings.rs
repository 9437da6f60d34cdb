//! Seconds per phase of an edit, as the report gives them.

use serde::Serialize;

/// Seconds per phase, as the report gives them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Reading the input (filled in by the caller).
    pub load: f64,
    /// Building the operator.
    pub operator: f64,
    /// Factorisations and preconditioner set-up (the key frame's included; and step 1
    /// itself where [`crate::run_edit`] solved it beside the set-up).
    pub factorize: f64,
    /// Iterations (step 1 included, unless it was solved beside the set-up).
    pub iterate: f64,
    /// Step 1, the key-frame edit: of `iterate`, or of `factorize` where
    /// [`crate::run_edit`] solved it beside the set-up.
    pub keyframe: f64,
    /// Of `iterate`: step 2's local steps (4D rotations) and energy evaluations.
    pub local: f64,
    /// Of `iterate`: step 2's global steps (right-hand sides and linear solves).
    pub global: f64,
    /// Writing the output (filled in by the caller).
    pub write: f64,
}

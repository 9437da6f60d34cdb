//! `progress=True`: where a long computation stands, printed to standard error at most
//! every half second as `spacetime.<name>: <where>, <seconds> s`.

use std::time::{Duration, Instant};

/// The progress line of one call: shown only where it is `on`.
pub struct ProgressLine {
    name: &'static str,
    on: bool,
    started: Instant,
    last: Instant,
}

impl ProgressLine {
    /// The line of `spacetime.<name>`, its clock started now.
    pub fn new(name: &'static str, on: bool) -> Self {
        let now = Instant::now();
        Self { name, on, started: now, last: now }
    }

    /// Prints `at()` where it is on and half a second has passed since the last line.
    pub fn show(&mut self, at: impl FnOnce() -> String) {
        if self.on && self.last.elapsed() > Duration::from_millis(500) {
            eprintln!("spacetime.{}: {}, {:.1} s", self.name, at(), self.started.elapsed().as_secs_f64());
            self.last = Instant::now();
        }
    }
}

//! One module per subcommand.

pub mod demo;
pub mod edit;
pub mod fixture;
pub mod info;
pub mod noise;
pub mod operator;
pub mod render;
pub mod smooth;
pub mod spectrum;
pub mod view;

/// `n` and `noun`, plural unless `n` is 1: "1 frame", "3 frames".
pub fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A spinner on standard error while a long step runs, `what [elapsed]` (hidden where
/// standard error is not a terminal), cleared when dropped: `smooth` and `spectrum` ran
/// for minutes on a large sequence with nothing on the screen.
pub struct Spinner(indicatif::ProgressBar);

impl Spinner {
    /// Starts a spinner reading `what [elapsed]`, then its message
    /// ([`Spinner::set_message`]).
    pub fn new(what: &str) -> Self {
        Self::start(indicatif::ProgressBar::new_spinner(), &format!("{what} [{{elapsed}}] {{msg}}"))
    }

    /// Starts a spinner reading `what [elapsed] count`, where `count` may show the
    /// position ([`Spinner::set_position`]) as `{pos}` and `len` as `{len}`.
    pub fn counting(what: &str, count: &str, len: u64) -> Self {
        Self::start(indicatif::ProgressBar::new(len), &format!("{what} [{{elapsed}}] {count}"))
    }

    fn start(bar: indicatif::ProgressBar, template: &str) -> Self {
        let style = indicatif::ProgressStyle::with_template(&format!("{{spinner}} {template}"))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner());
        bar.set_style(style);
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        Spinner(bar)
    }

    /// The message [`Spinner::new`] shows after the time.
    pub fn set_message(&self, message: String) {
        self.0.set_message(message);
    }

    /// Moves the position [`Spinner::counting`] shows.
    pub fn set_position(&self, pos: u64) {
        self.0.set_position(pos);
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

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
    /// Starts a spinner reading `what`.
    pub fn new(what: &str) -> Self {
        let bar = indicatif::ProgressBar::new_spinner();
        let style = indicatif::ProgressStyle::with_template(&format!("{{spinner}} {what} [{{elapsed}}]"))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner());
        bar.set_style(style);
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        Spinner(bar)
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

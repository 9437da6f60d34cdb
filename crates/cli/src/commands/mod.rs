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

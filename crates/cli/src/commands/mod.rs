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

//! One module per subcommand.

pub mod fixture;
pub mod info;
pub mod operator;

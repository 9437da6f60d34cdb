//! One module per subcommand.

pub mod edit;
pub mod fixture;
pub mod info;
pub mod operator;

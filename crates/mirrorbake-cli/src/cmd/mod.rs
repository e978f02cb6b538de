//! One module per subcommand, plus the input handling they share.

pub mod bake;
pub mod bench;
pub mod compare;
pub mod demo;
pub mod info;
pub mod inputs;
pub mod render;

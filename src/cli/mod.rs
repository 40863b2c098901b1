//! The command line: a thin layer over the library, one file per subcommand.

pub mod bench;
pub mod compare;
pub mod features;
pub mod preprocess;
pub mod robot;
pub mod run;
pub mod scenario;
pub mod scenarios;
pub mod sensitivity;
pub mod stream;
pub mod study;

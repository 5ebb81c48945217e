//! The `calval` command line: a thin layer over the library.
//!
//! Exit codes: 0 success (every validation passed), 1 a validation failed, 2 an error.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run() {
        Ok(outcome) => outcome.exit_code(),
        Err(e) => {
            eprintln!("calval: error: {e}");
            ExitCode::from(2)
        }
    }
}

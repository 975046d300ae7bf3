//! The `sortcell` command line, built in this package so that its tests can run it (and the
//! line's child processes, which the supervisor starts from the same executable).

use std::process::ExitCode;

fn main() -> ExitCode {
    sortcell::cli::main()
}

//! `sortcell`: the sorting cell's one binary. See README.md for every subcommand.

use std::process::ExitCode;

fn main() -> ExitCode {
    sortcell::cli::main()
}

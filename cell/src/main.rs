//! `sortcell`: the sorting cell's one binary. See README.md for every subcommand.

use std::process::ExitCode;

/// mimalloc keeps freed memory for reuse across files; glibc's malloc trimmed and regrew the
/// heap around every file of `sortcell estimate` (page faults, and TLB shootdowns between the
/// worker threads).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    sortcell::cli::main()
}

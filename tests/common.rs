//! Shared helpers of the command-line and multi-process tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};

/// The repository root (the tests run the binary from there, like a user).
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A fresh scratch folder under target/, unique per test and process.
pub fn scratch(name: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let dir = repo().join("target/test-scratch").join(format!(
        "{name}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A cell name no other test (or run) uses: isolates the iceoryx2 services.
pub fn cell_name(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "t{}-{tag}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    )
}

/// `sortcell ARGS...` run from the repository root.
pub fn sortcell() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sortcell-under-test"));
    c.current_dir(repo()).stdin(Stdio::null());
    c
}

/// Runs to completion (the binary's own timeouts bound every wait).
pub fn run(args: &[&str]) -> Output {
    sortcell().args(args).output().unwrap()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `sortcell run --json` with a unique cell and the journal and output in `dir`.
pub fn run_line(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let cell = cell_name("line");
    let journal = dir.join("journal.jsonl");
    let mut args = vec![
        "run",
        "--json",
        "--cell",
        &cell,
        "--out",
        dir.to_str().unwrap(),
        "--journal",
        journal.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert!(
        out.status.success(),
        "sortcell run failed:\n{}",
        stderr(&out)
    );
    serde_json::from_str(stdout(&out).trim()).unwrap()
}

/// The records of a journal file, in order.
pub fn journal_records(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

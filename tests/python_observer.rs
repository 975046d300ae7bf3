//! The Python observer (examples/python/observe.py, iceoryx2's Python package 0.10) against a
//! live cell: it must find the cell's services with the cell's own iceoryx2 prefix and root,
//! read `estimates` with the ctypes mirror of `EstimateMsg`, print every object's final
//! estimate as the journal records it, and exit by itself when the cell stops.
//!
//! Needs the venv `.ci/run` makes (`python3 -m venv .venv && .venv/bin/pip install
//! 'iceoryx2==0.10.*'`; or `SORTCELL_PYTHON=/path/to/python`). Without it the test is skipped
//! with a message, except under CI (`CI` set), where it fails.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{cell_name, repo, scratch, sortcell, stderr};
use serde_json::Value;

fn python() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("SORTCELL_PYTHON") {
        return Some(PathBuf::from(path));
    }
    let venv = repo().join(".venv/bin/python");
    let has_iceoryx2 = Command::new(&venv)
        .args(["-c", "import iceoryx2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    has_iceoryx2.then_some(venv)
}

/// Kills the child when the test ends, however it ends.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_python_observer_prints_a_live_cells_estimates() {
    let Some(python) = python() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have the Python venv: .ci/run creates .venv with iceoryx2==0.10.*"
        );
        eprintln!(
            "SKIPPED: no Python with iceoryx2 at .venv/bin/python (python3 -m venv .venv && \
             .venv/bin/pip install 'iceoryx2==0.10.*', or set SORTCELL_PYTHON)"
        );
        return;
    };
    let cell = cell_name("py");
    let dir = scratch("py-observer");
    let journal = dir.join("journal.jsonl");
    let mut observer = Killed(
        Command::new(python)
            .current_dir(repo())
            .args(["examples/python/observe.py", "--cell", &cell, "--json"])
            .args(["--wait", "60", "--timeout", "120"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // Start the cell once the observer is up and polling for it (the topic keeps no history).
    let (tx, rx) = mpsc::channel();
    let err = observer.0.stderr.take().unwrap();
    let err_reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line.clone());
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let first = rx.recv_timeout(Duration::from_secs(30)).unwrap();
    assert!(first.starts_with("waiting for cell"), "{first}");

    let run = sortcell()
        .args(["run", "--count", "5", "--json", "--cell", &cell])
        .args(["--out", dir.to_str().unwrap()])
        .args(["--journal", journal.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", stderr(&run));

    // The observer exits by itself about a second after the cell's estimator is gone.
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(status) = observer.0.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "the observer did not exit");
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut out = String::new();
    observer
        .0
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    let err = err_reader.join().unwrap();
    assert!(status.success(), "{status}\n{err}");
    for topic in [
        "gripper_samples",
        "estimates",
        "commands",
        "results",
        "heartbeat",
    ] {
        let service = format!("sortcell/{cell}/gen3/{topic}");
        assert!(err.contains(&service), "{service} not listed:\n{err}");
    }
    assert!(err.contains("the cell stopped"), "{err}");

    let printed: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let records: Vec<Value> = std::fs::read_to_string(&journal)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 5);
    for record in &records {
        // The journal's key for the object id (`object_id`, or `id` as in summary.json).
        let id = record.get("object_id").or(record.get("id")).unwrap();
        let k_pa = record["estimate"]["k_pa"].as_f64().unwrap();
        let matching = printed.iter().filter(|e| {
            &e["object_id"] == id
                && e["is_final"] == true
                && e["hc_k_pa"]
                    .as_f64()
                    .is_some_and(|k| (k - k_pa).abs() <= 1e-9 * k_pa)
        });
        assert!(
            matching.count() >= 1,
            "no final estimate of object {id} with K = {k_pa} Pa among:\n{out}"
        );
    }
}

/// The wire types as README.md documents them and observe.py mirrors them: the iceoryx2 type
/// name of each payload (from its `#[type_name]` in payload.rs) and its size. A payload change
/// that bumps a type name fails here until both are updated.
#[test]
fn the_readme_and_the_observer_name_the_payloads_as_the_cell_does() {
    use sortcell::ipc::{
        EstimateMsg, GripperSample, Heartbeat, SkillCommand, SkillResult, SqueezeVerdict,
    };
    let source = std::fs::read_to_string(repo().join("cell/src/ipc/payload.rs")).unwrap();
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let observer = std::fs::read_to_string(repo().join("examples/python/observe.py")).unwrap();
    let sizes = [
        ("GripperSample", size_of::<GripperSample>()),
        ("EstimateMsg", size_of::<EstimateMsg>()),
        ("SkillCommand", size_of::<SkillCommand>()),
        ("SkillResult", size_of::<SkillResult>()),
        ("Heartbeat", size_of::<Heartbeat>()),
        ("SqueezeVerdict", size_of::<SqueezeVerdict>()),
    ];
    for (name, size) in sizes {
        // `#[type_name("sortcell::v1::EstimateMsg")]` ... `pub struct EstimateMsg {`
        let at = source.find(&format!("pub struct {name} {{")).unwrap();
        let attribute = source[..at].rfind("#[type_name(\"").unwrap() + "#[type_name(\"".len();
        let type_name = &source[attribute..attribute + source[attribute..].find('"').unwrap()];
        assert!(type_name.ends_with(name), "{type_name}");
        let row = format!("| `{type_name}` | {size} |");
        assert!(readme.contains(&row), "README.md lacks the row {row}");
        if name == "EstimateMsg" {
            assert!(
                observer.contains(&format!("TYPE_NAME = \"{type_name}\""))
                    && observer.contains(&format!("SIZE = {size}\n")),
                "examples/python/observe.py must mirror {type_name} ({size} bytes)"
            );
        }
    }
}

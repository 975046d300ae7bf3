//! The line end to end: real processes (supervisor, driver, estimator) and real iceoryx2
//! services, each test on its own cell name so that parallel tests never see each other.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::{cell_name, repo, run, scratch, sortcell, stderr, stdout};
use serde_json::Value;

/// `sortcell run --json` with a unique cell and the journal and output in `dir`.
fn run_line(dir: &Path, extra: &[&str]) -> Value {
    let cell = cell_name("line");
    let journal = dir.join("journal.jsonl");
    let mut args = vec![
        "run", "--json", "--cell", &cell, "--out", dir.to_str().unwrap(),
        "--journal", journal.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert!(out.status.success(), "sortcell run failed:\n{}", stderr(&out));
    serde_json::from_str(stdout(&out).trim()).unwrap()
}

fn journal_ids(path: &Path) -> Vec<u64> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap()["object_id"].as_u64().unwrap())
        .collect()
}

fn assert_all_correct(summary: &Value, objects: u64) {
    assert_eq!(summary["objects"], objects, "{summary}");
    let wrong: Vec<&Value> = summary["outcomes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| o["class"] != o["expected"] || o["bin"] != o["expected"])
        .collect();
    assert!(wrong.is_empty(), "misclassified: {wrong:?}");
    assert_eq!(summary["accuracy"], 1.0);
}

#[test]
fn gen3_2f85_sorts_100_waste_objects_into_the_right_bins() {
    let dir = scratch("gen3");
    let summary = run_line(&dir, &["--count", "100", "--seed", "11"]);
    assert_all_correct(&summary, 100);
    let ids = journal_ids(&dir.join("journal.jsonl"));
    assert_eq!(ids, (0..100).collect::<Vec<_>>(), "one record per object, in order");
    for plot in ["stress_strain.svg", "k_eta.svg", "summary.json"] {
        assert!(dir.join(plot).exists(), "{plot}");
    }
    assert!(summary["cycle_time_s_mean"].as_f64().unwrap() > 0.0);
}

#[test]
fn ur10_ft300_sorts_100_waste_objects_into_the_right_bins() {
    let dir = scratch("ft300");
    let text = std::fs::read_to_string(repo().join("config/cell_ur10.yaml")).unwrap();
    let config = text
        .replacen("gripper: onrobot_rg6", "gripper: robotiq_ft300", 1)
        .replacen("policy: policies/recycling_rg6.yaml", "policy: policies/recycling.yaml", 1);
    let path = dir.join("cell_ft300.yaml");
    std::fs::write(&path, config).unwrap();
    let summary = run_line(&dir, &["--config", path.to_str().unwrap(), "--count", "100", "--seed", "12"]);
    assert_all_correct(&summary, 100);
}

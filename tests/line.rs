//! The line end to end: real processes (supervisor, driver, estimator) and real iceoryx2
//! services, each test on its own cell name so that parallel tests never see each other.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::{cell_name, journal_records, repo, run, run_line, scratch, sortcell, stderr, stdout};
use serde_json::Value;

fn journal_ids(path: &Path) -> Vec<u64> {
    journal_records(path)
        .iter()
        .map(|r| r["object_id"].as_u64().unwrap())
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
    assert_eq!(
        ids,
        (0..100).collect::<Vec<_>>(),
        "one record per object, in order"
    );
    for plot in ["stress_strain.svg", "k_eta.svg", "summary.json"] {
        assert!(dir.join(plot).exists(), "{plot}");
    }
    assert!(summary["cycle_time_s_mean"].as_f64().unwrap() > 0.0);
}

#[test]
fn the_fast_gen3_config_sorts_over_10_objects_per_minute_at_99_5_percent() {
    // config/cell_fast.yaml: the 2F-85's fastest squeeze with a speed change at 32 N, the early
    // decision and the lift while squeezing (issue goal: >= 10 objects/min at >= 99.5 %; the
    // 2,000-object seeds of BENCHMARKS.md are not this one).
    let dir = scratch("fast");
    let summary = run_line(
        &dir,
        &[
            "--config",
            "config/cell_fast.yaml",
            "--count",
            "300",
            "--seed",
            "15",
        ],
    );
    let accuracy = summary["accuracy"].as_f64().unwrap();
    let per_min = summary["objects_per_min"].as_f64().unwrap();
    assert_eq!(summary["objects"], 300, "{summary}");
    assert!(accuracy >= 0.995, "accuracy {accuracy}");
    assert!(per_min >= 10.0, "{per_min} objects/min (simulated)");
    // The squeezes ended early: far shorter than the study's 1.6 mm/s (about 74 s).
    let squeeze_s = summary["phase_s_mean"]["squeeze"].as_f64().unwrap();
    assert!(squeeze_s < 2.0, "mean squeeze {squeeze_s} s");
    // Most squeezes released on the orchestrator's verdict (the estimator's provisional
    // estimate certain of a class), and the final estimate's class agreed with it.
    let records = journal_records(&dir.join("journal.jsonl"));
    let early: Vec<&Value> = records.iter().filter(|r| !r["early"].is_null()).collect();
    assert!(early.len() >= 150, "{} of 300 decided early", early.len());
    for r in &early {
        let e = &r["early"];
        assert_eq!(
            e["class"], r["class"],
            "object {}: early and final class",
            r["object_id"]
        );
        let at_s = e["at_s"].as_f64().unwrap();
        let squeeze_s = r["timings"]["squeeze_s"].as_f64().unwrap();
        assert!(at_s > 0.0 && at_s < squeeze_s, "{r}");
    }
}

#[test]
fn ur10_ft300_sorts_100_waste_objects_into_the_right_bins() {
    // config/cell_ur10_ft300.yaml with its own policy (the press's fixed 30 mm/s: see there).
    let dir = scratch("ft300");
    let summary = run_line(
        &dir,
        &[
            "--config",
            "config/cell_ur10_ft300.yaml",
            "--count",
            "100",
            "--seed",
            "12",
        ],
    );
    assert_all_correct(&summary, 100);
}

#[test]
fn ur10_rg6_sorts_the_cans_as_metal_and_rejects_what_it_cannot_measure() {
    // config/cell_ur10.yaml: the RG6 reports a sample only at each force threshold (the first
    // at 19.6 N), which the waste set's paper and plastic never reach (README, Known gaps).
    let dir = scratch("rg6");
    let summary = run_line(
        &dir,
        &[
            "--config",
            "config/cell_ur10.yaml",
            "--count",
            "60",
            "--seed",
            "13",
        ],
    );
    let outcomes = summary["outcomes"].as_array().unwrap();
    assert_eq!(outcomes.len(), 60);
    let cans = outcomes.iter().filter(|o| o["expected"] == "metal");
    assert!(cans.clone().count() > 5, "the stream holds cans");
    for can in cans {
        assert_eq!(
            (&can["class"], &can["bin"]),
            (&Value::from("metal"), &Value::from("metal")),
            "{can}"
        );
    }
    for other in outcomes.iter().filter(|o| o["expected"] != "metal") {
        assert_eq!(other["bin"], "reject", "{other}");
        let reason = other["reason"].as_str().unwrap_or("");
        assert!(reason.contains("too few samples"), "{other}");
    }
    // No eta from the RG6: the discrimination figure is the K-n plane.
    assert!(dir.join("k_n.svg").exists() && !dir.join("k_eta.svg").exists());
}

/// Polls (bounded) until the journal holds at least `n` records.
fn wait_for_records(journal: &Path, n: usize, child: &mut std::process::Child) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(90) {
        let count = std::fs::read_to_string(journal).map_or(0, |t| t.lines().count());
        if count >= n {
            return;
        }
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the run ended ({status}) before the journal reached {n} records");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    panic!("the journal did not reach {n} records in 90 s");
}

fn spawn_run(dir: &Path, cell: &str, extra: &[&str]) -> std::process::Child {
    use std::os::unix::process::CommandExt;
    let journal = dir.join("journal.jsonl");
    sortcell()
        .process_group(0) // its own group: a group signal reaches the run, not the test
        .args([
            "run",
            "--json",
            "--cell",
            cell,
            "--out",
            dir.to_str().unwrap(),
        ])
        .args(["--journal", journal.to_str().unwrap()])
        .args(extra)
        // Files, not pipes: a pipe nobody reads would fill and block the run's logging.
        .stdout(std::fs::File::create(dir.join(format!("stdout-{cell}.json"))).unwrap())
        .stderr(std::fs::File::create(dir.join(format!("stderr-{cell}.log"))).unwrap())
        .spawn()
        .unwrap()
}

/// Waits (bounded) for a spawned run to end; its stdout and stderr as text.
fn finish(
    mut child: std::process::Child,
    dir: &Path,
    cell: &str,
) -> (std::process::ExitStatus, String, String) {
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("the run did not end in 120 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let read = |name: String| std::fs::read_to_string(dir.join(name)).unwrap();
    (
        status,
        read(format!("stdout-{cell}.json")),
        read(format!("stderr-{cell}.log")),
    )
}

#[test]
fn a_policy_edit_takes_effect_for_the_next_object_and_a_broken_one_is_refused() {
    let dir = scratch("reload");
    let policy = dir.join("policy.yaml");
    let original = std::fs::read_to_string(repo().join("policies/recycling.yaml")).unwrap();
    std::fs::write(&policy, &original).unwrap();
    let cell = cell_name("reload");
    let journal = dir.join("journal.jsonl");
    let mut child = spawn_run(
        &dir,
        &cell,
        &[
            "--count",
            "600",
            "--seed",
            "5",
            "--policy",
            policy.to_str().unwrap(),
        ],
    );
    wait_for_records(&journal, 30, &mut child);
    // A valid edit: metal now goes to the too_stiff bin.
    let metal = original
        .find("  - id: metal\n    bin: metal")
        .expect("metal class in the shipped policy");
    let mut edited = original.clone();
    edited.replace_range(
        metal..metal + "  - id: metal\n    bin: metal".len(),
        "  - id: metal\n    bin: too_stiff",
    );
    std::fs::write(&policy, &edited).unwrap();
    let edited_at = std::fs::read_to_string(&journal).unwrap().lines().count();
    wait_for_records(&journal, edited_at + 60, &mut child);
    // A broken edit: refused with the file, line and column; the last good policy stays.
    // (an inverted range: metal's K from 2e5 to 1e5 Pa)
    let broken = edited.replacen(
        "hc_k_pa: {min: 27000, max: 1.0e5}",
        "hc_k_pa: {min: 2.0e5, max: 1.0e5}",
        1,
    );
    assert_ne!(broken, edited);
    std::fs::write(&policy, &broken).unwrap();
    let typo_line = broken
        .lines()
        .position(|l| l.contains("min: 2.0e5"))
        .unwrap()
        + 1;
    let broken_at = std::fs::read_to_string(&journal).unwrap().lines().count();
    let (status, out, log) = finish(child, &dir, &cell);
    assert!(status.success(), "{log}");
    let summary: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(summary["objects"], 600, "the run goes on to the end");
    let outcomes = summary["outcomes"].as_array().unwrap();
    let metal_bins = |range: std::ops::Range<usize>| -> Vec<String> {
        outcomes[range]
            .iter()
            .filter(|o| o["class"] == "metal")
            .map(|o| o["bin"].as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        metal_bins(0..edited_at).iter().all(|b| b == "metal"),
        "before the edit"
    );
    // The next object after the edit may already have been requested: allow one in flight.
    let after = metal_bins(edited_at + 2..broken_at);
    assert!(
        !after.is_empty() && after.iter().all(|b| b == "too_stiff"),
        "{after:?}"
    );
    let after_broken = metal_bins(broken_at + 2..600);
    assert!(
        !after_broken.is_empty() && after_broken.iter().all(|b| b == "too_stiff"),
        "last good policy kept"
    );
    let policy_name = policy.to_str().unwrap();
    assert!(
        log.contains(policy_name)
            && (log.contains(&format!("line {typo_line}, column"))
                || log.contains(&format!("line {}, column", typo_line + 1)))
            && log.contains("keeping the last good policy"),
        "refusal names file and line: {log}"
    );
}

#[test]
fn a_killed_supervisor_restarted_on_the_same_journal_records_each_object_once() {
    let dir = scratch("restart");
    let cell = cell_name("restart");
    let journal = dir.join("journal.jsonl");
    let args = ["--count", "200", "--seed", "9"];
    let mut child = spawn_run(&dir, &cell, &args);
    wait_for_records(&journal, 40, &mut child);
    child.kill().unwrap(); // SIGKILL: no clean-up of any kind
    child.wait().unwrap();
    let before = journal_ids(&journal);
    assert!(before.len() >= 40 && before.len() < 200, "{}", before.len());
    // The same command again: the orphaned nodes exit, stale services are cleaned, and the run
    // continues after the last record.
    let cell2 = cell_name("restart");
    let again = spawn_run(&dir, &cell2, &args);
    let (status, out, log) = finish(again, &dir, &cell2);
    assert!(status.success(), "{log}");
    let ids = journal_ids(&journal);
    assert_eq!(
        ids,
        (0..200).collect::<Vec<_>>(),
        "every object exactly once, none lost"
    );
    let summary: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(summary["objects"], 200);
    let resuming = format!(
        "the {} objects already recorded there are not sorted again",
        before.len()
    );
    assert!(
        log.contains(&resuming),
        "the restart says it resumes: {log}"
    );
}

#[test]
fn ctrl_c_finishes_the_object_in_the_cell_records_it_and_stops_the_nodes() {
    let dir = scratch("ctrlc");
    let cell = cell_name("ctrlc");
    let journal = dir.join("journal.jsonl");
    // -v: the driver's shut-down is an info line.
    let mut child = spawn_run(&dir, &cell, &["-v", "--count", "5000", "--seed", "4"]);
    wait_for_records(&journal, 20, &mut child);
    // As a terminal's Ctrl-C does: SIGINT to the whole process group (supervisor and nodes).
    let group = format!("-{}", child.id());
    let status = std::process::Command::new("kill")
        .args(["-INT", "--", &group])
        .status()
        .unwrap();
    assert!(status.success());
    let (status, out, log) = finish(child, &dir, &cell);
    // Stopped before the end of its stream: the run says so (130, as a shell reports SIGINT).
    assert_eq!(status.code(), Some(130), "{log}");
    let ids = journal_ids(&journal);
    assert!(ids.len() >= 20 && ids.len() < 5000, "{}", ids.len());
    assert_eq!(
        ids,
        (0..ids.len() as u64).collect::<Vec<_>>(),
        "one record per object, none lost"
    );
    let summary: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(summary["objects"], ids.len());
    assert_eq!(summary["complete"], false);
    assert_eq!(summary["missing"], 5000 - ids.len());
    assert!(
        summary["why"].as_str().unwrap().contains("Ctrl-C"),
        "{summary}"
    );
    assert!(
        log.contains("driver shuts down"),
        "the driver was stopped: {log}"
    );
}

/// What a cell leaves in /dev/shm and under the iceoryx2 root (empty once a run ended).
fn cell_leftovers(cell: &str) -> Vec<String> {
    let mut left: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with(&format!("sc_{cell}_")))
        .collect();
    for path in [
        format!("/tmp/iceoryx2/sortcell/{cell}"),
        format!("/tmp/iceoryx2/sortcell/{cell}.owner"),
    ] {
        if Path::new(&path).exists() {
            left.push(path);
        }
    }
    left
}

#[test]
fn a_live_cell_refuses_a_second_run_and_a_stray_node_and_is_left_clean() {
    let dir = scratch("owned");
    let cell = cell_name("owned");
    let journal = dir.join("journal.jsonl");
    let mut child = spawn_run(&dir, &cell, &["--count", "5000", "--seed", "4"]);
    wait_for_records(&journal, 3, &mut child);
    let pid = child.id().to_string();

    let other = dir.join("other.jsonl");
    let second = run(&[
        "run",
        "--cell",
        &cell,
        "--count",
        "3",
        "--journal",
        other.to_str().unwrap(),
    ]);
    assert_eq!(second.status.code(), Some(1), "{}", stderr(&second));
    let refused = stderr(&second);
    assert!(
        refused.contains("in use by a live run") && refused.contains(&format!("pid {pid}")),
        "{refused}"
    );
    assert!(!other.exists(), "the refused run touched no journal");

    // A node started by hand, even naming the run's pid, cannot join.
    let stray = run(&[
        "node",
        "estimator",
        "--cell",
        &cell,
        "--arm",
        "gen3",
        "--parent-pid",
        &pid,
        "--run-id",
        "1",
    ]);
    assert!(!stray.status.success());
    assert!(stderr(&stray).contains("not by hand"), "{}", stderr(&stray));

    let group = format!("-{pid}");
    let status = std::process::Command::new("kill")
        .args(["-INT", "--", &group])
        .status()
        .unwrap();
    assert!(status.success());
    let (status, _, log) = finish(child, &dir, &cell);
    assert_eq!(status.code(), Some(130), "{log}");
    assert_eq!(cell_leftovers(&cell), Vec::<String>::new());
}

#[test]
fn resume_continues_from_the_set_of_recorded_ids_and_reports_foreign_ones() {
    let dir = scratch("resumeset");
    let cell = cell_name("resumeset");
    let first = run_line(&dir, &["--count", "4", "--seed", "5"]);
    assert_eq!(first["objects"], 4);
    assert_eq!(first["complete"], true);
    // A record of an id far outside the stream (another line's journal pasted in).
    let journal = dir.join("journal.jsonl");
    let text = std::fs::read_to_string(&journal).unwrap();
    let mut foreign: Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    foreign["object_id"] = 5000.into();
    std::fs::write(&journal, format!("{text}{foreign}\n")).unwrap();

    let out = sortcell()
        .args([
            "run", "--json", "--cell", &cell, "--count", "7", "--seed", "5",
        ])
        .args(["--out", dir.to_str().unwrap()])
        .args(["--journal", journal.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let summary: Value = serde_json::from_str(stdout(&out).trim()).unwrap();
    assert_eq!(summary["objects"], 7, "ids 4..7 sorted, 5000 not counted");
    assert_eq!(summary["complete"], true);
    assert_eq!(summary["foreign_ids"], serde_json::json!([5000]));
    assert!(
        stderr(&out).contains("outside this run's stream"),
        "{}",
        stderr(&out)
    );
    let mut ids = journal_ids(&journal);
    ids.sort_unstable();
    assert_eq!(ids, vec![0, 1, 2, 3, 4, 5, 6, 5000]);
}

/// The pid of the run's child process whose command line holds `node <kind>`.
fn node_pid(run_pid: u32, kind: &str) -> Option<u32> {
    std::fs::read_dir("/proc")
        .ok()?
        .flatten()
        .find_map(|entry| {
            let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(entry.path().join("stat")).ok()?;
            // pid (comm) state ppid ...: the comm may hold spaces, so split after its ')'.
            let ppid: u32 = stat
                .rsplit_once(')')?
                .1
                .split_whitespace()
                .nth(1)?
                .parse()
                .ok()?;
            let cmdline = std::fs::read(entry.path().join("cmdline")).ok()?;
            let args: Vec<&[u8]> = cmdline.split(|&b| b == 0).collect();
            let is_node = args
                .windows(2)
                .any(|w| w[0] == b"node" && w[1] == kind.as_bytes());
            (ppid == run_pid && is_node).then_some(pid)
        })
}

fn signal(pid: u32, name: &str) {
    let status = std::process::Command::new("kill")
        .args([&format!("-{name}"), "--", &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success(), "kill -{name} {pid}");
}

#[test]
fn a_second_ctrl_c_to_the_supervisor_stops_at_once_and_resume_sorts_the_stopped_object() {
    let dir = scratch("ctrlc2");
    // Object 2's squeeze stalls 6 s in the driver: a window in which it is surely in the cell.
    let scenario = dir.join("stall.yaml");
    std::fs::write(
        &scenario,
        "name: ctrlc-twice\narm: kinova_gen3\ngripper: robotiq_2f85\nseed: 21\nobjects:\n  \
         - {material: small_box, expect: paper, repeat: 5}\nfaults:\n  \
         - {kind: stall_driver, object: 2, seconds: 6}\n",
    )
    .unwrap();
    let journal = dir.join("journal.jsonl");
    let cell = cell_name("ctrlc2");
    let args = ["--scenario", scenario.to_str().unwrap()];
    let mut child = spawn_run(&dir, &cell, &args);
    wait_for_records(&journal, 2, &mut child);
    std::thread::sleep(Duration::from_millis(500));
    // To the supervisor alone (not the group): once finishes the object, twice stops now.
    signal(child.id(), "INT");
    std::thread::sleep(Duration::from_millis(100));
    signal(child.id(), "INT");
    let (status, _, log) = finish(child, &dir, &cell);
    assert_eq!(status.code(), Some(130), "{log}");
    let records = journal_records(&journal);
    assert_eq!(
        records.len(),
        3,
        "objects 0 and 1 sorted, 2 stopped: {records:?}"
    );
    let stopped = &records[2];
    assert_eq!(stopped["object_id"], 2);
    assert_eq!(stopped["bin"], Value::Null, "{stopped}");
    assert!(
        stopped["reason"].as_str().unwrap().starts_with("stopped: "),
        "{stopped}"
    );

    // The same objects on the same journal, without the fault (a scenario run starts its
    // journal afresh): the stopped object is sorted, the rest follow.
    let list = dir.join("objects.yaml");
    std::fs::write(
        &list,
        "objects:\n  - {material: small_box, expect: paper, repeat: 5}\n",
    )
    .unwrap();
    let cell2 = cell_name("ctrlc2");
    let again = spawn_run(
        &dir,
        &cell2,
        &["--objects", list.to_str().unwrap(), "--seed", "21"],
    );
    let (status, _, log) = finish(again, &dir, &cell2);
    assert!(status.success(), "{log}");
    let records = journal_records(&journal);
    let ids: Vec<u64> = records
        .iter()
        .map(|r| r["object_id"].as_u64().unwrap())
        .collect();
    assert_eq!(
        ids,
        [0, 1, 2, 2, 3, 4],
        "the stop record, then object 2 sorted once"
    );
    let resorted = &records[3];
    assert_eq!(resorted["bin"], "paper", "{resorted}");
}

#[test]
fn a_frozen_driver_is_killed_as_hung_and_restarted_and_every_object_is_recorded_once() {
    let dir = scratch("frozen");
    let cell = cell_name("frozen");
    let journal = dir.join("journal.jsonl");
    let mut child = spawn_run(&dir, &cell, &["--count", "20", "--seed", "6"]);
    wait_for_records(&journal, 5, &mut child);
    let driver = node_pid(child.id(), "driver").expect("the run's driver process");
    // Alive but silent: no heartbeat, no result, whatever state the cell is in.
    signal(driver, "STOP");
    let stopped_at = journal_ids(&journal).len();
    let (status, out, log) = finish(child, &dir, &cell);
    assert!(status.success(), "{log}");
    assert!(
        log.contains("node hung") || log.contains("no object within timeouts.object_s"),
        "the frozen driver was noticed: {log}"
    );
    assert!(log.contains("node restarted"), "{log}");
    let mut ids = journal_ids(&journal);
    ids.sort_unstable();
    assert_eq!(ids, (0..20).collect::<Vec<_>>(), "every object once");
    let summary: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(summary["complete"], true, "{summary}");
    // The objects after the one in the cell at the freeze sort normally on the new node.
    let outcomes = summary["outcomes"].as_array().unwrap();
    let wrong: Vec<&Value> = outcomes
        .iter()
        .filter(|o| o["object_id"].as_u64().unwrap() > stopped_at as u64 + 1)
        .filter(|o| o["bin"] != o["expected"])
        .collect();
    assert!(wrong.is_empty(), "{wrong:?}");
}

#[test]
fn a_squeeze_ends_at_its_time_budget() {
    // config/cell.yaml with `squeeze.budget_s: 10`: at 1.6 mm/s the compression stops after
    // 10 s (16 mm of travel, 5 of them before contact) instead of at 80 % strain after ~37 s,
    // then releases as always.
    let dir = scratch("budget");
    let text = std::fs::read_to_string(repo().join("config/cell.yaml")).unwrap();
    let policy = repo().join("policies/recycling.yaml");
    let text = text
        .replace(
            "policy: ../policies/recycling.yaml",
            &format!("policy: {}", policy.display()),
        )
        .replace(
            "  force_limit_n: 50 ",
            "  budget_s: 10\n  force_limit_n: 50 ",
        );
    assert!(text.contains("budget_s: 10\n"));
    let config = dir.join("cell.yaml");
    std::fs::write(&config, text).unwrap();
    let config = config.to_str().unwrap();
    run_line(&dir, &["--config", config, "--count", "3", "--seed", "11"]);
    for r in journal_records(&dir.join("journal.jsonl")) {
        let squeeze_s = r["timings"]["squeeze_s"].as_f64().unwrap();
        let max_strain = r["estimate"]["max_strain"].as_f64().unwrap();
        // 10 s closing and as long opening again.
        assert!((19.0..21.0).contains(&squeeze_s), "{r}");
        assert!(max_strain < 0.3, "{r}");
    }
}

#[test]
fn on_a_wall_clock_the_device_node_releases_on_a_verdict_without_waiting_for_it() {
    // With `--real-time` the simulator paces each sample to the wall clock (5 ms apart at the
    // 2F-85's full speed) and the device node never waits for a verdict, as on hardware: the
    // verdict acts on the sample after it arrives. The same object unpaced (where the node
    // waits for each due verdict) is the reference; had the verdict come too late, the squeeze
    // would have run to its budget (1.73 s for this can instead of 0.79 s).
    let runs: Vec<Value> = [false, true]
        .into_iter()
        .map(|real_time| {
            let dir = scratch(if real_time { "wall-clock" } else { "unpaced" });
            let mut args = vec![
                "--config",
                "config/cell_fast.yaml",
                "--count",
                "1",
                "--seed",
                "5",
            ];
            if real_time {
                args.push("--real-time");
            }
            run_line(&dir, &args);
            journal_records(&dir.join("journal.jsonl")).remove(0)
        })
        .collect();
    let (unpaced, wall) = (&runs[0], &runs[1]);
    assert_eq!(unpaced["material"], "aluminium_can");
    assert_eq!(wall["class"], "metal", "{wall}");
    let samples = |r: &Value| r["early"]["samples"].as_u64().unwrap();
    assert!(samples(wall) >= samples(unpaced), "{wall} {unpaced}");
    let squeeze_s = |r: &Value| r["timings"]["squeeze_s"].as_f64().unwrap();
    assert!(
        squeeze_s(wall) < squeeze_s(unpaced) + 0.5,
        "the release came late: {wall}"
    );
}

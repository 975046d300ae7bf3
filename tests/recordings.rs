//! Recordings through the binary: `sim squeeze --mcap`, `estimate` on MCAP, the README's
//! walk-through (`run` records where the line makes the samples, `replay` gives the same numbers
//! and summary, a widened box and its dead band in `policy eval`, a moved edge and what it
//! changes in `replay`, `policy fit` for the UR10 + FT300 from its own recording, `policy
//! check`, sorting another seed with it), a SIGKILLed `run` and a SIGKILLed `sim record` read
//! back up to their last decided object, and `run --live` seen by a Foxglove WebSocket client.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::{cell_name, run, run_line, scratch, sortcell, stderr, stdout};
use serde_json::Value;

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "sortcell {}: {}",
        args.join(" "),
        stderr(&out)
    );
    stdout(&out)
}

fn json(args: &[&str]) -> Value {
    serde_json::from_str(&ok(args)).unwrap()
}

#[test]
fn a_one_squeeze_recording_estimates_as_its_csv_does() {
    let dir = scratch("mcap-squeeze");
    let mcap = dir.join("can.mcap");
    let mcap = mcap.to_str().unwrap();
    let squeeze = [
        "sim",
        "squeeze",
        "--material",
        "steel_can",
        "--device",
        "2f85",
        "--seed",
        "4",
    ];
    let mut with_mcap = squeeze.to_vec();
    with_mcap.extend(["--mcap", mcap, "--policy", "policies/recycling.yaml"]);
    assert_eq!(ok(&with_mcap), "", "--mcap writes the file, not stdout");
    let csv = dir.join("can.csv");
    std::fs::write(&csv, ok(&squeeze)).unwrap();
    let from_mcap: Value = serde_json::from_str(ok(&["estimate", mcap]).trim()).unwrap();
    // The recording carries the thickness and contact area; the CSV needs them given.
    let from_csv: Value = serde_json::from_str(
        ok(&[
            "estimate",
            "--device",
            "2f85",
            "--thickness-mm",
            "73",
            "--object-face-mm",
            "73x105",
            csv.to_str().unwrap(),
        ])
        .trim(),
    )
    .unwrap();
    assert_eq!(
        (
            from_mcap["object_id"].as_u64(),
            from_mcap["attempt"].as_u64()
        ),
        (Some(0), Some(0))
    );
    assert_eq!(from_mcap["device"], "2f85");
    assert_eq!(from_mcap["samples"], from_csv["samples"]);
    for key in ["k_pa", "eta_pa_s", "n"] {
        let (a, b) = (
            from_mcap["hunt_crossley"][key].as_f64().unwrap(),
            from_csv["hunt_crossley"][key].as_f64().unwrap(),
        );
        // The CSV rounds what it writes (0.1 um widths, 1 us times), which moves eta, a rate
        // coefficient, by about 1e-6; the recording keeps every bit.
        assert!(
            (a - b).abs() <= 1e-5 * a.abs().max(b.abs()),
            "{key}: {a} vs {b}"
        );
    }
    let replay = json(&["replay", "--json", mcap]);
    assert_eq!(replay["objects"], 1);
    assert_eq!(replay["outcomes"][0]["class"], "metal");
}

/// The README walk-through, steps 1-4: record a run, replay it, widen a box and see its dead
/// band in `policy eval`, move an edge and see the objects it moves in `replay`.
#[test]
fn walkthrough_record_a_run_edit_the_policy_evaluate_and_replay_the_edit() {
    let dir = scratch("walk-gen3");
    let rec = dir.join("seed1.mcap");
    let run = run_line(
        &dir,
        &[
            "--count",
            "40",
            "--seed",
            "1",
            "--record",
            rec.to_str().unwrap(),
        ],
    );
    let a = rec.to_str().unwrap();

    // The file as any MCAP reader sees it: every channel with a schema, named like the line's
    // services, a message per sample, decision, estimate, transition, log line.
    let counts = messages_per_topic(&rec);
    let topic = |suffix: &str| {
        counts
            .iter()
            .find(|(t, _)| t.ends_with(&format!("/gen3/{suffix}")))
            .map_or(0, |(_, n)| *n)
    };
    assert!(topic("gripper_samples") > 40 * 500, "{counts:?}");
    assert_eq!(topic("decisions"), 40, "{counts:?}");
    assert!(topic("estimates") >= 40, "{counts:?}");
    assert!(topic("states") >= 40 * 5, "{counts:?}");
    assert!(topic("log") > 0, "{counts:?}");
    assert!(
        counts.keys().all(|t| t.starts_with("/sortcell/t")),
        "{counts:?}"
    );

    // Every squeeze re-estimates to the recorded numbers; the recorded policy gives the
    // recorded classes; the summary has run --json's shape and numbers.
    let replay = json(&["replay", "--json", a]);
    assert_eq!(replay["objects"], 40);
    assert_eq!(
        replay["estimate_mismatches"].as_array().unwrap().len(),
        0,
        "{replay}"
    );
    assert_eq!(replay["changed"].as_array().unwrap().len(), 0, "{replay}");
    for key in [
        "objects",
        "correct",
        "accuracy",
        "per_class",
        "per_bin",
        "confusion",
    ] {
        assert_eq!(replay[key], run[key], "{key}");
    }
    for key in [
        "cycle_time_s_mean",
        "phase_s_mean",
        "objects_per_min",
        "outcomes",
    ] {
        assert!(replay.get(key).is_some(), "missing {key}");
    }
    let classes = |v: &Value| -> Vec<(Value, Value)> {
        v["outcomes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|o| (o["object_id"].clone(), o["class"].clone()))
            .collect()
    };
    assert!(
        classes(&run).iter().all(|(id, _)| id.is_u64()),
        "outcomes carry object_id: {run}"
    );
    assert_eq!(classes(&replay), classes(&run));

    // Widen paper's n towards the cartons' box of plastic: the dead band between them thins.
    let policy = std::fs::read_to_string(common::repo().join("policies/recycling.yaml")).unwrap();
    let widened = policy.replace(
        "hc_n: {min: 0.15, max: 0.58}",
        "hc_n: {min: 0.15, max: 0.60}",
    );
    assert_ne!(widened, policy);
    let widened_path = dir.join("widened.yaml");
    std::fs::write(&widened_path, widened).unwrap();
    let widened_path = widened_path.to_str().unwrap();
    ok(&["policy", "check", widened_path]);
    let band = |eval: &Value| {
        eval["boundaries"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["lower"] == "paper" && b["upper"] == "plastic" && b["feature"] == "hc_n")
            .map(|b| b["width_spreads"].as_f64().unwrap())
            .unwrap()
    };
    let plot = dir.join("k_eta.svg");
    let plot = plot.to_str().unwrap();
    let shipped = json(&[
        "policy",
        "eval",
        "--policy",
        "policies/recycling.yaml",
        "--json",
        "--plot",
        plot,
        a,
    ]);
    let eval = json(&[
        "policy",
        "eval",
        "--policy",
        widened_path,
        "--json",
        "--plot",
        plot,
        a,
    ]);
    assert!(
        band(&eval) < band(&shipped),
        "{} vs {}",
        band(&eval),
        band(&shipped)
    );
    assert_eq!(eval["objects"].as_array().unwrap().len(), 40);
    assert!(std::fs::read_to_string(plot).unwrap().starts_with("<svg"));
    let table = ok(&[
        "policy",
        "eval",
        "--policy",
        widened_path,
        "--plot",
        plot,
        a,
    ]);
    assert!(table.contains("worst margin per class"), "{table}");
    let replay = json(&["replay", "--json", "--policy", widened_path, a]);
    assert_eq!(replay["estimate_mismatches"].as_array().unwrap().len(), 0);

    // Move an edge: metal from 40000 Pa only. The aluminium cans (K about 35700) fall out.
    let moved = policy.replace(
        "hc_k_pa: {min: 27000, max: 1.0e5}",
        "hc_k_pa: {min: 40000, max: 1.0e5}",
    );
    assert_ne!(moved, policy);
    let moved_path = dir.join("moved.yaml");
    std::fs::write(&moved_path, moved).unwrap();
    let moved_path = moved_path.to_str().unwrap();
    let replay = json(&["replay", "--json", "--policy", moved_path, a]);
    let changed = replay["changed"].as_array().unwrap();
    assert!(!changed.is_empty(), "{replay}");
    for c in changed {
        assert_eq!(c["material"], "aluminium_can", "{c}");
        assert_eq!(
            (c["recorded_class"].as_str(), c["class"].as_str()),
            (Some("metal"), Some("unknown"))
        );
    }
    let table = ok(&["replay", "--policy", moved_path, a]);
    assert!(
        table.contains("change class against the recorded decisions"),
        "{table}"
    );
    assert!(table.starts_with("objects: 40"), "{table}");
    let eval = json(&[
        "policy", "eval", "--policy", moved_path, "--json", "--plot", plot, a,
    ]);
    assert!(
        eval["worst"]["metal"]["margin"].as_f64().unwrap() < 0.0,
        "{eval}"
    );
    assert!(
        eval["worst"]["paper"]["margin"].as_f64().unwrap() > 0.0,
        "{eval}"
    );
}

/// The README walk-through, step 5: fit a policy for the UR10 + FT300 from its own recording,
/// check it, and sort another seed's run with it.
#[test]
fn walkthrough_fit_a_policy_for_the_ur10_ft300_from_its_recording_and_sort_with_it() {
    let dir = scratch("walk-ft300");
    let config = ["--config", "config/cell_ur10_ft300.yaml"];
    let rec = dir.join("ft300-1.mcap");
    let mut args = config.to_vec();
    args.extend([
        "--count",
        "60",
        "--seed",
        "1",
        "--record",
        rec.to_str().unwrap(),
    ]);
    run_line(&dir.join("seed1"), &args);
    let fitted = dir.join("ft300-fitted.yaml");
    let fitted = fitted.to_str().unwrap();
    let out = ok(&["policy", "fit", rec.to_str().unwrap(), "-o", fitted]);
    assert!(
        out.contains("expected accuracy (5-fold cross-validation)"),
        "{out}"
    );
    assert!(out.contains("features hc_n, linear_modulus_pa"), "{out}");
    let checked = ok(&["policy", "check", fitted]);
    assert!(checked.contains("ok ("), "{checked}");
    let text = std::fs::read_to_string(fitted).unwrap();
    assert!(
        text.contains("# sortcell classification policy fitted"),
        "{text}"
    );
    let mut args = config.to_vec();
    args.extend(["--policy", fitted, "--count", "100", "--seed", "2"]);
    let sorted = run_line(&dir.join("seed2"), &args);
    assert_eq!(sorted["objects"], 100);
    assert!(sorted["accuracy"].as_f64().unwrap() >= 0.99, "{sorted}");
}

#[test]
fn a_recording_killed_mid_run_reads_up_to_its_last_object() {
    let dir = scratch("mcap-killed");
    let path = dir.join("killed.mcap");
    let mut child = sortcell()
        .args([
            "sim",
            "record",
            "--count",
            "100000",
            "-o",
            path.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait for a few objects (each well over 10 kB), then SIGKILL.
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(&path).map_or(0, |m| m.len()) < 200_000 {
        assert!(Instant::now() < deadline, "the recording does not grow");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let replay = json(&["replay", "--json", path.to_str().unwrap()]);
    let objects = replay["objects"].as_u64().unwrap();
    assert!(objects >= 3, "{replay}");
    assert_eq!(replay["estimate_mismatches"].as_array().unwrap().len(), 0);
    let stopped = replay["stopped"].as_array().unwrap();
    assert_eq!(stopped.len(), 1, "the file has no footer: {replay}");
    // The ids are the first ones, in order.
    let ids: Vec<u64> = replay["outcomes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["object_id"].as_u64().unwrap())
        .collect();
    assert_eq!(ids, (0..objects).collect::<Vec<_>>());
    // estimate reads the same squeezes, then reports the damage.
    let out = run(&["estimate", path.to_str().unwrap()]);
    let lines: Vec<Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines.len() as u64 > objects);
    assert!(lines.last().unwrap().get("error").is_some());
    assert!(!out.status.success());
}

/// Messages per channel topic of a recording, read as any MCAP tool reads it: linearly, with
/// the `mcap` crate (every channel has a schema).
fn messages_per_topic(path: &Path) -> std::collections::BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let schema = message.channel.schema.as_ref().expect("a schema");
        assert!(!schema.data.is_empty(), "{}", message.channel.topic);
        *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

fn journal_classes(path: &Path) -> Vec<(u64, Value)> {
    common::journal_records(path)
        .into_iter()
        .map(|v| (v["object_id"].as_u64().unwrap(), v["class"].clone()))
        .collect()
}

#[test]
fn a_run_killed_mid_run_leaves_a_recording_readable_up_to_its_last_decision() {
    use std::os::unix::process::CommandExt;
    let dir = scratch("run-killed");
    let cell = cell_name("kill");
    let journal = dir.join("journal.jsonl");
    let recording = dir.join("killed.mcap");
    let mut child = sortcell()
        .process_group(0)
        .args(["run", "--count", "2000", "--cell", &cell])
        .args(["--out", dir.to_str().unwrap()])
        .args(["--journal", journal.to_str().unwrap()])
        .args(["--record", recording.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(dir.join("stderr.log")).unwrap())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(90);
    while std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count()) < 6 {
        assert!(Instant::now() < deadline, "the run does not record");
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(10));
    }
    // SIGKILL to the whole group: supervisor and nodes, no clean-up of any kind.
    let group = format!("-{}", child.id());
    let status = std::process::Command::new("kill")
        .args(["-KILL", "--", &group])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait().unwrap();
    let journal = journal_classes(&journal);
    let replay = json(&["replay", "--json", recording.to_str().unwrap()]);
    let replayed: Vec<(u64, Value)> = replay["outcomes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| (o["object_id"].as_u64().unwrap(), o["class"].clone()))
        .collect();
    // The decision is written right after the journal's record: at most the last one is
    // missing.
    assert!(
        replayed.len() + 1 >= journal.len(),
        "{} vs {}",
        replayed.len(),
        journal.len()
    );
    assert_eq!(replayed[..], journal[..replayed.len()]);
    assert_eq!(
        replay["estimate_mismatches"].as_array().unwrap().len(),
        0,
        "{replay}"
    );
    assert_eq!(
        replay["stopped"].as_array().unwrap().len(),
        1,
        "no footer: {replay}"
    );
    // Any MCAP reader reading linearly gets every decision too, before the cut.
    let bytes = std::fs::read(&recording).unwrap();
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .unwrap();
    let decisions = stream
        .map_while(Result::ok)
        .filter(|m| m.channel.topic.ends_with("/decisions"))
        .count();
    assert!(
        decisions >= replayed.len(),
        "{decisions} vs {}",
        replayed.len()
    );
}

#[test]
fn run_live_serves_the_line_over_the_foxglove_websocket_protocol() {
    use std::os::unix::process::CommandExt;
    use tungstenite::client::IntoClientRequest;
    use tungstenite::stream::MaybeTlsStream;
    use tungstenite::Message;

    let dir = scratch("run-live");
    let cell = cell_name("live");
    let log = dir.join("stderr.log");
    let mut child = sortcell()
        .process_group(0)
        .args([
            "run",
            "--live",
            "127.0.0.1:0",
            "--no-record",
            "--count",
            "2000",
        ])
        .args(["--cell", &cell, "--out", dir.to_str().unwrap()])
        .args(["--journal", dir.join("journal.jsonl").to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let kill = |child: &mut std::process::Child| {
        let group = format!("-{}", child.id());
        let _ = std::process::Command::new("kill")
            .args(["-KILL", "--", &group])
            .status();
        let _ = child.wait();
    };
    let addr = loop {
        let text = std::fs::read_to_string(&log).unwrap();
        if let Some(rest) = text.split("live view on ws://").nth(1) {
            break rest.split_whitespace().next().unwrap().to_string();
        }
        if Instant::now() > deadline || child.try_wait().unwrap().is_some() {
            kill(&mut child);
            panic!("no live view announced: {text}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let addr: std::net::SocketAddr = addr.parse().unwrap();
    assert!(addr.ip().is_loopback());
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let stream = std::net::TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let (mut socket, _) = tungstenite::client(request, MaybeTlsStream::Plain(stream)).unwrap();
    let next = |socket: &mut tungstenite::WebSocket<_>| loop {
        match socket.read() {
            Ok(m) => return Some(m),
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                if Instant::now() > deadline {
                    return None;
                }
            }
            Err(e) => panic!("websocket: {e}"),
        }
    };
    // The advertised channels, then the decisions of the line as they are made.
    let mut decisions = None;
    while decisions.is_none() {
        let Some(message) = next(&mut socket) else {
            break;
        };
        let Message::Text(text) = message else {
            continue;
        };
        let v: Value = serde_json::from_str(&text).unwrap();
        if v["op"] == "advertise" {
            decisions = v["channels"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["topic"] == format!("/sortcell/{cell}/gen3/decisions"))
                .map(|c| c["id"].as_u64().unwrap());
        }
    }
    let Some(channel) = decisions else {
        kill(&mut child);
        panic!("no decisions channel advertised");
    };
    let subscribe = serde_json::json!({"op": "subscribe",
        "subscriptions": [{"id": 1, "channelId": channel}]});
    socket
        .send(Message::Text(subscribe.to_string().into()))
        .unwrap();
    let mut decision = None;
    while decision.is_none() {
        match next(&mut socket) {
            Some(Message::Binary(b)) if b[0] == 0x01 => {
                decision = Some(serde_json::from_slice::<Value>(&b[13..]).unwrap());
            }
            Some(_) => {}
            None => break,
        }
    }
    kill(&mut child);
    let decision = decision.expect("a decision within the deadline");
    assert!(decision["object_id"].is_u64(), "{decision}");
    assert!(
        decision["policy_sha256"].as_str().unwrap().len() == 64,
        "{decision}"
    );
}

/// The fast cell decides early across its processes: every provisional estimate the orchestrator
/// answered is on the recording's `provisional_estimates` channel with its verdict, and each
/// object the journal says was decided early has the provisional estimate that released its
/// squeeze there (same attempt, samples and class) and the decision record carries it too.
#[test]
fn a_fast_run_records_its_provisional_estimates_and_the_verdicts_that_released_the_squeezes() {
    let dir = scratch("fast-provisional");
    let rec = dir.join("fast.mcap");
    run_line(
        &dir,
        &[
            "--config",
            "config/cell_fast.yaml",
            "--count",
            "12",
            "--seed",
            "5",
            "--record",
            rec.to_str().unwrap(),
        ],
    );
    let bytes = std::fs::read(&rec).unwrap();
    let mut provisional = Vec::new();
    let mut decisions = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let value = || serde_json::from_slice::<Value>(&message.data).unwrap();
        if message.channel.topic.ends_with("/provisional_estimates") {
            provisional.push(value());
        } else if message.channel.topic.ends_with("/decisions") {
            decisions.push(value());
        }
    }
    let journal = common::journal_records(&dir.join("journal.jsonl"));
    assert_eq!(decisions.len(), 12);
    let early: Vec<&Value> = journal.iter().filter(|r| !r["early"].is_null()).collect();
    assert!(early.len() >= 6, "{} of 12 decided early", early.len());
    for r in early {
        let e = &r["early"];
        let releasing: Vec<&Value> = provisional
            .iter()
            .filter(|p| p["object_id"] == r["object_id"] && !p["certain_class"].is_null())
            .collect();
        assert_eq!(releasing.len(), 1, "one release per decided squeeze: {r}");
        let p = releasing[0];
        assert_eq!(
            (&p["attempt"], &p["samples"], &p["certain_class"]),
            (&e["attempt"], &e["samples"], &e["class"]),
            "{p}"
        );
        // Its interval is what the policy was certain of: K and eta with their errors.
        assert!(p["hc_k_se_pa"].as_f64().unwrap() > 0.0, "{p}");
        assert!(p["hc_eta_se_pa_s"].as_f64().unwrap() > 0.0, "{p}");
        let decision = decisions
            .iter()
            .find(|d| d["object_id"] == r["object_id"])
            .unwrap();
        assert_eq!(&decision["early"], e);
    }
    // Estimates that could not decide come before a release, answered "squeeze on".
    assert!(
        provisional
            .iter()
            .filter(|p| p["certain_class"].is_null())
            .count()
            > 12,
        "{} provisional estimates",
        provisional.len()
    );
}

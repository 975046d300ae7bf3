//! Replay of a recording: reading (decompress, JSON), re-estimating every squeeze on the line's
//! estimator path and classifying, for a 1,000-object Gen3 + 2F-85 recording made by the
//! simulator (written once to target/bench-replay/). Divide by 1,000 for the time per object;
//! `cargo bench -p sortcell --bench replay`. BENCHMARKS.md has the numbers and the 10,000-object
//! `sortcell replay` wall time.
// A benchmark, like a test, stops at the first failure of its set-up.
#![allow(clippy::expect_used)]

use std::path::PathBuf;
use std::sync::OnceLock;

use robots::device::Device;
use robots::sim::material::MaterialLibrary;
use skills::policy::Policy;
use sortcell::config::SqueezeParams;
use sortcell::record::simulate::{record_waste_run, DecidingPolicy, WasteRun};
use sortcell::record::{PolicyRecord, ReadMode, Recorder, RecorderOptions, RecordingReader};

const OBJECTS: u64 = 1000;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(path)
}

fn policy() -> (Policy, PolicyRecord) {
    let text = std::fs::read_to_string(repo("policies/recycling.yaml")).expect("policy");
    (
        Policy::from_yaml_str(&text).expect("valid policy"),
        PolicyRecord::new("policies/recycling.yaml", &text, 0.0),
    )
}

/// The recording, made once.
fn recording() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = repo("target/bench-replay");
        std::fs::create_dir_all(&dir).expect("bench dir");
        let path = dir.join(format!("gen3-{OBJECTS}.mcap"));
        if !path.exists() {
            let text = std::fs::read_to_string(repo("config/materials.yaml")).expect("materials");
            let library = MaterialLibrary::from_yaml_str(&text).expect("materials parse");
            let (policy, record) = policy();
            let mut opts = RecorderOptions::new("sortcell", "bench", "gen3");
            opts.sync_each_object = false;
            let tmp = path.with_extension("tmp");
            let mut recorder = Recorder::create(&tmp, &opts).expect("create");
            let run = WasteRun {
                library: &library,
                device: Device::Robotiq2F85,
                squeeze: SqueezeParams {
                    speed_mm_s: 1.6,
                    target_strain: 0.8,
                    force_limit_n: 50.0,
                    profile: robots::device::SqueezeProfile::CONSTANT,
                    lift_while_squeezing: false,
                    early_decision: false,
                    budget_s: None,
                },
                count: OBJECTS,
                seed: 1,
                policy: Some(DecidingPolicy {
                    policy: &policy,
                    record: &record,
                }),
            };
            record_waste_run(&mut recorder, &run).expect("record");
            recorder.finish().expect("finish");
            std::fs::rename(&tmp, &path).expect("rename");
        }
        path
    })
}

fn main() {
    recording();
    divan::main();
}

/// Read every object (decompression and JSON), no estimate.
#[divan::bench(sample_count = 5)]
fn read_1000_objects() -> usize {
    RecordingReader::open(recording(), ReadMode::Strict)
        .expect("open")
        .map(|o| o.expect("object").squeezes.len())
        .sum()
}

/// The whole replay (`sortcell replay --policy`): read, re-estimate, compare, classify.
#[divan::bench(sample_count = 5)]
fn replay_1000_objects() -> usize {
    let replay = sortcell::cmd::replay::replay_files(&[recording().clone()], Some(policy().0))
        .expect("replay");
    assert!(replay.mismatches.is_empty());
    replay.objects.len()
}

//! Write, read back, kill and recover, replay.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use robots::device::Device;
use robots::sim::material::MaterialLibrary;
use skills::policy::Policy;

use super::simulate::{record_waste_run, DecidingPolicy, WasteRun};
use super::*;
use crate::config::SqueezeParams;

pub(crate) fn repo_file(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

pub(crate) fn library() -> MaterialLibrary {
    let text = std::fs::read_to_string(repo_file("config/materials.yaml")).unwrap();
    MaterialLibrary::from_yaml_str(&text).unwrap()
}

pub(crate) fn scratch(name: &str) -> PathBuf {
    let dir = repo_file("target/test-scratch");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{name}-{}.mcap", std::process::id()))
}

pub(crate) const GEN3_SQUEEZE: SqueezeParams = SqueezeParams {
    speed_mm_s: 1.6,
    target_strain: 0.8,
    force_limit_n: 50.0,
    profile: robots::device::SqueezeProfile::CONSTANT,
    lift_while_squeezing: false,
    early_decision: false,
    budget_s: None,
};

/// The shipped default policy and its record.
pub(crate) fn recycling() -> (Policy, PolicyRecord) {
    let text = std::fs::read_to_string(repo_file("policies/recycling.yaml")).unwrap();
    (
        Policy::from_yaml_str(&text).unwrap(),
        PolicyRecord::new("policies/recycling.yaml", &text, 0.0),
    )
}

/// Records `count` simulated Gen3 + 2F-85 objects into `path` (finished unless `abandon`).
fn write_run(
    path: &Path,
    count: u64,
    seed: u64,
) -> (Vec<crate::orchestrator::Outcome>, RecordingStats) {
    let lib = library();
    let (policy, record) = recycling();
    let mut opts = RecorderOptions::new("sortcell", "t", "gen3");
    // What a killed writer leaves is tested without syncs (they guard against power loss).
    opts.sync_each_object = false;
    let mut recorder = Recorder::create(path, &opts).unwrap();
    let run = WasteRun {
        library: &lib,
        device: Device::Robotiq2F85,
        squeeze: GEN3_SQUEEZE,
        count,
        seed,
        policy: Some(DecidingPolicy {
            policy: &policy,
            record: &record,
        }),
    };
    let outcomes = record_waste_run(&mut recorder, &run).unwrap();
    (outcomes, recorder.finish().unwrap())
}

fn read_all(
    path: &Path,
    mode: ReadMode,
) -> (
    Result<Vec<RecordedObject>, RecordError>,
    Option<String>,
    usize,
) {
    let mut reader = RecordingReader::open(path, mode).unwrap();
    let objects: Result<Vec<_>, _> = reader.by_ref().collect();
    (
        objects,
        reader.stopped().map(str::to_owned),
        reader.unfinished(),
    )
}

#[test]
fn a_recording_reads_back_exactly_and_replays_to_the_same_numbers() {
    let path = scratch("roundtrip");
    let (outcomes, stats) = write_run(&path, 6, 11);
    assert_eq!(stats.objects, 6);
    // Every object ended its chunk.
    assert!(stats.chunks >= 6, "{stats:?}");
    let (objects, stopped, _) = read_all(&path, ReadMode::Strict);
    let objects = objects.unwrap();
    assert!(stopped.is_none());
    assert_eq!(objects.len(), 6);
    let (policy, record) = recycling();
    for (object, outcome) in objects.iter().zip(&outcomes) {
        let decision = object.decision.as_ref().unwrap();
        assert_eq!(decision.object_id, outcome.object_id);
        assert_eq!(decision.class, outcome.class);
        assert_eq!(decision.policy_sha256, record.sha256);
        assert_eq!(object.squeezes.len(), 1);
        let squeeze = &object.squeezes[0];
        assert!(squeeze.samples.len() > 500, "{}", squeeze.samples.len());
        assert_eq!(squeeze.begin.device, Device::Robotiq2F85);
        let replayed = replay::replay_object(object, &policy);
        assert!(replayed.mismatches.is_empty(), "{:?}", replayed.mismatches);
        // Bit for bit on this build.
        let recorded = squeeze.estimate.as_ref().unwrap();
        assert_eq!(
            recorded.difference(replayed.estimate.as_ref().unwrap(), 0.0),
            None
        );
        assert!(!replayed.changed());
        assert_eq!(replayed.outcome.class, outcome.class);
    }
    let reader = {
        let mut r = RecordingReader::open(&path, ReadMode::Strict).unwrap();
        r.by_ref().for_each(drop);
        r
    };
    assert_eq!(reader.policies().len(), 1, "the policy is recorded once");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn an_abandoned_recording_reads_up_to_the_last_decided_object() {
    let path = scratch("abandoned");
    let lib = library();
    let (policy, record) = recycling();
    let mut recorder =
        Recorder::create(&path, &RecorderOptions::new("sortcell", "t", "gen3")).unwrap();
    let run = WasteRun {
        library: &lib,
        device: Device::Robotiq2F85,
        squeeze: GEN3_SQUEEZE,
        count: 4,
        seed: 5,
        policy: Some(DecidingPolicy {
            policy: &policy,
            record: &record,
        }),
    };
    record_waste_run(&mut recorder, &run).unwrap();
    // A fifth object is half-way through its squeeze when the process dies.
    let begin = SqueezeBegin {
        object_id: 4,
        attempt: 0,
        device: Device::Robotiq2F85,
        clock_s: 500.0,
        start_time_s: 0.0,
        start_width_mm: 80.0,
        thickness_mm: Some(73.0),
        contact_area_mm2: None,
        speed_mm_s: Some(1.6),
        target_strain: None,
        force_limit_n: None,
    };
    recorder.write(Record::SqueezeBegin(&begin)).unwrap();
    for i in 0..300 {
        let s = RecordedSample {
            object_id: 4,
            attempt: 0,
            time_s: f64::from(i) * 0.01,
            width_mm: 80.0 - f64::from(i) * 0.016,
            effort: 0.01,
            force_n: 1.0,
        };
        recorder.write(Record::Sample(&s)).unwrap();
    }
    recorder.abandon();

    let (strict, _, _) = read_all(&path, ReadMode::Strict);
    assert!(strict.is_err(), "a file without its footer is damaged");
    let (objects, stopped, unfinished) = read_all(&path, ReadMode::Recover);
    let objects = objects.unwrap();
    assert_eq!(objects.len(), 4);
    assert!(objects.iter().all(|o| o.decision.is_some()));
    assert!(stopped.is_some());
    assert!(unfinished <= 1);
    // The independent in-memory reader of the mcap crate agrees on the decided objects.
    let bytes = std::fs::read(&path).unwrap();
    let decisions = mcap::MessageStream::new(&bytes)
        .unwrap()
        .take_while(Result::is_ok)
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic.ends_with("/decisions"))
        .count();
    assert_eq!(decisions, 4);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_file_cut_anywhere_reads_a_prefix_of_its_objects() {
    let path = scratch("cut");
    write_run(&path, 4, 2);
    let bytes = std::fs::read(&path).unwrap();
    let (full, _, _) = read_all(&path, ReadMode::Strict);
    let full = full.unwrap();
    assert_eq!(full.len(), 4);
    let cut_path = scratch("cut-copy");
    let mut last = 0;
    let steps = 97;
    for step in 0..=steps {
        let len = bytes.len() * step / steps;
        std::fs::write(&cut_path, &bytes[..len]).unwrap();
        let (objects, stopped, _) = read_all(&cut_path, ReadMode::Recover);
        let objects = objects.unwrap();
        assert!(
            objects.len() >= last,
            "cut at {len}: fewer objects than a shorter cut"
        );
        assert_eq!(objects[..], full[..objects.len()], "cut at {len}");
        assert_eq!(stopped.is_none(), len == bytes.len(), "cut at {len}");
        last = objects.len();
    }
    assert_eq!(last, 4);
    std::fs::remove_file(&cut_path).unwrap();
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_file_that_is_not_a_recording_is_refused_even_when_recovering() {
    let path = scratch("not-mcap");
    std::fs::write(&path, "time_s,width_mm,current_a\n0.0,70.0,0.1\n").unwrap();
    let (objects, _, _) = read_all(&path, ReadMode::Recover);
    let error = objects.unwrap_err().to_string();
    assert!(error.contains("not an MCAP recording"), "{error}");
    assert!(error.contains(&path.display().to_string()), "{error}");
    // An empty file is a run killed before its first object: no object, no error.
    std::fs::write(&path, "").unwrap();
    let (objects, stopped, _) = read_all(&path, ReadMode::Recover);
    assert_eq!(objects.unwrap().len(), 0);
    assert!(stopped.is_some());
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_corrupted_chunk_is_not_read() {
    let path = scratch("corrupt");
    write_run(&path, 3, 4);
    let mut bytes = std::fs::read(&path).unwrap();
    // Flip a byte in the middle of the last object's chunk (the summary says where it is).
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let last = summary.chunk_indexes.last().unwrap();
    let middle = (last.chunk_start_offset + last.chunk_length / 2) as usize;
    bytes[middle] ^= 0x5a;
    std::fs::write(&path, &bytes).unwrap();
    let (strict, _, _) = read_all(&path, ReadMode::Strict);
    assert!(strict.is_err());
    let (objects, stopped, _) = read_all(&path, ReadMode::Recover);
    assert_eq!(objects.unwrap().len(), 2, "the objects before the damage");
    assert!(stopped.is_some());
    std::fs::remove_file(&path).unwrap();
}

/// The bar: a policy fitted on one seed's recording sorts another seed's objects at
/// 99 % or better on the Gen3 + 2F-85 (simulated, estimated and recorded as the line does).
#[test]
fn a_policy_fitted_on_one_seed_sorts_another_seed_at_99_percent() {
    // At most one miss in 150 (the waste set's seven materials, about 20 objects each).
    const COUNT: u64 = 150;
    use crate::tuning::fit::{cross_validate, fit};
    let train_path = scratch("fit-seed1");
    write_run(&train_path, COUNT, 1);
    let (objects, warnings) =
        crate::tuning::load_labelled(std::slice::from_ref(&train_path), None).unwrap();
    assert!(warnings.is_empty());
    assert_eq!(objects.len() as u64, COUNT);
    let bins = std::collections::BTreeMap::new();
    let fitted = fit(&objects, &bins, "reject").unwrap();
    let policy = fitted.policy().unwrap();
    let (correct, total, _) = cross_validate(&objects, &bins, "reject").unwrap();
    assert!(
        correct as f64 >= 0.99 * total as f64,
        "cross-validation {correct}/{total}"
    );

    let test_path = scratch("fit-seed2");
    let (outcomes, _) = write_run(&test_path, COUNT, 2);
    let mut reader = RecordingReader::open(&test_path, ReadMode::Strict).unwrap();
    let mut right = 0;
    for (object, outcome) in reader.by_ref().zip(&outcomes) {
        let replayed = replay::replay_object(&object.unwrap(), &policy);
        right += usize::from(replayed.outcome.class == outcome.expected);
    }
    assert!(
        right as f64 >= 0.99 * COUNT as f64,
        "{right}/{COUNT} on seed 2 with\n{}",
        fitted.to_yaml("")
    );
    std::fs::remove_file(&train_path).unwrap();
    std::fs::remove_file(&test_path).unwrap();
}

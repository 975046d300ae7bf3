//! `sortcell run`: the mock recycling line on the simulated world.
//!
//! Starts the driver and estimator nodes, runs the orchestrator here, and ends with the summary
//! (table, or `--json`) and the plots in the output folder. A run continues the journal it is
//! given: objects already recorded there are not sorted again (`--fresh` sets the old journal
//! aside first, renamed with a timestamp, so nothing is lost).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Args as ClapArgs;
use robots::sim::material::MaterialLibrary;
use robots::sim::stream::{ObjectStream, MAX_OBJECTS};
use serde::Deserialize;
use skills::policy::Policy;

use crate::config::CellConfig;
use crate::exit::Code;
use crate::fault::{CommandLink, Fault, FaultPlan, FaultyLink};
use crate::ipc::{open_node, IpcConfig, NodeKind, Receiver, Sender};
use crate::ipc::{SkillCommand, SqueezeVerdict};
use crate::line::arm_service_name;
use crate::line::cell::{run_loop, Inputs, IpcCell, ObjectTruth, PolicyParser};
use crate::line::objects::{parse_object_list, resolve, ObjectEntry};
use crate::line::owner::CellSession;
use crate::line::summary::Summary;
use crate::line::supervisor::Supervisor;
use crate::orchestrator::journal::read_outcomes;
use crate::orchestrator::settled;
use crate::orchestrator::{Journal, MachineConfig, Orchestrator, PhaseTimeouts, PolicyWatcher};
use crate::plot;
use crate::record::line::RecordingEnd;
use crate::record::{LineRecorder, LiveServer, Recorder, RecorderOptions};
use crate::scenario::Scenario;

#[derive(Debug, Clone, ClapArgs)]
pub struct Args {
    /// Cell config.
    #[arg(long, default_value = "config/cell.yaml")]
    pub config: String,
    /// Policy (default: the config's).
    #[arg(long)]
    pub policy: Option<String>,
    /// Object list YAML (default: the waste-sorting set in random order).
    #[arg(long)]
    pub objects: Option<String>,
    /// Objects in the default stream (1 to 1,000,000: `robots::sim::stream::MAX_OBJECTS`).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=MAX_OBJECTS))]
    pub count: u64,
    /// Seed of the object stream and of the simulated devices' noise (same seed, same run).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Cell name (default: the config's); runs with different names never share services.
    #[arg(long)]
    pub cell: Option<String>,
    /// Journal file (default: the config's).
    #[arg(long)]
    pub journal: Option<String>,
    /// Output folder for the summary and plots (default: the config's).
    #[arg(long)]
    pub out: Option<String>,
    /// Set an existing journal aside (renamed) and start a new one.
    #[arg(long)]
    pub fresh: bool,
    /// Pace simulated time to the wall clock.
    #[arg(long)]
    pub real_time: bool,
    /// Simulated material library.
    #[arg(long, default_value = "config/materials.yaml")]
    pub materials: String,
    /// Record the run to this MCAP file (default: `run-<unix time>.mcap` in the output folder).
    #[arg(long, value_name = "FILE", conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Do not record the run.
    #[arg(long)]
    pub no_record: bool,
    /// Serve the recording's channels live over the Foxglove WebSocket protocol while the line
    /// runs (default address 127.0.0.1:8765, loopback).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::record::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// Run a scenario file instead (its arm, gripper, objects, faults and expectations); exit 0
    /// when it passes, 1 when it fails, 2 when the file is invalid.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Connect to every device of a wire config, read and print its state, move nothing; exit
    /// 0, or 1 naming each device that failed.
    #[arg(long)]
    pub dry_run: bool,
    /// `objects` is a scenario file (already validated), not an object list: its other keys
    /// are the scenario's.
    #[arg(skip)]
    pub objects_from_scenario: bool,
}

/// Only the `objects:` of a scenario file (validated by `Scenario::load`, keys and all).
#[derive(Deserialize)]
struct ScenarioObjects {
    objects: Vec<ObjectEntry>,
}

/// The objects the conveyor delivers: from `objects_file` (an object list, or with
/// `from_scenario` a scenario's `objects:`), else `count` of the waste-sorting set in random
/// order (deterministic for `seed`). `classes` checks the expected classes. Generated lazily:
/// the stream holds one entry per list entry, whatever the repeats and the count.
pub fn load_objects(
    materials: &str,
    objects_file: Option<&str>,
    from_scenario: bool,
    count: u64,
    seed: u64,
    classes: Option<&[String]>,
) -> anyhow::Result<ObjectStream> {
    let text = crate::files::load(materials)?;
    let library =
        MaterialLibrary::from_yaml_str(&text).map_err(|e| anyhow::anyhow!("{materials}: {e}"))?;
    match objects_file {
        Some(file) => {
            let text = crate::files::load(file)?;
            let entries = if from_scenario {
                serde_saphyr::from_str::<ScenarioObjects>(&text)
                    .map_err(|e| crate::config::yaml_error(file, &e))?
                    .objects
            } else {
                parse_object_list(&text, file)?.objects
            };
            Ok(resolve(&entries, &library, classes).map_err(|e| e.in_file(file))?)
        }
        None => Ok(ObjectStream::waste_sorting(&library, count, seed)?),
    }
}

/// A run's identity: stamped on every message of its processes, so that messages of another
/// run on the same cell are dropped. Never 0 (0 is "any run" for observers).
fn new_run_id() -> u32 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos() ^ (d.as_secs() as u32));
    let id = nanos ^ std::process::id().rotate_left(16);
    id.max(1)
}

fn set_aside(journal: &Path) -> anyhow::Result<()> {
    if let Some(aside) = crate::files::set_aside(journal)
        .with_context(|| format!("setting {} aside", journal.display()))?
    {
        tracing::warn!(kept_as = %aside.display(), "--fresh: the previous journal set aside");
    }
    Ok(())
}

/// Everything a run needs, resolved from the command line (and, for scenarios, the file).
#[derive(Debug)]
pub struct RunPlan {
    pub args: Args,
    pub faults: FaultPlan,
    /// Policy file to use (a scenario runs on a working copy, so that edits stay in its folder).
    pub policy_path: String,
    pub config: CellConfig,
    pub config_path: String,
}

impl RunPlan {
    pub fn from_args(args: &Args) -> anyhow::Result<RunPlan> {
        let text = crate::files::load(&args.config)?;
        if crate::files::uses_built_in(&args.config) {
            tracing::info!(config = %args.config, "no such file here: using the built-in one");
        }
        let config = CellConfig::from_yaml_str(&text, &args.config)?;
        let policy_path = args.policy.clone().unwrap_or_else(|| config.policy.clone());
        Ok(RunPlan {
            args: args.clone(),
            faults: FaultPlan::new(),
            policy_path,
            config,
            config_path: args.config.clone(),
        })
    }
}

/// The result of a run: the summary and the settled outcomes of the run's object stream.
#[derive(Debug)]
pub struct RunReport {
    pub summary: Summary,
    pub outcomes: Vec<crate::orchestrator::Outcome>,
    pub out_dir: PathBuf,
    pub completion: Completion,
    /// The run's recording, and how it ended.
    pub recording: Option<RecordingEnd>,
}

/// `run-<unix seconds>.mcap` in `out_dir`, with `-2`, `-3`, ... when taken (two runs in one
/// second, e.g. a scenario's restarted leg).
fn default_recording_path(out_dir: &Path, unix_s: u64) -> PathBuf {
    let mut path = out_dir.join(format!("run-{unix_s}.mcap"));
    let mut n = 2;
    while path.exists() {
        path = out_dir.join(format!("run-{unix_s}-{n}.mcap"));
        n += 1;
    }
    path
}

/// The recording of a run as its arguments ask for: the file (unless `--no-record`) and the
/// live view (`--live`); `None` when neither.
fn start_recording(
    plan: &RunPlan,
    ipc: &IpcConfig,
    out_dir: &Path,
    run_id: u32,
) -> anyhow::Result<Option<LineRecorder>> {
    let args = &plan.args;
    if args.no_record && args.live.is_none() {
        return Ok(None);
    }
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let mut opts = RecorderOptions::new(&ipc.prefix, &ipc.cell, &ipc.arm);
    opts.origin_unix_s = now.as_secs_f64();
    opts.metadata = [
        ("config", plan.config_path.clone()),
        ("policy", plan.policy_path.clone()),
        ("objects", args.objects.clone().unwrap_or_default()),
        ("count", args.count.to_string()),
        ("seed", args.seed.to_string()),
        ("run_id", run_id.to_string()),
        ("sortcell", env!("CARGO_PKG_VERSION").to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let file = if args.no_record {
        None
    } else {
        let path = args
            .record
            .clone()
            .unwrap_or_else(|| default_recording_path(out_dir, now.as_secs()));
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
        let recorder = Recorder::create(&path, &opts)
            .with_context(|| format!("creating the recording {}", path.display()))?;
        Some(recorder)
    };
    let live = match &args.live {
        Some(addr) => {
            let server = LiveServer::start(addr, &opts.topic_prefix, opts.origin_unix_s)?;
            eprintln!(
                "live view on ws://{} (Foxglove: open connection)",
                server.addr()
            );
            Some(server)
        }
        None => None,
    };
    Ok(Some(LineRecorder::new(
        file,
        live,
        plan.config.squeeze,
        plan.faults.clone(),
    )))
}

/// Whether every object of the stream has its outcome in the journal, and why not.
#[derive(Debug, Clone, PartialEq)]
pub struct Completion {
    /// Objects in the run's stream (ids `0..stream_len`).
    pub stream_len: u64,
    /// Ids of the stream with no settled outcome in the journal.
    pub missing: Vec<u64>,
    /// Journal records of ids outside the stream (reported, not counted, not trusted).
    pub foreign_ids: Vec<u64>,
    /// Ctrl-C was pressed.
    pub interrupted: bool,
    /// Why objects are missing.
    pub why: Option<String>,
}

impl Completion {
    /// The run's exit code ([`crate::exit`]): success when every object has its outcome,
    /// interrupted after Ctrl-C before the end of the stream, failed otherwise.
    pub fn exit_code(&self) -> Code {
        if self.missing.is_empty() {
            Code::Success
        } else if self.interrupted {
            Code::Interrupted
        } else {
            Code::Failed
        }
    }

    /// The keys `complete`, `missing`, `missing_ids` (the first 100), `foreign_ids` and `why`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "complete": self.missing.is_empty(),
            "missing": self.missing.len(),
            "missing_ids": self.missing.iter().take(100).collect::<Vec<_>>(),
            "foreign_ids": self.foreign_ids.iter().take(100).collect::<Vec<_>>(),
            "why": self.why,
        })
    }

    /// One line for people, `None` when there is nothing to say.
    pub fn message(&self) -> Option<String> {
        let mut lines = Vec::new();
        if !self.missing.is_empty() {
            lines.push(format!(
                "INCOMPLETE: {} of {} objects have no outcome (first ids {:?}){}",
                self.missing.len(),
                self.stream_len,
                self.missing.iter().take(10).collect::<Vec<_>>(),
                self.why
                    .as_ref()
                    .map(|w| format!(": {w}"))
                    .unwrap_or_default()
            ));
        }
        if !self.foreign_ids.is_empty() {
            lines.push(format!(
                "the journal holds {} records of ids outside this run's stream of {} (first ids \
                 {:?}): not counted",
                self.foreign_ids.len(),
                self.stream_len,
                self.foreign_ids.iter().take(10).collect::<Vec<_>>()
            ));
        }
        (!lines.is_empty()).then(|| lines.join("\n"))
    }
}

/// The process's Ctrl-C (SIGINT, SIGTERM) count, its handler installed on first use: a process
/// has one handler, so every run of it (`bench throughput` runs several) counts on this one.
fn ctrl_c_count() -> Arc<AtomicU32> {
    static COUNT: std::sync::OnceLock<Arc<AtomicU32>> = std::sync::OnceLock::new();
    COUNT
        .get_or_init(|| {
            let count = Arc::new(AtomicU32::new(0));
            let handler = count.clone();
            if let Err(e) = ctrlc::set_handler(move || {
                crate::progress::interrupted(handler.fetch_add(1, Ordering::SeqCst) + 1);
            }) {
                tracing::warn!(error = %e, "no Ctrl-C handler: Ctrl-C ends the run at once");
            }
            count
        })
        .clone()
}

/// Runs the line to the end of the object stream (or Ctrl-C).
pub fn execute(plan: &RunPlan) -> anyhow::Result<RunReport> {
    let started = Instant::now();
    // First of all, so that a Ctrl-C at any point takes the documented path.
    let interrupts = ctrl_c_count();
    interrupts.store(0, Ordering::SeqCst);
    let args = &plan.args;
    let config = &plan.config;
    let cell_name = args.cell.clone().unwrap_or_else(|| config.cell.clone());
    let run_id = new_run_id();
    let ipc = IpcConfig::with_prefix(
        &config.service_prefix,
        &cell_name,
        arm_service_name(config.arm),
    )?
    .for_run(run_id);
    // Before the journal or any service is touched; dropped last (after every port).
    let _session = CellSession::open(&ipc, run_id)?;
    let (default_out, default_journal) = config.outputs(&cell_name);
    let out_dir = PathBuf::from(args.out.clone().unwrap_or(default_out));
    std::fs::create_dir_all(&out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let journal_path = PathBuf::from(args.journal.clone().unwrap_or(default_journal));
    if let Some(parent) = journal_path.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    if args.fresh {
        set_aside(&journal_path)?;
    }
    let watcher = PolicyWatcher::open(&plan.policy_path, Policy::from_yaml_str as PolicyParser)?;
    let classes: Vec<String> = watcher
        .policy()
        .class_ids()
        .map(str::to_string)
        .chain(["unknown".to_string()])
        .collect();
    for warning in config.policy_warnings(watcher.policy()) {
        tracing::warn!(policy = %plan.policy_path, "{warning}");
    }
    for bin in watcher.policy().bins() {
        if !config.base_from_bins.contains_key(bin) {
            return Err(crate::exit::bad_input(anyhow::anyhow!(
                "{}: the policy's bin '{bin}' has no pose in {}",
                plan.policy_path,
                plan.config_path
            )));
        }
    }
    // Validate the objects here, so a bad list fails before any process starts; their names
    // and classes are the ground truth the summary is measured against.
    let truth: ObjectTruth = load_objects(
        &args.materials,
        args.objects.as_deref(),
        args.objects_from_scenario,
        args.count,
        args.seed,
        Some(&classes),
    )
    .map_err(crate::exit::bad_input)?;
    let stream_len = truth.len();
    let journal = Journal::open(&journal_path)?;
    // Before any process starts: a bad --live address or recording path fails the run here.
    let recording = start_recording(plan, &ipc, &out_dir, run_id)?;
    let node = open_node(&ipc, NodeKind::Orchestrator.name())?;
    let inputs = Inputs {
        results: Receiver::open(&node, &ipc)?,
        estimates: Receiver::open(&node, &ipc)?,
        samples: Receiver::open(&node, &ipc)?,
        heartbeats: Receiver::open(&node, &ipc)?,
    };
    let commands = Sender::<SkillCommand>::open(&node, &ipc)?;
    let verdicts = match config.squeeze.early_decision {
        true => Some(Sender::<SqueezeVerdict>::open(&node, &ipc)?),
        false => None,
    };
    let faults_json = plan.faults.to_child_json();
    let mut driver_args = vec![
        "--cell".to_string(),
        cell_name.clone(),
        "--run-id".to_string(),
        run_id.to_string(),
        "--journal".to_string(),
        journal_path.display().to_string(),
        "--faults".to_string(),
        faults_json.clone(),
        "--config".to_string(),
        plan.config_path.clone(),
        "--materials".to_string(),
        args.materials.clone(),
        "--count".to_string(),
        args.count.to_string(),
        "--seed".to_string(),
        args.seed.to_string(),
    ];
    if let Some(objects) = &args.objects {
        driver_args.extend(["--objects".to_string(), objects.clone()]);
        if args.objects_from_scenario {
            driver_args.push("--objects-from-scenario".to_string());
        }
    }
    if args.real_time {
        driver_args.push("--real-time".to_string());
    }
    let mut estimator_args = vec![
        "--cell".to_string(),
        cell_name.clone(),
        "--run-id".to_string(),
        run_id.to_string(),
        "--faults".to_string(),
        faults_json,
        "--arm".to_string(),
        ipc.arm.clone(),
        "--prefix".to_string(),
        ipc.prefix.clone(),
    ];
    if config.squeeze.early_decision {
        estimator_args.push("--provisional".to_string());
    }
    let t = config.timeouts;
    let mut supervisor = Supervisor::start(
        &ipc,
        vec![
            (NodeKind::Driver, driver_args),
            (NodeKind::Estimator, estimator_args),
        ],
        &inputs.heartbeats,
        Duration::from_secs_f64(t.node_start_s),
    )?;

    let machine_config = MachineConfig {
        reject_bin: watcher.policy().reject_bin().to_string(),
        timeouts: PhaseTimeouts {
            approach_s: t.pick_s,
            grasp_s: t.pick_s,
            squeeze_s: t.squeeze_s + t.estimate_s,
            place_s: t.place_s,
            halt_s: 2.0,
        },
    };
    // A scenario's supervisor faults (policy edits, a killed supervisor) decorate the link.
    let link: Box<dyn CommandLink> = if plan.faults.is_empty() {
        Box::new(commands)
    } else {
        Box::new(FaultyLink {
            inner: commands,
            plan: plan.faults.clone(),
            policy_path: PathBuf::from(&plan.policy_path),
        })
    };
    let mut cell = IpcCell::new(
        link,
        truth,
        config.squeeze,
        watcher,
        journal,
        Arc::new(AtomicBool::new(false)),
    )
    .with_object_timeout(
        Duration::try_from_secs_f64(t.object_s).context("timeouts.object_s is out of range")?,
    );
    if let Some(verdicts) = verdicts {
        cell = cell.with_verdicts(verdicts);
    }
    if let Some(recording) = recording {
        cell.set_recording(recording);
    }
    let recorded = cell.recorded_ids();
    if !recorded.is_empty() {
        tracing::warn!(
            "resuming {}: the {} objects already recorded there are not sorted again \
             (--fresh starts a new journal)",
            journal_path.display(),
            recorded.len()
        );
    }
    // Recorded ids outside the stream do not shorten it.
    let to_sort = stream_len - recorded.iter().filter(|id| **id < stream_len).count() as u64;
    let mut machine = Orchestrator::new(machine_config, recorded);
    // JSON logs stay JSON: no plain progress lines among them (a bar on a terminal is fine).
    let mut progress = crate::progress::RunProgress::start(to_sort, crate::logging::is_json());
    let result = run_loop(
        &mut machine,
        &mut cell,
        &inputs,
        &mut supervisor,
        &interrupts,
        &mut |tally| progress.update(tally),
    );
    progress.finish();
    // On the long-lived sender the driver is connected to (a new one would not be seen).
    cell.shutdown_driver();
    supervisor.wait_exit(Duration::from_secs(1));
    let recording = cell.take_recording().map(LineRecorder::finish);
    let curves = cell.curves().curves();
    let policy = cell.policy().clone();
    let record_error = cell.record_error().map(str::to_string);
    drop(supervisor);
    result?;

    let (outcomes, foreign): (Vec<_>, Vec<_>) = settled(read_outcomes(&journal_path)?)
        .into_iter()
        .partition(|o| o.object_id < stream_len);
    let missing: Vec<u64> = {
        let done: std::collections::BTreeSet<u64> = outcomes
            .iter()
            .filter(|o| !o.is_stop())
            .map(|o| o.object_id)
            .collect();
        (0..stream_len).filter(|id| !done.contains(id)).collect()
    };
    let why = if missing.is_empty() {
        None
    } else if let Some(e) = record_error {
        Some(format!("an outcome could not be recorded: {e}"))
    } else if interrupts.load(Ordering::SeqCst) > 0 {
        Some("stopped by Ctrl-C (run again to continue the journal)".to_string())
    } else {
        Some("the cell stopped before the end of the stream (see the log)".to_string())
    };
    let completion = Completion {
        stream_len,
        missing,
        foreign_ids: foreign.iter().map(|o| o.object_id).collect(),
        interrupted: interrupts.load(Ordering::SeqCst) > 0,
        why,
    };
    let summary = Summary::from_outcomes(&outcomes, started.elapsed().as_secs_f64());
    write_plots(&out_dir, &curves, &outcomes, &policy)?;
    let mut summary_json = summary.to_json(&outcomes);
    if let (serde_json::Value::Object(map), serde_json::Value::Object(c)) =
        (&mut summary_json, completion.to_json())
    {
        map.extend(c);
    }
    std::fs::write(out_dir.join("summary.json"), summary_json.to_string())?;
    Ok(RunReport {
        summary,
        outcomes,
        out_dir,
        completion,
        recording,
    })
}

fn write_plots(
    out_dir: &Path,
    curves: &plot::CurveSet,
    outcomes: &[crate::orchestrator::Outcome],
    policy: &Policy,
) -> anyhow::Result<()> {
    plot::write_run_plots(out_dir, curves, outcomes, policy)
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    if args.dry_run {
        return crate::devices::dry_run::command(&args.config, args.json);
    }
    if let Some(file) = &args.scenario {
        return run_scenario(args, file);
    }
    let plan = RunPlan::from_args(args)?;
    let report = execute(&plan)?;
    print_report(&report, args.json, None)?;
    Ok(report.completion.exit_code().into())
}

/// Prints the summary (table or JSON, with `extra` keys merged into the JSON).
pub fn print_report(
    report: &RunReport,
    json: bool,
    extra: Option<serde_json::Value>,
) -> anyhow::Result<()> {
    let recording = report.recording.as_ref();
    if json {
        let mut value = report.summary.to_json(&report.outcomes);
        if let serde_json::Value::Object(map) = &mut value {
            for extra in [Some(report.completion.to_json()), extra]
                .into_iter()
                .flatten()
            {
                if let serde_json::Value::Object(extra) = extra {
                    map.extend(extra);
                }
            }
            let path = recording.and_then(|r| r.path.as_ref());
            map.insert(
                "recording".into(),
                path.map_or(serde_json::Value::Null, |p| p.display().to_string().into()),
            );
        }
        println!("{value}");
    } else {
        print!("{}", report.summary.table());
        println!("plots and summary.json in {}", report.out_dir.display());
        if let Some(line) = recording.and_then(recording_line) {
            println!("{line}");
        }
    }
    if let Some(message) = report.completion.message() {
        eprintln!("{message}");
    }
    Ok(())
}

/// The summary's line about the recording file, if one was written.
fn recording_line(end: &RecordingEnd) -> Option<String> {
    let path = end.path.as_ref()?.display();
    Some(match &end.stats {
        Some(Ok(stats)) => format!(
            "recording: {path} ({} objects, {:.1} MB)",
            stats.objects,
            stats.bytes as f64 / 1e6
        ),
        Some(Err(e)) => format!("recording cut short: {e}"),
        None => format!("recording: {path}"),
    })
}

/// Set in the child run of a `kill_supervisor` scenario (the leg that gets killed).
const FIRST_LEG_ENV: &str = "SORTCELL_SCENARIO_FIRST_LEG";

/// Runs the scenario in a child `sortcell` until its supervisor is SIGKILLed, then waits until
/// its orphaned nodes have exited (they notice within half a second), so the restarted line
/// meets only their stale resources.
fn run_first_leg(
    file: &str,
    cell: &str,
    journal: &str,
    out_dir: &Path,
    scenario: &Scenario,
) -> anyhow::Result<()> {
    use std::os::unix::process::ExitStatusExt;
    let exe = std::env::current_exe().context("locating the sortcell executable")?;
    let out = out_dir.display().to_string();
    let mut child = std::process::Command::new(exe)
        .args([
            "run",
            "--json",
            "--scenario",
            file,
            "--cell",
            cell,
            "--journal",
            journal,
            "--out",
            &out,
        ])
        .env(FIRST_LEG_ENV, "1")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .context("starting the first leg of the scenario")?;
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            bail!("the first leg of {file} did not end in 120 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if status.signal() != Some(9) {
        bail!("the first leg of {file} was to be SIGKILLed, but ended with {status}");
    }
    tracing::warn!("supervisor killed: restarting the line on {journal}");
    let ipc = IpcConfig::with_prefix(
        &scenario.config.service_prefix,
        cell,
        arm_service_name(scenario.config.arm),
    )?;
    let census = crate::ipc::node_census(&ipc)?;
    tracing::warn!(
        alive = census.alive,
        dead = census.dead,
        "nodes of the killed run"
    );
    let deadline = Instant::now() + Duration::from_secs(10);
    while crate::ipc::node_census(&ipc)?.alive > 0 {
        if Instant::now() > deadline {
            bail!("the killed run's nodes are still alive after 10 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(())
}

/// `sortcell run --scenario FILE`: runs it on a working copy of its policy in its own output
/// folder (`out/scenarios/<name>` unless `--out`), with a fresh journal, and checks it.
fn run_scenario(args: &Args, file: &str) -> anyhow::Result<ExitCode> {
    let read_text = crate::files::read_text;
    let scenario = match read_text(file).and_then(|text| {
        Scenario::load(&text, file, &args.materials, &read_text).map_err(|e| e.to_string())
    }) {
        Ok(scenario) => scenario,
        Err(error) => {
            eprintln!("{error}");
            return Ok(crate::exit::Code::BadInput.into());
        }
    };
    let safe: String = scenario
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let out_dir = PathBuf::from(
        args.out
            .clone()
            .unwrap_or_else(|| format!("out/scenarios/{safe}")),
    );
    std::fs::create_dir_all(&out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let policy_copy = out_dir.join("policy.yaml");
    // Its text, so that a built-in policy (crate::files) is copied too.
    let policy_text = crate::files::load(&scenario.policy_path)?;
    std::fs::write(&policy_copy, policy_text).with_context(|| {
        format!(
            "copying {} to {}",
            scenario.policy_path,
            policy_copy.display()
        )
    })?;
    let journal = args
        .journal
        .clone()
        .unwrap_or_else(|| out_dir.join("journal.jsonl").display().to_string());
    let policy_path = policy_copy.display().to_string();
    let cell = args
        .cell
        .clone()
        .unwrap_or_else(|| format!("s{}", std::process::id()));
    let kills_supervisor = scenario.faults.any(|f| *f == Fault::KillSupervisor);
    let first_leg = std::env::var_os(FIRST_LEG_ENV).is_some();
    let mut faults = scenario.faults.clone();
    if kills_supervisor && !first_leg {
        // The supervisor dies in a child run of this scenario; this process then restarts the
        // line on the same journal, as an operator would.
        run_first_leg(file, &cell, &journal, &out_dir, &scenario)?;
        faults.remove(|f| *f == Fault::KillSupervisor);
    }
    let plan = RunPlan {
        args: Args {
            config: scenario.config_path.clone(),
            policy: Some(policy_path.clone()),
            objects: Some(file.to_string()),
            objects_from_scenario: true,
            count: scenario.objects,
            seed: scenario.seed,
            cell: Some(cell),
            journal: Some(journal),
            out: Some(out_dir.display().to_string()),
            fresh: !kills_supervisor || first_leg,
            scenario: None,
            ..args.clone()
        },
        faults,
        policy_path,
        config: scenario.config.clone(),
        config_path: scenario.config_path.clone(),
    };
    let report = execute(&plan)?;
    let interrupted = report.completion.exit_code() == Code::Interrupted;
    let failures = scenario.check(&report.outcomes);
    let passed = failures.is_empty();
    let extra =
        serde_json::json!({"scenario": scenario.name, "passed": passed, "failures": failures});
    print_report(&report, args.json, Some(extra))?;
    if !args.json {
        let verdict = match (interrupted, passed) {
            (true, _) => "stopped by Ctrl-C before its end (run it again to continue)",
            (false, true) => "passed",
            (false, false) => "FAILED",
        };
        println!("scenario {}: {verdict}", scenario.name);
        for failure in &failures {
            println!("  {failure}");
        }
    }
    Ok(if interrupted {
        Code::Interrupted.into()
    } else if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

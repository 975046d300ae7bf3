//! `sortcell sim`: the simulated devices without the line.
//!
//! - `squeeze`: one simulated squeeze in the CSV schema on stdout, or (`--mcap FILE`) as a
//!   one-object recording.
//! - `record`: a simulated waste-sorting run as the line would squeeze it (the config's
//!   gripper and squeeze, the conveyor's objects), estimated and classified as the line does,
//!   written as a recording ([`crate::record::simulate`]).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, bail, Context};
use clap::Subcommand;
use robots::device::{contact_area_mm2, Device};
use robots::sim::material::{Material, MaterialLibrary};
use robots::sim::simulate_squeeze;

use crate::config::{CellConfig, SqueezeParams};
use crate::record::simulate::{
    record_squeeze, record_waste_run, DecidingPolicy, SqueezedObject, WasteRun,
};
use crate::record::{PolicyRecord, Recorder, RecorderOptions};

/// The examples of `sortcell sim --help` and of its subcommands.
pub const EXAMPLES: &str = "\
Examples:
  sortcell sim squeeze --material steel_can > can.csv
  sortcell sim squeeze --material small_box --device ft300 --seed 3 > box.csv
  sortcell sim squeeze --material small_bottle | sortcell estimate --device 2f85 -
  sortcell sim squeeze --material steel_can --mcap can.mcap --policy policies/recycling.yaml
  sortcell sim record --count 50 -o run.mcap && sortcell replay run.mcap";

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one squeeze of a material from the library and write it as CSV to stdout (or
    /// as an MCAP recording with --mcap).
    #[command(after_help = EXAMPLES)]
    Squeeze {
        /// Material name, as in the material library (e.g. steel_can, small_box, small_bottle).
        #[arg(long)]
        material: String,
        /// The gripper: 2f85 (motor current), force (2F-85 with calibrated force), rg6 (force
        /// thresholds), ft300 (UR10 pressing with the FT300 force-torque sensor).
        #[arg(long, default_value = "2f85", value_parser = super::device_names())]
        device: String,
        /// Squeeze speed (the FT300 presses at 30 mm/s; the RG6 steps regardless); within the
        /// device's range (2F-85: 1.6 to 131.33 mm/s; RG6, FT300: 0.1 to 250 mm/s).
        #[arg(long, value_name = "MM_S")]
        speed_mm_s: Option<f64>,
        /// Seed of the grasp-to-grasp spread and sensor noise: the same seed gives the same CSV.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Simulated material library (YAML).
        #[arg(long, default_value = "config/materials.yaml", value_name = "FILE")]
        materials: String,
        /// Write the squeeze as a one-object MCAP recording to this file instead of CSV to
        /// stdout (with the material's thickness and contact area, as the line records).
        #[arg(long)]
        mcap: Option<PathBuf>,
        /// With --mcap: classify the squeeze with this policy in the recording's decision.
        #[arg(long, requires = "mcap")]
        policy: Option<String>,
    },
    /// Record a simulated waste-sorting run (the conveyor's stream, squeezed, estimated and
    /// classified as the line does) to an MCAP file, without starting the line.
    #[command(after_help = EXAMPLES)]
    Record {
        /// The cell config: gripper, squeeze, policy, cell name.
        #[arg(long, default_value = "config/cell.yaml")]
        config: String,
        /// The policy (default: the config's).
        #[arg(long)]
        policy: Option<String>,
        /// Objects (1 to 1,000,000: `robots::sim::stream::MAX_OBJECTS`).
        #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=robots::sim::stream::MAX_OBJECTS))]
        count: u64,
        /// Seed of the stream's order and grasp-to-grasp spread (as `run --seed`).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Simulated material library (YAML).
        #[arg(long, default_value = "config/materials.yaml", value_name = "FILE")]
        materials: String,
        /// The recording to write.
        #[arg(short, long, value_name = "FILE")]
        output: PathBuf,
    },
}

fn library(path: &str) -> anyhow::Result<MaterialLibrary> {
    let text = crate::files::load(path)?;
    MaterialLibrary::from_yaml_str(&text).map_err(|e| anyhow!("{path}: {e}"))
}

fn material<'a>(library: &'a MaterialLibrary, name: &str) -> anyhow::Result<&'a Material> {
    library.get(name).ok_or_else(|| {
        let names: Vec<&str> = library
            .materials()
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        anyhow!("unknown material '{name}' (known: {})", names.join(", "))
    })
}

/// A policy file: the parsed policy and its record.
fn policy_file(path: &str) -> anyhow::Result<(skills::policy::Policy, PolicyRecord)> {
    let text = crate::files::load(path)?;
    let policy =
        skills::policy::Policy::from_yaml_str(&text).map_err(|e| anyhow!("{path}: {e}"))?;
    Ok((policy, PolicyRecord::new(path, &text, 0.0)))
}

pub fn run(command: &Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Squeeze {
            material: name,
            device,
            speed_mm_s,
            seed,
            materials,
            mcap,
            policy,
        } => {
            let device = Device::from_name(device)
                .ok_or_else(|| anyhow!("unknown device '{device}' (force, 2f85, rg6, ft300)"))?;
            let library = library(materials)?;
            let m = material(&library, name)?;
            let speed = speed_mm_s.unwrap_or(match device {
                Device::RobotiqFt300 => robots::device::robotiq_ft300::PRESS_SPEED_MM_S,
                _ => 1.6,
            });
            let speeds = device.speed_range_mm_s();
            if !speeds.contains(&speed) {
                bail!(
                    "--speed-mm-s: {speed} is outside the {}'s [{}, {}] mm/s",
                    device.name(),
                    speeds.start(),
                    speeds.end()
                );
            }
            let (device, samples) = simulate_squeeze(m, device, speed, *seed)?;
            match mcap {
                None => {
                    let mut csv = String::with_capacity(samples.len() * 32);
                    skills::recording::write_csv(device.effort_column(), &samples, &mut csv)?;
                    std::io::stdout().lock().write_all(csv.as_bytes())?;
                }
                Some(path) => {
                    let policy = policy.as_deref().map(policy_file).transpose()?;
                    let stop = robots::sim::DEFAULT_STOP;
                    let squeeze = SqueezeParams {
                        speed_mm_s: speed,
                        target_strain: stop.target_strain.unwrap_or(f64::NAN),
                        force_limit_n: stop.force_limit_n.unwrap_or(f64::NAN),
                        profile: Default::default(),
                        lift_while_squeezing: false,
                        early_decision: false,
                        budget_s: None,
                    };
                    let object = SqueezedObject {
                        object_id: 0,
                        material: m.name.clone(),
                        expected: m.class.clone(),
                        thickness_mm: Some(m.thickness_mm),
                        contact_area_mm2: Some(contact_area_mm2(
                            device.default_pad_area_mm2(),
                            m.face_mm,
                        )),
                        clock_s: 0.0,
                    };
                    let mut recorder = create(path, "sim", "squeeze")?;
                    record_squeeze(
                        &mut recorder,
                        &object,
                        device,
                        &squeeze,
                        &samples,
                        policy.as_ref().map(|(p, r)| DecidingPolicy {
                            policy: p,
                            record: r,
                        }),
                    )?;
                    recorder.finish()?;
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Record {
            config,
            policy,
            count,
            seed,
            materials,
            output,
        } => record(config, policy.as_deref(), *count, *seed, materials, output),
    }
}

fn create(path: &Path, cell: &str, arm: &str) -> anyhow::Result<Recorder> {
    let mut opts = RecorderOptions::new(crate::ipc::names::DEFAULT_PREFIX, cell, arm);
    // A batch writer: one sync at the end is enough.
    opts.sync_each_object = false;
    Recorder::create(path, &opts).with_context(|| format!("creating {}", path.display()))
}

fn record(
    config_path: &str,
    policy: Option<&str>,
    count: u64,
    seed: u64,
    materials: &str,
    output: &Path,
) -> anyhow::Result<ExitCode> {
    let text = crate::files::load(config_path)?;
    let config = CellConfig::from_yaml_str(&text, config_path)?;
    let library = library(materials)?;
    let (policy, record) = policy_file(policy.unwrap_or(&config.policy))?;
    let arm = crate::line::arm_service_name(config.arm);
    let mut opts = RecorderOptions::new(&config.service_prefix, &config.cell, arm);
    opts.sync_each_object = false;
    opts.metadata
        .insert("config".into(), config_path.to_string());
    opts.metadata.insert("seed".into(), seed.to_string());
    opts.metadata
        .insert("source".into(), "sortcell sim record".into());
    let mut recorder = Recorder::create(output, &opts)
        .with_context(|| format!("creating {}", output.display()))?;
    let run = WasteRun {
        library: &library,
        device: config.gripper.device(),
        squeeze: config.squeeze,
        count,
        seed,
        policy: Some(DecidingPolicy {
            policy: &policy,
            record: &record,
        }),
    };
    let outcomes = record_waste_run(&mut recorder, &run)?;
    let stats = recorder.finish()?;
    let correct = outcomes
        .iter()
        .filter(|o| o.expected.is_some() && o.class == o.expected)
        .count();
    eprintln!(
        "recorded {} objects ({} messages, {} chunks, {} bytes) to {}; {correct} sorted as expected",
        stats.objects,
        stats.messages,
        stats.chunks,
        stats.bytes,
        output.display()
    );
    Ok(ExitCode::SUCCESS)
}

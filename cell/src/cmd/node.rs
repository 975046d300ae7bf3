//! `sortcell node driver|estimator`: the child processes the supervisor starts (hidden command).

use std::process::ExitCode;

use anyhow::Context;
use clap::{Args as ClapArgs, Subcommand};

use std::collections::BTreeSet;

use crate::config::CellConfig;
use crate::fault::{EstimatorFault, FaultPlan};
use crate::ipc::IpcConfig;
use crate::line::{self, arm_service_name, driver, estimator, owner};
use crate::orchestrator::journal::recorded_ids;
use robots::sim::stream::MAX_OBJECTS;

use super::run::load_objects;

#[derive(Debug, ClapArgs)]
pub struct Common {
    /// Cell name (isolates the iceoryx2 services).
    #[arg(long)]
    cell: String,
    /// First segment of the service names (the driver takes it from its config).
    #[arg(long, default_value = crate::ipc::names::DEFAULT_PREFIX)]
    prefix: String,
    /// The supervisor's pid: the node starts only as its child, while it owns the cell, and
    /// exits when it is gone.
    #[arg(long)]
    parent_pid: u32,
    /// The run this node belongs to (its messages carry it; messages of other runs are dropped).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    run_id: u32,
    /// A scenario's faults, as JSON (see `sortcell::fault`).
    #[arg(long)]
    faults: Option<String>,
}

impl Common {
    /// Refuses to join a cell this node's parent does not own for its run; then watches the
    /// parent (the node exits when it is gone).
    fn join(&self, ipc: &IpcConfig) -> anyhow::Result<()> {
        owner::check_node_belongs(ipc, self.parent_pid, self.run_id)?;
        line::watch_parent(self.parent_pid);
        Ok(())
    }

    fn faults(&self) -> anyhow::Result<FaultPlan> {
        match &self.faults {
            Some(json) => FaultPlan::from_json(json).map_err(anyhow::Error::msg),
            None => Ok(FaultPlan::new()),
        }
    }
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The simulated arm, gripper and conveyor.
    Driver {
        #[command(flatten)]
        common: Common,
        /// Cell config (YAML), as given to `run`.
        #[arg(long)]
        config: String,
        /// Simulated material library (YAML).
        #[arg(long)]
        materials: String,
        /// Object list (or scenario) file; without it, the waste-sorting set.
        #[arg(long)]
        objects: Option<String>,
        /// `--objects` is a scenario file (its other keys are the scenario's).
        #[arg(long)]
        objects_from_scenario: bool,
        /// Objects in the default stream, as given to `run`.
        #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=MAX_OBJECTS))]
        count: u64,
        /// Seed of the object stream and of the simulated devices, as given to `run`.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Pace simulated time to the wall clock.
        #[arg(long)]
        real_time: bool,
        /// The line's journal: objects recorded there are never delivered again.
        #[arg(long)]
        journal: Option<String>,
        /// Simulated time to start from (a restarted node continues the cell's time), s.
        #[arg(long, default_value_t = 0.0)]
        start_time_s: f64,
        /// The object the previous device node was lost with: its `kill_driver` fault already
        /// happened and is not injected again.
        #[arg(long)]
        lost_object: Option<u64>,
    },
    /// The online estimator.
    Estimator {
        #[command(flatten)]
        common: Common,
        /// Arm service name (gen3, ur10).
        #[arg(long)]
        arm: String,
        /// Publish the early decision's provisional estimates (the cell decides early).
        #[arg(long)]
        provisional: bool,
    },
}

impl Command {
    /// The node's name in its log lines.
    pub fn name(&self) -> &'static str {
        match self {
            Command::Driver { .. } => "driver",
            Command::Estimator { .. } => "estimator",
        }
    }
}

pub fn run(command: &Command) -> anyhow::Result<ExitCode> {
    // Ctrl-C in a terminal reaches the whole process group: the supervisor decides when its
    // nodes stop (it finishes the object in the cell first), so a node ignores SIGINT/SIGTERM.
    ctrlc::set_handler(|| {}).context("ignoring SIGINT")?;
    match command {
        Command::Driver {
            common,
            config,
            materials,
            objects,
            objects_from_scenario,
            count,
            seed,
            real_time,
            journal,
            start_time_s,
            lost_object,
        } => {
            if !(start_time_s.is_finite() && *start_time_s >= 0.0) {
                anyhow::bail!("--start-time-s must be finite and >= 0, got {start_time_s}");
            }
            let text = crate::files::load(config)?;
            let config = CellConfig::from_yaml_str(&text, config)?;
            let ipc = IpcConfig::with_prefix(
                &config.service_prefix,
                &common.cell,
                arm_service_name(config.arm),
            )?
            .for_run(common.run_id);
            common.join(&ipc)?;
            let objects = load_objects(
                materials,
                objects.as_deref(),
                *objects_from_scenario,
                *count,
                *seed,
                None,
            )?;
            let skip_ids = match journal {
                Some(path) if std::path::Path::new(path).exists() => {
                    let recorded = recorded_ids(path, objects.len())?;
                    if !recorded.outside.is_empty() {
                        tracing::warn!(
                            ids = ?recorded.outside.iter().take(10).collect::<Vec<_>>(),
                            count = recorded.outside.len(),
                            "journal: records of ids outside this run's stream, ignored"
                        );
                    }
                    recorded.ids
                }
                _ => BTreeSet::new(),
            };
            driver::run(driver::DriverSetup {
                ipc,
                config,
                objects,
                seed: *seed,
                real_time: *real_time,
                skip_ids,
                faults: common.faults()?,
                start_time_s: *start_time_s,
                lost_object: *lost_object,
            })?;
        }
        Command::Estimator {
            common,
            arm,
            provisional,
        } => {
            let ipc =
                IpcConfig::with_prefix(&common.prefix, &common.cell, arm)?.for_run(common.run_id);
            common.join(&ipc)?;
            estimator::run(&ipc, &EstimatorFault::new(common.faults()?), *provisional)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

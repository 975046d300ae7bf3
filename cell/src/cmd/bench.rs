//! `sortcell bench throughput`: accuracy against objects per minute (simulated time).
//!
//! For each speed of `--speeds`, the line runs (the real processes, as `sortcell run`) twice on
//! the same objects (`--count`, `--seed`):
//! - `constant`: the config's squeeze at that constant speed, no early decision, no lift while
//!   squeezing: the study's method at another speed;
//! - `profile`: the config's strategy at that starting speed: its speed changes (their speeds
//!   scaled by the same factor within the 2F-85's 1.6-131.33 mm/s, their force triggers by the
//!   factor to the power 0.7: a damped item's force at a given strain falls with the rate, but
//!   more slowly; see `SqueezeProfile::scaled`), its early decision and its lift while
//!   squeezing (only when the config has any of them).
//!
//! The table lists every run; the frontier is the runs no other run beats on both accuracy and
//! objects per minute. The output folder gets `throughput.csv`, `throughput.svg` and `.png` (accuracy
//! against objects per minute, one line per strategy), each run's folder (journal, summary,
//! plots) and the configs it ran. A second table, computed in this process on the simulated
//! devices, gives the estimator's errors at each speed with the profile ([`estimator_errors`]).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args as ClapArgs, Subcommand};
use robots::device::{Device, SqueezeCommand, SqueezeProfile, StopCondition};
use robots::sim::conveyor::WASTE_SORTING_SET;
use robots::sim::material::{Law, MaterialLibrary};
use robots::sim::object::SimObject;
use robots::sim::simulate_object_squeeze;
use serde_json::{json, Value};
use skills::estimate::{estimate, EstimateOptions, MIN_FIT_SAMPLES};

use crate::cmd::run::{execute, Args as RunArgs, RunPlan};
use crate::config::CellConfig;
use crate::plot::chart::{AxisSpec, Chart, Series, Style};

/// The examples of `sortcell bench --help` and `sortcell bench throughput --help`.
pub const EXAMPLES: &str = "\
Examples:
  sortcell bench throughput --config config/cell_fast.yaml --count 200
  sortcell bench throughput --config config/cell_fast.yaml --speeds 30,131.33 --count 2000 --seed 7
  sortcell bench throughput --json > out/bench/throughput.json";

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Accuracy against objects per minute (simulated time) at several squeeze speeds.
    #[command(after_help = EXAMPLES)]
    Throughput(Args),
}

#[derive(Debug, Clone, ClapArgs)]
pub struct Args {
    /// Cell config whose squeeze strategy is measured.
    #[arg(long, default_value = "config/cell_fast.yaml")]
    pub config: String,
    /// Starting squeeze speeds, mm/s, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1.6,30,80,131.33")]
    pub speeds: Vec<f64>,
    /// Objects per run (the waste-sorting set in random order).
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..=robots::sim::stream::MAX_OBJECTS))]
    pub count: u64,
    /// Seed of the object stream and of the simulated devices (every run of the table uses it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Grasps per object and speed of the estimator-error table.
    #[arg(long, default_value_t = 40)]
    pub grasps: u64,
    /// Output folder.
    #[arg(long, default_value = "out/bench")]
    pub out: String,
    /// Simulated material library.
    #[arg(long, default_value = "config/materials.yaml")]
    pub materials: String,
    /// Print the result as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(command: &Command) -> anyhow::Result<ExitCode> {
    let Command::Throughput(args) = command;
    throughput(args)?;
    Ok(ExitCode::SUCCESS)
}

/// One run of the line.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub strategy: &'static str,
    pub speed_mm_s: f64,
    pub objects: usize,
    pub correct: usize,
    pub accuracy: f64,
    pub objects_per_min: f64,
    pub squeeze_s_mean: f64,
    pub cycle_s_mean: f64,
}

/// The points no other point beats on both accuracy and objects per minute (at least as good
/// on both and better on one), fastest first.
pub fn frontier(points: &[Point]) -> Vec<&Point> {
    let beats = |a: &Point, b: &Point| {
        a.accuracy >= b.accuracy
            && a.objects_per_min >= b.objects_per_min
            && (a.accuracy > b.accuracy || a.objects_per_min > b.objects_per_min)
    };
    let mut front: Vec<&Point> = points
        .iter()
        .filter(|p| !points.iter().any(|q| beats(q, p)))
        .collect();
    front.sort_by(|a, b| b.objects_per_min.total_cmp(&a.objects_per_min));
    front
}

/// The squeeze strategies the bench runs at `speed_mm_s` for `config`: `constant`, and
/// `profile` when the config has speed changes, an early decision or a lift while squeezing.
fn strategies(config: &CellConfig, speed_mm_s: f64) -> Vec<(&'static str, Value)> {
    let s = &config.squeeze;
    let constant = json!({
        "speed_mm_s": speed_mm_s,
        "target_strain": s.target_strain,
        "force_limit_n": s.force_limit_n,
    });
    let mut out = vec![("constant", constant)];
    if !s.profile.is_constant() || s.early_decision || s.lift_while_squeezing {
        let changes: Vec<Value> = scaled_profile(&s.profile, speed_mm_s / s.speed_mm_s)
            .changes()
            .map(|c| {
                json!({
                    "at_strain": c.at_strain,
                    "at_force_n": c.at_force_n,
                    "not_before_strain": c.not_before_strain,
                    "speed_mm_s": c.speed_mm_s,
                })
            })
            .collect();
        out.push((
            "profile",
            json!({
                "speed_mm_s": speed_mm_s,
                "speed_changes": changes,
                "target_strain": s.target_strain,
                "force_limit_n": s.force_limit_n,
                "early_decision": s.early_decision,
                "lift_while_squeezing": s.lift_while_squeezing,
            }),
        ));
    }
    out
}

fn throughput(args: &Args) -> anyhow::Result<()> {
    if let Some(bad) = args.speeds.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        anyhow::bail!("--speeds: {bad} is not a positive speed");
    }
    let text = crate::files::load(&args.config)?;
    let config = CellConfig::from_yaml_str(&text, &args.config)?;
    // The config as a tree, to write each run's copy (JSON is YAML).
    let tree: Value = serde_saphyr::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}", crate::config::yaml_error(&args.config, &e)))?;
    let out = PathBuf::from(&args.out);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut points = Vec::new();
    for (i, &speed) in args.speeds.iter().enumerate() {
        for (j, (strategy, squeeze)) in strategies(&config, speed).into_iter().enumerate() {
            let name = format!("{strategy}-{speed}");
            let dir = out.join(&name);
            let mut variant = tree.clone();
            variant["squeeze"] = squeeze;
            let config_path = out.join(format!("{name}.yaml"));
            std::fs::write(&config_path, serde_json::to_string_pretty(&variant)?)
                .with_context(|| format!("writing {}", config_path.display()))?;
            let run_args = RunArgs {
                config: config_path.display().to_string(),
                // The config's policy, resolved beside the config it came from (the copy in
                // the output folder is elsewhere).
                policy: Some(config.policy.clone()),
                objects: None,
                count: args.count,
                seed: args.seed,
                json: true,
                cell: Some(format!("bench{}x{i}x{j}", std::process::id())),
                journal: Some(dir.join("journal.jsonl").display().to_string()),
                out: Some(dir.display().to_string()),
                fresh: true,
                real_time: false,
                materials: args.materials.clone(),
                record: None,
                no_record: true,
                live: None,
                scenario: None,
                dry_run: false,
                objects_from_scenario: false,
            };
            let report = execute(&RunPlan::from_args(&run_args)?)?;
            if report.completion.interrupted {
                anyhow::bail!(
                    "stopped by Ctrl-C during {name} (the runs so far are in {})",
                    out.display()
                );
            }
            let s = &report.summary;
            let point = Point {
                strategy,
                speed_mm_s: speed,
                objects: s.objects,
                correct: s.correct,
                accuracy: s.accuracy().unwrap_or(f64::NAN),
                objects_per_min: s.objects_per_min(),
                squeeze_s_mean: s
                    .phase_s_mean
                    .iter()
                    .find(|(phase, _)| *phase == "squeeze")
                    .map_or(f64::NAN, |(_, mean_s)| *mean_s),
                cycle_s_mean: s.cycle_time_s_mean,
            };
            if !args.json {
                eprintln!(
                    "{name}: {:.2} objects/min, {:.2} % ({} of {})",
                    point.objects_per_min,
                    100.0 * point.accuracy,
                    point.correct,
                    point.objects
                );
            }
            points.push(point);
        }
    }
    let errors = estimator_errors(&config, &args.speeds, args.grasps, &args.materials)?;
    std::fs::write(out.join("throughput.csv"), csv(&points))?;
    let svg = chart(&points).svg();
    std::fs::write(out.join("throughput.svg"), &svg)?;
    let png = crate::plot::raster::svg_to_png(&svg).context("rendering throughput.png")?;
    std::fs::write(out.join("throughput.png"), png)?;
    if args.json {
        println!("{}", to_json(&points, &errors));
    } else {
        print!("{}", table(&points, &errors, &args.config, args));
        println!(
            "table: {}, plot: {}",
            out.join("throughput.csv").display(),
            out.join("throughput.svg").display()
        );
    }
    Ok(())
}

fn csv(points: &[Point]) -> String {
    let mut text = String::from(
        "strategy,speed_mm_s,objects,correct,accuracy,objects_per_min,squeeze_s_mean,cycle_s_mean,frontier\n",
    );
    let front = frontier(points);
    for p in points {
        let on = front.iter().any(|f| std::ptr::eq(*f, p));
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{},{}",
            p.strategy,
            p.speed_mm_s,
            p.objects,
            p.correct,
            p.accuracy,
            p.objects_per_min,
            p.squeeze_s_mean,
            p.cycle_s_mean,
            on
        );
    }
    text
}

fn chart(points: &[Point]) -> Chart {
    let series = |strategy: &str, colour: usize| Series {
        name: strategy.to_string(),
        points: points
            .iter()
            .filter(|p| p.strategy == strategy)
            .map(|p| (p.objects_per_min, 100.0 * p.accuracy))
            .collect(),
        style: Style::LineAndDots,
        colour,
    };
    let front = Series {
        name: "frontier".to_string(),
        points: frontier(points)
            .iter()
            .map(|p| (p.objects_per_min, 100.0 * p.accuracy))
            .collect(),
        style: Style::Rings,
        colour: 3,
    };
    Chart {
        title: "Accuracy against throughput (simulated Gen3 + 2F-85)".to_string(),
        x: AxisSpec::linear("objects per minute (simulated time)"),
        y: AxisSpec::linear("accuracy [%]"),
        shades: Vec::new(),
        series: vec![series("constant", 0), series("profile", 1), front],
    }
}

fn table(points: &[Point], errors: &[ErrorRow], config: &str, args: &Args) -> String {
    let mut t = format!(
        "Throughput frontier: {config}, {} objects per run (seed {})\n\n\
         strategy  speed [mm/s]  objects/min  accuracy   squeeze [s]  cycle [s]  frontier\n\
         --------  ------------  -----------  ---------  -----------  ---------  --------\n",
        args.count, args.seed
    );
    let front = frontier(points);
    for p in points {
        let on = front.iter().any(|f| std::ptr::eq(*f, p));
        let _ = writeln!(
            t,
            "{:<8}  {:>12.2}  {:>11.2}  {:>8.2} %  {:>11.2}  {:>9.2}  {}",
            p.strategy,
            p.speed_mm_s,
            p.objects_per_min,
            100.0 * p.accuracy,
            p.squeeze_s_mean,
            p.cycle_s_mean,
            if on { "yes" } else { "" }
        );
    }
    let _ = write!(
        t,
        "\nEstimator errors with the profile against each grasp's law ({} grasps per object and \
         speed), over the squeezes whose release loses contact at once\n\n\
         device  speed [mm/s]  squeezes  |dK| mean  |dK| max  |deta| mean  |deta| max\n\
         ------  ------------  --------  ---------  --------  -----------  ----------\n",
        args.grasps
    );
    let pct = |x: f64| {
        if x.is_finite() {
            format!("{:.2} %", 100.0 * x)
        } else {
            "-".to_string()
        }
    };
    for e in errors {
        let _ = writeln!(
            t,
            "{:<6}  {:>12.2}  {:>8}  {:>9}  {:>8}  {:>11}  {:>10}",
            e.device.name(),
            e.speed_mm_s,
            e.squeezes,
            pct(e.k_mean),
            pct(e.k_max),
            pct(e.eta_mean),
            pct(e.eta_max)
        );
    }
    t
}

fn to_json(points: &[Point], errors: &[ErrorRow]) -> Value {
    let front = frontier(points);
    let runs: Vec<Value> = points
        .iter()
        .map(|p| {
            json!({
                "strategy": p.strategy,
                "speed_mm_s": p.speed_mm_s,
                "objects": p.objects,
                "correct": p.correct,
                "accuracy": p.accuracy,
                "objects_per_min": p.objects_per_min,
                "squeeze_s_mean": p.squeeze_s_mean,
                "cycle_s_mean": p.cycle_s_mean,
                "frontier": front.iter().any(|f| std::ptr::eq(*f, p)),
            })
        })
        .collect();
    let errors: Vec<Value> = errors
        .iter()
        .map(|e| {
            json!({
                "device": e.device.name(),
                "speed_mm_s": e.speed_mm_s,
                "squeezes": e.squeezes,
                "k_rel_error_mean": e.k_mean,
                "k_rel_error_max": e.k_max,
                "eta_rel_error_mean": e.eta_mean,
                "eta_rel_error_max": e.eta_max,
            })
        })
        .collect();
    json!({"runs": runs, "estimator_errors": errors})
}

/// The estimator's errors at one starting speed on one device.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorRow {
    pub device: Device,
    pub speed_mm_s: f64,
    /// Squeezes whose release lost contact at once (the only ones counted).
    pub squeezes: usize,
    pub k_mean: f64,
    pub k_max: f64,
    pub eta_mean: f64,
    pub eta_max: f64,
}

/// The estimator's relative K and eta errors against each grasp's own law, on the 2F-85's
/// current and on a calibrated force device, for the waste set squeezed with `config`'s profile
/// at each starting speed (its changes scaled as in the bench), over the squeezes whose release
/// loses contact at once (fewer than [`MIN_FIT_SAMPLES`] samples in contact after the peak) and
/// where eta times the starting rate is at least 2 % of K. `grasps` per object and speed;
/// deterministic (grasp `g` draws its spread from `g`, its noise from `g + 1000`).
pub fn estimator_errors(
    config: &CellConfig,
    speeds: &[f64],
    grasps: u64,
    materials: &str,
) -> anyhow::Result<Vec<ErrorRow>> {
    let text =
        std::fs::read_to_string(materials).with_context(|| format!("reading {materials}"))?;
    let library =
        MaterialLibrary::from_yaml_str(&text).map_err(|e| anyhow::anyhow!("{materials}: {e}"))?;
    let mut rows = Vec::new();
    for device in [Device::Robotiq2F85, Device::Force] {
        for &speed in speeds {
            let profile =
                scaled_profile(&config.squeeze.profile, speed / config.squeeze.speed_mm_s);
            let (mut k, mut eta) = (Vec::new(), Vec::new());
            for name in WASTE_SORTING_SET {
                let Some(m) = library.get(name) else {
                    continue;
                };
                let cmd = SqueezeCommand {
                    speed_mm_s: speed,
                    profile,
                    stop: StopCondition::strain_or_force(
                        config.squeeze.target_strain,
                        config.squeeze.force_limit_n,
                    ),
                    thickness_mm: Some(m.thickness_mm),
                };
                for g in 0..grasps {
                    let object = SimObject::grasp(m, g);
                    let Law::HuntCrossley(truth) = *object.law() else {
                        continue;
                    };
                    if truth.eta_pa_s * speed / m.thickness_mm < 0.02 * truth.k_pa {
                        continue;
                    }
                    let area_mm2 = object.contact_area_mm2(device.default_pad_area_mm2());
                    let (device, samples, _) =
                        simulate_object_squeeze(object, device, &cmd, Some(g + 1000))?;
                    let opts = EstimateOptions {
                        thickness_mm: Some(m.thickness_mm),
                        contact_area_mm2: Some(area_mm2),
                        ..EstimateOptions::new(device)
                    };
                    let Ok(e) = estimate(&samples, &opts) else {
                        continue;
                    };
                    if e.contact_end_index - e.peak_index > MIN_FIT_SAMPLES {
                        continue;
                    }
                    let fit = e.hunt_crossley.and_then(|h| Some((h.k_pa, h.eta_pa_s?)));
                    // A squeeze without a separated fit counts as a 100 % error.
                    let (dk, de) = fit.map_or((1.0, 1.0), |(kf, ef)| {
                        (
                            (kf / truth.k_pa - 1.0).abs(),
                            (ef / truth.eta_pa_s - 1.0).abs(),
                        )
                    });
                    k.push(dk);
                    eta.push(de);
                }
            }
            // NaN (printed `-`, JSON null) without a squeeze to measure.
            let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
            let max = |xs: &[f64]| xs.iter().copied().reduce(f64::max).unwrap_or(f64::NAN);
            rows.push(ErrorRow {
                device,
                speed_mm_s: speed,
                squeezes: k.len(),
                k_mean: mean(&k),
                k_max: max(&k),
                eta_mean: mean(&eta),
                eta_max: max(&eta),
            });
        }
    }
    Ok(rows)
}

/// `profile` for a squeeze started `factor` times as fast ([`SqueezeProfile::scaled`]), the
/// speeds within the 2F-85's calibrated range.
pub fn scaled_profile(profile: &SqueezeProfile, factor: f64) -> SqueezeProfile {
    profile.scaled(factor, &Device::Robotiq2F85.speed_range_mm_s())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn point(strategy: &'static str, accuracy: f64, objects_per_min: f64) -> Point {
        Point {
            strategy,
            speed_mm_s: 1.0,
            objects: 10,
            correct: 10,
            accuracy,
            objects_per_min,
            squeeze_s_mean: 1.0,
            cycle_s_mean: 1.0,
        }
    }

    #[test]
    fn the_frontier_keeps_the_points_nothing_beats_on_both() {
        let points = vec![
            point("constant", 1.0, 0.8),
            point("constant", 0.6, 7.0),
            point("constant", 0.4, 9.0),
            point("profile", 1.0, 12.0),
            point("profile", 0.999, 11.0),
            point("profile", 0.5, 13.0),
        ];
        let front: Vec<(f64, f64)> = frontier(&points)
            .iter()
            .map(|p| (p.accuracy, p.objects_per_min))
            .collect();
        assert_eq!(front, vec![(0.5, 13.0), (1.0, 12.0)]);
    }

    #[test]
    fn the_profile_strategy_scales_the_changes_within_the_devices_range() {
        let text = include_str!("../../../config/cell_fast.yaml");
        let config = CellConfig::from_yaml_str(text, "cell_fast.yaml").unwrap();
        let runs = strategies(&config, 30.0);
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0].1["speed_mm_s"], 30.0);
        assert!(runs[0].1.get("speed_changes").is_none());
        let change = &runs[1].1["speed_changes"][0];
        let factor = 30.0 / 131.33;
        assert!((change["speed_mm_s"].as_f64().unwrap() - 40.0 * factor).abs() < 1e-9);
        let force_n = 32.0 * factor.powf(robots::device::FORCE_TRIGGER_SPEED_EXPONENT);
        assert!((change["at_force_n"].as_f64().unwrap() - force_n).abs() < 1e-9);
        assert_eq!(
            change["not_before_strain"], 0.08,
            "a strain floor is not scaled"
        );
        let slow = scaled_profile(&config.squeeze.profile, 0.01);
        assert_eq!(slow.changes[0].unwrap().speed_mm_s, 1.6);
        // A config without any of them runs the constant strategy only.
        let text = include_str!("../../../config/cell.yaml");
        let study = CellConfig::from_yaml_str(text, "cell.yaml").unwrap();
        assert_eq!(strategies(&study, 80.0).len(), 1);
    }
}

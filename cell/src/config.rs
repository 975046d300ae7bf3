//! The cell configuration (`config/cell.yaml`, `config/cell_ur10.yaml`).
//!
//! [`CellConfig::from_yaml_str`] parses and validates a config: unknown keys, wrong types and bad
//! values are errors with the file, line and column ([`ConfigError`]); every number must lie in
//! its range (the consts below and the device's own, [`Device::speed_range_mm_s`] and
//! [`Device::force_limit_range_n`]), and the message names the range; every pose is checked for
//! reachability by IK on the arm's URDF chain, so a bin out of reach fails at start-up.
//! [`parse_yaml`] is how every YAML file of the cell (config, object list, scenario) is read
//! into its serde type: an empty file is said to be empty, at line 1.
//! Paths inside the config (policy, journal, output folder) are relative to the config file's
//! folder ([`crate::files::beside`]); `journal` and `out_dir` are optional
//! ([`CellConfig::outputs`]: default `out/<cell>` and its `journal.jsonl`, in the working
//! directory).

use std::collections::BTreeMap;
use std::fmt;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::ops::RangeInclusive;

use robots::device::{Device, SpeedChange, SqueezeProfile, MAX_SPEED_CHANGES};
use robots::kinematics::{check_reachable, Arm, ArmModel};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use serde_saphyr::Spanned;
use skills::policy::{MadeFor, Policy};

use crate::ipc::names::DEFAULT_PREFIX;
use crate::ipc::IpcConfig;

mod drivers;
pub use drivers::{Drivers, Link, LinkRule};

/// Which gripper or sensor does the squeezing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gripper {
    Robotiq2F85,
    OnRobotRg6,
    RobotiqFt300,
}

impl Gripper {
    pub const ALL: [Gripper; 3] = [
        Gripper::Robotiq2F85,
        Gripper::OnRobotRg6,
        Gripper::RobotiqFt300,
    ];

    /// The config name: `robotiq_2f85`, `onrobot_rg6`, `robotiq_ft300`.
    pub fn name(self) -> &'static str {
        match self {
            Gripper::Robotiq2F85 => "robotiq_2f85",
            Gripper::OnRobotRg6 => "onrobot_rg6",
            Gripper::RobotiqFt300 => "robotiq_ft300",
        }
    }

    pub fn from_name(name: &str) -> Option<Gripper> {
        Gripper::ALL.into_iter().find(|g| g.name() == name)
    }

    /// [`Gripper::from_name`], or the `gripper:` error message naming the known ones.
    pub fn parse(name: &str) -> Result<Gripper, String> {
        Gripper::from_name(name).ok_or_else(|| {
            format!(
                "gripper: unknown gripper '{}' (robotiq_2f85, onrobot_rg6, robotiq_ft300)",
                robots::text::excerpt(name)
            )
        })
    }

    /// The device whose recordings the estimator receives.
    pub fn device(self) -> Device {
        match self {
            Gripper::Robotiq2F85 => Device::Robotiq2F85,
            Gripper::OnRobotRg6 => Device::OnRobotRg6,
            Gripper::RobotiqFt300 => Device::RobotiqFt300,
        }
    }

    /// Whether a cell may mount this device on `arm` (the 2F-85 fits either arm, e.g. on a
    /// UR e-Series tool flange; the RG6 and the FT300 press are the UR10's).
    pub fn mounts_on(self, arm: ArmModel) -> bool {
        self == Gripper::Robotiq2F85 || self.arm() == arm
    }

    /// The arm the study mounted this device on.
    pub fn arm(self) -> ArmModel {
        match self {
            Gripper::Robotiq2F85 => ArmModel::KinovaGen3,
            Gripper::OnRobotRg6 | Gripper::RobotiqFt300 => ArmModel::Ur10,
        }
    }
}

/// Wall-clock deadlines (s) of the config's `timeouts:`: from 10 ms (no process answers a
/// command faster) to an hour (a phase that takes longer is a hung cell, not a slow one).
pub const TIMEOUT_RANGE_S: RangeInclusive<f64> = 0.01..=3600.0;
/// Accepted `squeeze.budget_s` (device time): from a few samples of the fastest device to far
/// beyond the study's slowest squeeze.
pub const SQUEEZE_BUDGET_RANGE_S: RangeInclusive<f64> = 0.05..=600.0;
/// `squeeze.target_strain`: below 1 % the squeeze measures the width noise, not the material;
/// beyond 95 % the jaws close on themselves.
pub const TARGET_STRAIN_RANGE: RangeInclusive<f64> = 0.01..=0.95;
/// `poses.approach_height_m`: 1 cm to 1 m above the pick pose (the arms reach about 1 m).
pub const APPROACH_HEIGHT_RANGE_M: RangeInclusive<f64> = 0.01..=1.0;
/// Each coordinate of a pose's `position_m`: within 5 m of the arm's base (the UR10 reaches
/// 1.3 m; IK then checks the pose itself).
pub const POSITION_RANGE_M: RangeInclusive<f64> = -5.0..=5.0;

/// A configuration error: where and what.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub file: String,
    pub line: u64,
    pub column: u64,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

impl std::error::Error for ConfigError {}

/// A TCP pose in the arm's `base_link` frame.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFile {
    position_m: [f64; 3],
    quat_wxyz: [f64; 4],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SqueezeFile {
    speed_mm_s: Spanned<f64>,
    target_strain: Spanned<f64>,
    force_limit_n: Spanned<f64>,
    #[serde(default)]
    speed_changes: Option<Spanned<Vec<SpeedChangeFile>>>,
    #[serde(default)]
    lift_while_squeezing: Option<Spanned<bool>>,
    #[serde(default)]
    early_decision: bool,
    #[serde(default)]
    budget_s: Option<Spanned<f64>>,
}

/// One `squeeze.speed_changes` entry.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpeedChangeFile {
    at_strain: Option<f64>,
    at_force_n: Option<f64>,
    #[serde(default)]
    not_before_strain: Option<f64>,
    speed_mm_s: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PosesFile {
    pick: Spanned<PoseFile>,
    approach_height_m: Spanned<f64>,
    #[serde(default)]
    blend_radius_m: Option<Spanned<f64>>,
    bins: Spanned<BTreeMap<String, Spanned<PoseFile>>>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeoutsFile {
    object_s: Spanned<f64>,
    pick_s: Spanned<f64>,
    squeeze_s: Spanned<f64>,
    estimate_s: Spanned<f64>,
    place_s: Spanned<f64>,
    node_start_s: Spanned<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CellFile {
    cell: Spanned<String>,
    arm: Spanned<String>,
    gripper: Spanned<String>,
    policy: String,
    squeeze: SqueezeFile,
    poses: PosesFile,
    timeouts: TimeoutsFile,
    service_prefix: Spanned<String>,
    journal: Option<String>,
    out_dir: Option<String>,
    drivers: Option<drivers::DriversFile>,
}

impl CellConfig {
    /// What does not fit between this cell and `policy` (each a sentence for a warning): the
    /// policy was made for another squeeze (its `made_for:`), or the cell decides early and
    /// the policy does not say how certain it must be (`decision:`).
    pub fn policy_warnings(&self, policy: &Policy) -> Vec<String> {
        let s = &self.squeeze;
        let mut warnings = Vec::new();
        if let Some(made_for) = policy.made_for() {
            if !made_for.is(s.speed_mm_s, &s.profile) {
                let cell = MadeFor {
                    speed_mm_s: s.speed_mm_s,
                    profile: s.profile,
                };
                warnings.push(format!(
                    "the policy was made for a squeeze at {made_for}; this cell squeezes at \
                     {cell}: check its ranges for features that depend on the speed"
                ));
            }
        }
        if s.early_decision && policy.decision().is_none() {
            warnings.push(
                "the cell decides early (squeeze.early_decision) but the policy has no \
                 `decision:`: every squeeze runs to its end"
                    .to_string(),
            );
        }
        warnings
    }
}

/// Squeeze parameters sent to the gripper, and how the device node runs the squeeze.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqueezeParams {
    pub speed_mm_s: f64,
    pub target_strain: f64,
    pub force_limit_n: f64,
    /// `speed_changes:` (none: the constant-speed squeeze of the study).
    pub profile: SqueezeProfile,
    /// `lift_while_squeezing:` the arm lifts the object as soon as the jaws hold it, while the
    /// squeeze measures (then it carries it straight to the bin).
    pub lift_while_squeezing: bool,
    /// `early_decision:` stop squeezing once the policy's answer is certain (the policy's
    /// `decision:` says how certain).
    pub early_decision: bool,
    /// `budget_s:` the compression ends once the squeeze has lasted this long (device time),
    /// beside the target strain and the force limit; none: no time budget.
    pub budget_s: Option<f64>,
}

/// Wall-clock timeouts of each phase (simulated time runs as fast as the machine allows, so a
/// dead or stalled process is detected on the wall clock).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timeouts {
    pub object_s: f64,
    pub pick_s: f64,
    pub squeeze_s: f64,
    pub estimate_s: f64,
    pub place_s: f64,
    pub node_start_s: f64,
}

/// A validated cell configuration.
#[derive(Clone, Debug)]
pub struct CellConfig {
    pub cell: String,
    pub arm: ArmModel,
    pub gripper: Gripper,
    pub policy: String,
    pub squeeze: SqueezeParams,
    pub base_from_pick: Isometry3<f64>,
    pub approach_height_m: f64,
    /// `poses.blend_radius_m`: the carry to the bin leaves the lift once the TCP is this close
    /// to the lift's top, m (0, the default: the arm stops at the top first).
    pub blend_radius_m: f64,
    /// Bin name → TCP pose over the bin; always holds `reject`.
    pub base_from_bins: BTreeMap<String, Isometry3<f64>>,
    pub timeouts: Timeouts,
    pub service_prefix: String,
    /// The journal the config names (resolved), if it names one.
    pub journal: Option<String>,
    /// The output folder the config names (resolved), if it names one.
    pub out_dir: Option<String>,
    /// How the devices are reached: `None`, the in-process simulator.
    pub drivers: Option<Drivers>,
}

impl CellConfig {
    /// Parses and validates a config; `file` names it in errors.
    pub fn from_yaml_str(text: &str, file: &str) -> Result<CellConfig, ConfigError> {
        let raw: CellFile = parse_yaml(text, file, "a cell config (cell, arm, gripper, ...)")?;
        let at = |loc: &serde_saphyr::Location, message: String| ConfigError {
            file: file.to_string(),
            line: loc.line(),
            column: loc.column(),
            message,
        };
        let arm = ArmModel::from_name(&raw.arm.value).map_err(|_| {
            at(
                &raw.arm.referenced,
                format!(
                    "arm: unknown arm '{}' (kinova_gen3, ur10)",
                    robots::text::excerpt(&raw.arm.value)
                ),
            )
        })?;
        let gripper =
            Gripper::parse(&raw.gripper.value).map_err(|m| at(&raw.gripper.referenced, m))?;
        if !gripper.mounts_on(arm) {
            return Err(at(
                &raw.gripper.referenced,
                format!(
                    "gripper: {} is mounted on the {}, not the {}",
                    gripper.name(),
                    gripper.arm().name(),
                    arm.name()
                ),
            ));
        }
        let drivers = match &raw.drivers {
            Some(d) => Some(d.validate(arm, gripper, &at)?),
            None => None,
        };
        // The names must make valid iceoryx2 service names: the IPC layer's rules decide.
        let ipc = |prefix: &str, cell: &str| IpcConfig::with_prefix(prefix, cell, "arm");
        if let Err(e) = ipc(DEFAULT_PREFIX, &raw.cell.value) {
            return Err(at(&raw.cell.referenced, format!("cell: {e}")));
        }
        if let Err(e) = ipc(&raw.service_prefix.value, "cell") {
            return Err(at(
                &raw.service_prefix.referenced,
                format!("service_prefix: {e}"),
            ));
        }
        let within = |key: &str, v: &Spanned<f64>, range: &RangeInclusive<f64>, unit: &str| {
            if range.contains(&v.value) {
                Ok(v.value)
            } else {
                Err(at(
                    &v.referenced,
                    format!(
                        "{key}: must be in [{}, {}]{unit}, got {}",
                        range.start(),
                        range.end(),
                        v.value
                    ),
                ))
            }
        };
        let s = &raw.squeeze;
        let device = gripper.device();
        let speeds = device.speed_range_mm_s();
        let forces = device.force_limit_range_n();
        let profile = match &s.speed_changes {
            None => SqueezeProfile::CONSTANT,
            Some(list) => {
                let changes: Vec<SpeedChange> = list
                    .value
                    .iter()
                    .map(|c| SpeedChange {
                        at_strain: c.at_strain,
                        at_force_n: c.at_force_n,
                        not_before_strain: c.not_before_strain,
                        speed_mm_s: c.speed_mm_s,
                    })
                    .collect();
                let bad = |m: String| at(&list.referenced, format!("squeeze.speed_changes: {m}"));
                let profile = SqueezeProfile::with_changes(&changes).ok_or_else(|| {
                    bad(format!(
                        "at most {MAX_SPEED_CHANGES} changes, got {}",
                        changes.len()
                    ))
                })?;
                profile.validate("config").map_err(|e| bad(e.to_string()))?;
                profile
            }
        };
        let squeeze = SqueezeParams {
            speed_mm_s: within("squeeze.speed_mm_s", &s.speed_mm_s, &speeds, " mm/s")?,
            target_strain: within(
                "squeeze.target_strain",
                &s.target_strain,
                &TARGET_STRAIN_RANGE,
                "",
            )?,
            force_limit_n: within("squeeze.force_limit_n", &s.force_limit_n, &forces, " N")?,
            profile,
            lift_while_squeezing: s.lift_while_squeezing.as_ref().is_some_and(|l| l.value),
            early_decision: s.early_decision,
            budget_s: s
                .budget_s
                .as_ref()
                .map(|b| within("squeeze.budget_s", b, &SQUEEZE_BUDGET_RANGE_S, " s"))
                .transpose()?,
        };
        // The wire drivers' arm moves block until the arm is there: a lift started at the grip
        // would hold up the gripper's samples (and its stop conditions) until the lift is over.
        if let Some(lift) = s.lift_while_squeezing.as_ref().filter(|l| l.value) {
            if drivers.is_some() {
                return Err(at(
                    &lift.referenced,
                    "squeeze.lift_while_squeezing: the drivers' arm moves block until the arm \
                     is there, so the arm cannot lift while the gripper squeezes; only the \
                     simulated arm can (remove `drivers:` or this line)"
                        .to_string(),
                ));
            }
        }
        let t = &raw.timeouts;
        let timeout = |key: &str, v: &Spanned<f64>| within(key, v, &TIMEOUT_RANGE_S, " s");
        let timeouts = Timeouts {
            object_s: timeout("timeouts.object_s", &t.object_s)?,
            pick_s: timeout("timeouts.pick_s", &t.pick_s)?,
            squeeze_s: timeout("timeouts.squeeze_s", &t.squeeze_s)?,
            estimate_s: timeout("timeouts.estimate_s", &t.estimate_s)?,
            place_s: timeout("timeouts.place_s", &t.place_s)?,
            node_start_s: timeout("timeouts.node_start_s", &t.node_start_s)?,
        };
        let approach_height_m = within(
            "poses.approach_height_m",
            &raw.poses.approach_height_m,
            &APPROACH_HEIGHT_RANGE_M,
            " m",
        )?;
        // The lift is `approach_height_m` high: a larger radius would leave it at the grasp.
        let blend_radius_m = match &raw.poses.blend_radius_m {
            None => 0.0,
            Some(r) => within(
                "poses.blend_radius_m",
                r,
                &(0.0..=approach_height_m),
                " m (the lift's height at most)",
            )?,
        };
        let pose = |key: &str, p: &Spanned<PoseFile>| {
            to_isometry(&p.value).map_err(|m| at(&p.referenced, format!("{key}: {m}")))
        };
        let base_from_pick = pose("poses.pick", &raw.poses.pick)?;
        let mut base_from_bins = BTreeMap::new();
        for (name, p) in &raw.poses.bins.value {
            base_from_bins.insert(name.clone(), pose(&format!("poses.bins.{name}"), p)?);
        }
        if !base_from_bins.contains_key("reject") {
            return Err(at(
                &raw.poses.bins.referenced,
                "poses.bins: needs a 'reject' bin".to_string(),
            ));
        }
        let config = CellConfig {
            cell: raw.cell.value,
            arm,
            gripper,
            policy: crate::files::beside(file, &raw.policy),
            squeeze,
            base_from_pick,
            approach_height_m,
            blend_radius_m,
            base_from_bins,
            timeouts,
            service_prefix: raw.service_prefix.value,
            journal: raw.journal.map(|j| crate::files::beside(file, &j)),
            out_dir: raw.out_dir.map(|o| crate::files::beside(file, &o)),
            drivers,
        };
        let arm_chain = arm
            .load()
            .map_err(|e| at(&raw.arm.referenced, format!("arm: {e}")))?;
        if let Err(unreachable) = config.check_reachable(&arm_chain) {
            let name = unreachable.0;
            let loc = if name == "pick" || name == "approach" {
                raw.poses.pick.referenced
            } else {
                raw.poses
                    .bins
                    .value
                    .get(&name)
                    .map_or(raw.poses.bins.referenced, |p| p.referenced)
            };
            return Err(at(&loc, unreachable.1));
        }
        Ok(config)
    }

    /// The output folder of a run of cell `cell` (the config's, else `out/<cell>`) and its
    /// journal (the config's, else `journal.jsonl` in that folder).
    pub fn outputs(&self, cell: &str) -> (String, String) {
        let out = self
            .out_dir
            .clone()
            .unwrap_or_else(|| format!("out/{cell}"));
        let journal = self
            .journal
            .clone()
            .unwrap_or_else(|| format!("{out}/journal.jsonl"));
        (out, journal)
    }

    /// The named TCP poses the cell visits, in visiting order: approach, pick, then each bin
    /// (approach is `approach_height_m` above the pick pose, along base z).
    pub fn named_poses(&self) -> Vec<(String, Isometry3<f64>)> {
        let mut poses = vec![
            ("approach".to_string(), self.base_from_approach()),
            ("pick".to_string(), self.base_from_pick),
        ];
        poses.extend(self.places());
        poses
    }

    /// The bins as named places (what the simulated handling releases objects over).
    pub fn places(&self) -> Vec<(String, Isometry3<f64>)> {
        self.base_from_bins
            .iter()
            .map(|(name, pose)| (name.clone(), *pose))
            .collect()
    }

    /// The pose above the pick pose.
    pub fn base_from_approach(&self) -> Isometry3<f64> {
        let mut approach = self.base_from_pick;
        approach.translation.vector.z += self.approach_height_m;
        approach
    }

    /// Checks every pose by IK from the arm's home; on failure, the pose name and the message.
    fn check_reachable(&self, arm: &Arm) -> Result<(), (String, String)> {
        let poses = self.named_poses();
        // Each pose is solved from home, as the cell may come to any bin from the pick pose.
        for (name, pose) in &poses {
            if let Err(e) = check_reachable(arm, &[(name.as_str(), *pose)], arm.home_rad()) {
                return Err((name.clone(), format!("poses.{name}: {e}")));
            }
        }
        Ok(())
    }
}

fn to_isometry(pose: &PoseFile) -> Result<Isometry3<f64>, String> {
    let [x, y, z] = pose.position_m;
    let [w, qx, qy, qz] = pose.quat_wxyz;
    if !pose.position_m.iter().all(|v| POSITION_RANGE_M.contains(v)) {
        return Err(format!(
            "position_m must be finite, each in [{}, {}] m",
            POSITION_RANGE_M.start(),
            POSITION_RANGE_M.end()
        ));
    }
    if !pose.quat_wxyz.iter().all(|v| v.is_finite()) {
        return Err("quat_wxyz must be finite".to_string());
    }
    let norm = (w * w + qx * qx + qy * qy + qz * qz).sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(format!(
            "quat_wxyz must be a unit quaternion (norm {norm:.4})"
        ));
    }
    let rotation = UnitQuaternion::from_quaternion(Quaternion::new(w, qx, qy, qz));
    Ok(Isometry3::from_parts(Translation3::new(x, y, z), rotation))
}

/// A serde-saphyr error as a [`ConfigError`] of `file` (line and column at least 1, the
/// message without its snippet and clipped: [`robots::text::yaml_error`]).
pub fn yaml_error(file: &str, error: &serde_saphyr::Error) -> ConfigError {
    let parts = robots::text::yaml_error(error);
    ConfigError {
        file: file.to_string(),
        line: parts.line,
        column: parts.column,
        message: parts.message,
    }
}

/// Parses the YAML `text` of `file` into `T`; an empty file (only comments, or nothing) is an
/// error at line 1 saying it is empty and that it should hold `expected`.
pub fn parse_yaml<T: DeserializeOwned>(
    text: &str,
    file: &str,
    expected: &str,
) -> Result<T, ConfigError> {
    if robots::text::is_blank_yaml(text) {
        return Err(ConfigError {
            file: file.to_string(),
            line: 1,
            column: 1,
            message: format!("the file is empty: expected {expected}"),
        });
    }
    serde_saphyr::from_str(text).map_err(|e| yaml_error(file, &e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::TestCaseError;
    use robots::text::fuzz::{any_text, check_clear, mutations_of};

    const GEN3: &str = include_str!("../../config/cell.yaml");
    const UR10: &str = include_str!("../../config/cell_ur10.yaml");
    const UR10_FT300: &str = include_str!("../../config/cell_ur10_ft300.yaml");
    const FAST: &str = include_str!("../../config/cell_fast.yaml");
    const FAST_POLICY: &str = include_str!("../../policies/recycling_fast.yaml");
    const POLICY: &str = include_str!("../../policies/recycling.yaml");

    #[test]
    fn the_fast_config_loads_with_its_profile_and_fits_its_policy() {
        let fast = CellConfig::from_yaml_str(FAST, "config/cell_fast.yaml").unwrap();
        let s = fast.squeeze;
        assert_eq!(s.speed_mm_s, 131.33);
        let change = s.profile.changes().next().unwrap();
        assert_eq!(
            (
                change.at_strain,
                change.at_force_n,
                change.not_before_strain,
                change.speed_mm_s
            ),
            (None, Some(32.0), Some(0.08), 40.0)
        );
        assert!(s.lift_while_squeezing && s.early_decision);
        assert_eq!(fast.blend_radius_m, 0.05);
        assert_eq!(fast.policy, "policies/recycling_fast.yaml");
        let policy = Policy::from_yaml_str(FAST_POLICY).unwrap();
        assert_eq!(fast.policy_warnings(&policy), Vec::<String>::new());
        // The study's cell with the fast policy: made for another squeeze.
        let gen3 = CellConfig::from_yaml_str(GEN3, "config/cell.yaml").unwrap();
        let warnings = gen3.policy_warnings(&policy);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0].contains("131.33 mm/s, then 40 mm/s from 32 N (not before strain 0.08)"),
            "{warnings:?}"
        );
        assert!(warnings[0].contains("1.6 mm/s"), "{warnings:?}");
        // The fast cell with the default policy: no `decision:` for its early decision.
        let default = Policy::from_yaml_str(POLICY).unwrap();
        let warnings = fast.policy_warnings(&default);
        assert!(warnings[0].contains("decision"), "{warnings:?}");
    }

    #[test]
    fn bad_speed_changes_name_their_line() {
        let change = "{at_force_n: 32, not_before_strain: 0.08, speed_mm_s: 40}";
        let bad = replace(FAST, change, "{not_before_strain: 0.08, speed_mm_s: 40}");
        let err = CellConfig::from_yaml_str(&bad, "fast.yaml").unwrap_err();
        assert!(err.message.contains("a strain or a force"), "{err}");
        assert_eq!(err.line, line_of(&bad, "{not_before_strain: 0.08"), "{err}");
        let bad = replace(FAST, "not_before_strain: 0.08", "not_before_strain: 1.5");
        let err = CellConfig::from_yaml_str(&bad, "fast.yaml").unwrap_err();
        assert!(err.message.contains("not_before_strain"), "{err}");
        assert_eq!(err.line, line_of(&bad, "not_before_strain: 1.5"), "{err}");
        let bad = replace(FAST, "at_force_n: 32", "at_force: 32");
        let err = CellConfig::from_yaml_str(&bad, "fast.yaml").unwrap_err();
        assert!(err.to_string().contains("at_force"), "{err}");
    }
    const WIRE: [(&str, &str); 4] = [
        (
            "config/cell_gen3_2f85_wire.yaml",
            include_str!("../../config/cell_gen3_2f85_wire.yaml"),
        ),
        (
            "config/cell_ur10_2f85_wire.yaml",
            include_str!("../../config/cell_ur10_2f85_wire.yaml"),
        ),
        (
            "config/cell_ur10_rg6_wire.yaml",
            include_str!("../../config/cell_ur10_rg6_wire.yaml"),
        ),
        (
            "config/cell_ur10_ft300_wire.yaml",
            include_str!("../../config/cell_ur10_ft300_wire.yaml"),
        ),
    ];

    #[test]
    fn shipped_configs_load_and_are_reachable() {
        let gen3 = CellConfig::from_yaml_str(GEN3, "config/cell.yaml").unwrap();
        assert_eq!(gen3.arm, ArmModel::KinovaGen3);
        assert_eq!(gen3.gripper, Gripper::Robotiq2F85);
        assert_eq!(gen3.squeeze.speed_mm_s, 1.6);
        for bin in ["paper", "plastic", "metal", "too_stiff", "reject"] {
            assert!(gen3.base_from_bins.contains_key(bin), "{bin}");
        }
        let ur10 = CellConfig::from_yaml_str(UR10, "config/cell_ur10.yaml").unwrap();
        assert_eq!(ur10.arm, ArmModel::Ur10);
        assert_eq!(ur10.gripper, Gripper::OnRobotRg6);
        let ft300 = CellConfig::from_yaml_str(UR10_FT300, "config/cell_ur10_ft300.yaml").unwrap();
        assert_eq!(
            (ft300.arm, ft300.gripper),
            (ArmModel::Ur10, Gripper::RobotiqFt300)
        );
        for config in [&gen3, &ur10, &ft300] {
            assert_eq!(config.drivers, None, "the simulator by default");
        }
    }

    #[test]
    fn shipped_wire_configs_load_on_loopback_and_distinct_addresses() {
        use std::net::{IpAddr, Ipv4Addr};
        let mut seen = std::collections::BTreeSet::new();
        let mut cells = std::collections::BTreeSet::new();
        for (file, text) in WIRE {
            let c = CellConfig::from_yaml_str(text, file).unwrap_or_else(|e| panic!("{e}"));
            let d = c.drivers.as_ref().expect(file);
            assert!(d.time_scale > 1.0, "{file}: the twins run faster");
            for link in [&d.arm, &d.gripper, &d.conveyor] {
                let addr = link.addr().expect(file);
                // 127.0.0.2 and up: never another address, never the usual 127.0.0.1.
                let IpAddr::V4(ip) = addr.ip() else {
                    panic!("{file}: {addr}")
                };
                assert!(
                    ip.is_loopback() && ip > Ipv4Addr::new(127, 0, 0, 1),
                    "{file}"
                );
                // Each test runs one config's twins: no two configs share an address.
                assert!(seen.insert(addr), "{file}: {addr} is used twice");
            }
            assert!(cells.insert(c.cell.clone()), "{file}: cell {}", c.cell);
        }
        let ur10_2f85 = CellConfig::from_yaml_str(WIRE[1].1, WIRE[1].0).unwrap();
        assert_eq!(
            (ur10_2f85.arm, ur10_2f85.gripper),
            (ArmModel::Ur10, Gripper::Robotiq2F85)
        );
        let d = ur10_2f85.drivers.unwrap();
        assert!(d.power_on);
        assert_eq!(d.generation, wire::ur::twin::Generation::ESeries);
        assert_eq!(
            d.gripper,
            Link::RtuOverTcp {
                addr: "127.0.0.5:54321".parse().unwrap(),
                unit: 9
            }
        );
    }

    /// A wire config with its `drivers:` section replaced by `drivers` (indented lines).
    fn with_drivers(drivers: &str) -> String {
        let text = WIRE[0].1;
        let start = text.find("\ndrivers:\n").unwrap() + 1;
        let end = start + text[start..].find("\n\n").unwrap();
        format!("{}drivers:\n{drivers}{}", &text[..start], &text[end..])
    }

    fn wire_error(drivers: &str) -> (String, ConfigError) {
        let text = with_drivers(drivers);
        let err = CellConfig::from_yaml_str(&text, "w.yaml").unwrap_err();
        (text, err)
    }

    const GOOD_DRIVERS: &str = "  time_scale: 10\n  arm: {tcp: {host: 127.0.0.2, port: 1502}}\n  \
        gripper: {rtu_over_tcp: {host: 127.0.0.3}}\n  conveyor: {tcp: {host: 127.0.0.4}}\n";

    #[test]
    fn a_wire_cell_cannot_lift_while_squeezing() {
        let text = WIRE[0].1;
        let at = text.find("\n  force_limit_n:").unwrap() + 1;
        let end = at + text[at..].find('\n').unwrap() + 1;
        let with = format!(
            "{}  lift_while_squeezing: true\n{}",
            &text[..end],
            &text[end..]
        );
        let err = CellConfig::from_yaml_str(&with, "w.yaml").unwrap_err();
        assert_eq!(
            err.line,
            line_of(&with, "lift_while_squeezing: true"),
            "{err}"
        );
        assert!(
            err.message.contains("squeeze.lift_while_squeezing") && err.message.contains("drivers"),
            "{err}"
        );
        // Stated false it is fine.
        let with = with.replace("lift_while_squeezing: true", "lift_while_squeezing: false");
        assert!(CellConfig::from_yaml_str(&with, "w.yaml").is_ok());
    }

    #[test]
    fn a_drivers_section_is_checked_per_device() {
        let ok = CellConfig::from_yaml_str(&with_drivers(GOOD_DRIVERS), "w.yaml").unwrap();
        let d = ok.drivers.unwrap();
        // Defaults: the 2F-85's tool relay port and slave 9, the PLC's port 502 and unit 1.
        assert_eq!(d.gripper.addr().unwrap().port(), 54321);
        assert_eq!(d.gripper.unit(), 9);
        assert_eq!(d.conveyor.addr().unwrap().port(), 502);
        assert_eq!(d.conveyor.unit(), 1);
        assert!(!d.power_on);
        for (bad, line_has, says) in [
            (
                GOOD_DRIVERS.replace("rtu_over_tcp: {host: 127.0.0.3}", "tcp: {host: 127.0.0.3}"),
                "gripper",
                "the robotiq_2f85 is reached by rtu_over_tcp or serial",
            ),
            (
                GOOD_DRIVERS.replace("host: 127.0.0.4", "host: plc.local"),
                "conveyor",
                "not an IP address",
            ),
            (
                GOOD_DRIVERS.replace("127.0.0.4", "192.168.1.20"),
                "conveyor",
                "not on loopback",
            ),
            (
                GOOD_DRIVERS.replace("host: 127.0.0.4", "host: 127.0.0.2, port: 1502"),
                "conveyor",
                "already the arm's",
            ),
            (
                GOOD_DRIVERS.replace(
                    "{host: 127.0.0.3}",
                    "{host: 127.0.0.3}, serial: {path: /dev/ttyUSB0}",
                ),
                "gripper",
                "exactly one link",
            ),
            (
                GOOD_DRIVERS.replace("port: 1502}}", "port: 1502}, power_on: true}"),
                "arm",
                "the UR10's",
            ),
            (
                GOOD_DRIVERS.replace("time_scale: 10", "time_scale: -1"),
                "time_scale",
                "positive",
            ),
            (
                GOOD_DRIVERS.replace("{host: 127.0.0.4}", "{host: 127.0.0.4, slave: 3}"),
                "conveyor",
                "slave",
            ),
        ] {
            let (text, err) = wire_error(&bad);
            assert!(err.message.contains(says), "{err}");
            assert_eq!(err.file, "w.yaml");
            let line = text.lines().nth(err.line as usize - 1).unwrap_or("");
            assert!(line.contains(line_has), "{err} at '{line}'");
            assert!(err.column > 0, "{err}");
        }
    }

    #[test]
    fn serial_links_speak_the_devices_baud_and_need_time_scale_1() {
        let serial = GOOD_DRIVERS.replace(
            "rtu_over_tcp: {host: 127.0.0.3}",
            "serial: {path: /dev/ttyUSB0, baud: 115200}",
        );
        let (_, err) = wire_error(&serial);
        assert!(err.message.contains("not on loopback"), "{err}");
        let ok = CellConfig::from_yaml_str(
            &with_drivers(&serial.replace("time_scale: 10", "time_scale: 1")),
            "w.yaml",
        )
        .unwrap();
        assert_eq!(
            ok.drivers.unwrap().gripper,
            Link::Serial {
                path: "/dev/ttyUSB0".into(),
                unit: 9
            }
        );
        let (_, err) = wire_error(&serial.replace("115200", "19200"));
        assert!(err.message.contains("speaks 115200"), "{err}");
    }

    #[test]
    fn the_ur10_takes_only_a_host_and_its_ports_are_its_own() {
        let text = WIRE[1].1.replace(
            "{tcp: {host: 127.0.0.5}, power_on",
            "{tcp: {host: 127.0.0.5, port: 30004}, power_on",
        );
        let err = CellConfig::from_yaml_str(&text, "u.yaml").unwrap_err();
        assert!(err.message.contains("standard ports"), "{err}");
        let text = WIRE[1].1.replace(
            "host: 127.0.0.6, port: 1502",
            "host: 127.0.0.5, port: 30002",
        );
        let err = CellConfig::from_yaml_str(&text, "u.yaml").unwrap_err();
        assert!(err.message.contains("already the arm's"), "{err}");
        let text = WIRE[1].1.replace("generation: e_series", "generation: cb2");
        let err = CellConfig::from_yaml_str(&text, "u.yaml").unwrap_err();
        assert!(err.message.contains("cb3, e_series"), "{err}");
    }

    fn replace(text: &str, from: &str, to: &str) -> String {
        assert!(text.contains(from), "{from}");
        text.replacen(from, to, 1)
    }

    fn line_of(text: &str, needle: &str) -> u64 {
        text.lines().position(|l| l.contains(needle)).unwrap() as u64 + 1
    }

    #[test]
    fn unknown_key_names_line_and_column() {
        let bad = replace(
            GEN3,
            "  target_strain:",
            "  target_stain: 0.5\n  target_strain:",
        );
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert_eq!(err.line, line_of(&bad, "target_stain"), "{err}");
        assert!(err.message.contains("target_stain"), "{err}");
        assert!(err.to_string().starts_with("cell.yaml:"), "{err}");
    }

    #[test]
    fn bad_values_name_their_line() {
        let bad = replace(GEN3, "speed_mm_s: 1.6", "speed_mm_s: -1.6");
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert_eq!(err.line, line_of(&bad, "speed_mm_s"), "{err}");
        assert!(
            err.message.contains("must be in [1.6, 131.33] mm/s"),
            "{err}"
        );

        let bad = replace(GEN3, "gripper: robotiq_2f85", "gripper: onrobot_rg6");
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert!(err.message.contains("mounted on the ur10"), "{err}");

        let bad = replace(GEN3, "speed_mm_s: 1.6", "speed_mm_s: fast");
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert_eq!(err.line, line_of(&bad, "speed_mm_s"), "{err}");
    }

    #[test]
    fn names_follow_the_ipc_naming_rules() {
        let bad = replace(GEN3, "cell: line1", "cell: line_1");
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert_eq!(err.line, line_of(&bad, "cell: line_1"), "{err}");
        assert!(err.message.starts_with("cell:"), "{err}");
        let bad = replace(
            GEN3,
            "service_prefix: sortcell",
            "service_prefix: sort/cell",
        );
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert!(err.message.starts_with("service_prefix:"), "{err}");
    }

    #[test]
    fn a_bin_out_of_reach_is_refused_at_load() {
        let metal_line = line_of(GEN3, "    metal:");
        let mut lines: Vec<String> = GEN3.lines().map(str::to_string).collect();
        // The metal bin moves 5 m away: no arm of this cell reaches it.
        lines[metal_line as usize - 1] =
            "    metal: {position_m: [5.0, 0.0, 0.2], quat_wxyz: [0.0, 1.0, 0.0, 0.0]}".to_string();
        let bad = lines.join("\n");
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert!(
            err.message.contains("metal") && err.message.contains("unreachable"),
            "{err}"
        );
        assert_eq!(err.line, metal_line, "{err}");
    }

    #[test]
    fn a_config_without_reject_bin_is_refused() {
        let reject_line = line_of(GEN3, "    reject:");
        let lines: Vec<&str> = GEN3
            .lines()
            .enumerate()
            .filter(|(i, _)| *i as u64 + 1 != reject_line)
            .map(|(_, l)| l)
            .collect();
        let err = CellConfig::from_yaml_str(&lines.join("\n"), "cell.yaml").unwrap_err();
        assert!(err.message.contains("reject"), "{err}");
    }

    #[test]
    fn every_number_is_range_checked_with_its_line_and_range() {
        for (from, to, range) in [
            ("speed_mm_s: 1.6", "speed_mm_s: 1e-6", "[1.6, 131.33] mm/s"),
            ("speed_mm_s: 1.6", "speed_mm_s: 1e300", "[1.6, 131.33] mm/s"),
            (
                "speed_mm_s: 1.6",
                "speed_mm_s: 4294967296",
                "[1.6, 131.33] mm/s",
            ),
            // The 2F-85 reads up to 63.2 N.
            ("force_limit_n: 50", "force_limit_n: 500", "N, got 500"),
            ("target_strain: 0.8", "target_strain: 1.0", "[0.01, 0.95]"),
            ("node_start_s: 10", "node_start_s: 1e308", "[0.01, 3600] s"),
            ("node_start_s: 10", "node_start_s: 1.8e19", "[0.01, 3600] s"),
            ("pick_s: 5", "pick_s: 1.8e19", "[0.01, 3600] s"),
            ("object_s: 10", "object_s: 0", "[0.01, 3600] s"),
            (
                "approach_height_m: 0.15",
                "approach_height_m: 1e9",
                "[0.01, 1] m",
            ),
        ] {
            let bad = replace(GEN3, from, to);
            let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
            let key = to.split(':').next().unwrap();
            assert_eq!(err.line, line_of(&bad, to), "{to}: {err}");
            assert!(
                err.message.contains(key) && err.message.contains(range),
                "{to}: {err}"
            );
        }
        // The time budget, where a config states one.
        let budget = replace(
            GEN3,
            "force_limit_n: 50",
            "force_limit_n: 50\n  budget_s: 1e-3",
        );
        let err = CellConfig::from_yaml_str(&budget, "cell.yaml").unwrap_err();
        assert_eq!(err.line, line_of(&budget, "budget_s: 1e-3"), "{err}");
        assert!(
            err.message.contains("squeeze.budget_s") && err.message.contains("[0.05, 600] s"),
            "{err}"
        );
        let budget = replace(
            GEN3,
            "force_limit_n: 50",
            "force_limit_n: 50\n  budget_s: 30",
        );
        let config = CellConfig::from_yaml_str(&budget, "cell.yaml").unwrap();
        assert_eq!(config.squeeze.budget_s, Some(30.0));
        // The blend radius: none by default, at most the lift's height (0.15 m here).
        assert_eq!(config.blend_radius_m, 0.0);
        for (radius, ok) in [("0.15", true), ("0.2", false), ("-0.01", false)] {
            let with = replace(
                GEN3,
                "approach_height_m: 0.15",
                &format!("approach_height_m: 0.15\n  blend_radius_m: {radius}"),
            );
            match CellConfig::from_yaml_str(&with, "cell.yaml") {
                Ok(c) => assert!(ok && c.blend_radius_m == 0.15, "{radius}"),
                Err(err) => {
                    assert!(!ok, "{radius}: {err}");
                    let at = format!("blend_radius_m: {radius}");
                    assert_eq!(err.line, line_of(&with, &at), "{err}");
                    assert!(
                        err.message.contains("poses.blend_radius_m")
                            && err.message.contains("[0, 0.15] m"),
                        "{err}"
                    );
                }
            }
        }
        let bad = replace(GEN3, "[0.45, 0.0, 0.10]", "[1e300, 0.0, 0.10]");
        let err = CellConfig::from_yaml_str(&bad, "cell.yaml").unwrap_err();
        assert!(err.message.contains("[-5, 5] m"), "{err}");
        // The UR10's devices have their own ranges: 250 N is fine for the FT300.
        let ft300 = replace(UR10_FT300, "force_limit_n: 250", "force_limit_n: 301");
        let err = CellConfig::from_yaml_str(&ft300, "ft300.yaml").unwrap_err();
        assert!(err.message.contains("[1, 300] N"), "{err}");
    }

    #[test]
    fn an_empty_file_says_so_at_line_one() {
        for text in ["", "# nothing here\n", "\n\n"] {
            let err = CellConfig::from_yaml_str(text, "cell.yaml").unwrap_err();
            assert_eq!((err.line, err.column), (1, 1), "{err}");
            assert!(
                err.to_string()
                    .starts_with("cell.yaml:1:1: the file is empty"),
                "{err}"
            );
        }
    }

    /// A refused config names the file, a line and column (at least 1) and a short message.
    fn assert_clear(result: Result<CellConfig, ConfigError>) -> Result<(), TestCaseError> {
        if let Err(e) = result {
            prop_assert!(e.file == "cell.yaml", "{}", e);
            check_clear(Some((e.line, e.column)), &e.message)?;
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Arbitrary bytes (as text) never panic the config parser.
        #[test]
        fn arbitrary_text_gives_a_clear_error(text in any_text(300)) {
            assert_clear(CellConfig::from_yaml_str(&text, "cell.yaml"))?;
        }

        /// The shipped config with characters replaced, inserted or cut never panics it.
        #[test]
        fn mutated_configs_give_a_clear_error(text in mutations_of(GEN3, 4)) {
            assert_clear(CellConfig::from_yaml_str(&text, "cell.yaml"))?;
        }
    }
}

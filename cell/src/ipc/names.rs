//! Naming of a cell's iceoryx2 services and nodes.
//!
//! - [`IpcConfig`]: which cell and arm a process belongs to; validated names.
//! - [`Topic`]: the six pub-sub topics; [`IpcConfig::service_name`] gives
//!   `sortcell/<cell>/<arm>/<topic>` and [`IpcConfig::ready_name`] its event service
//!   `sortcell/<cell>/<arm>/<topic>/ready`.
//! - [`NodeKind`]: the three processes (driver, estimator, orchestrator), their node names and
//!   their wire code in [`Heartbeat::node`](super::Heartbeat::node).
//!
//! The cell name also selects the iceoryx2 prefix and root directory (see [`super::node`]), so
//! two cells (or two test runs) on one host never see, nor clean up, each other's resources.

use std::sync::atomic::{AtomicU32, Ordering};

use super::IpcError;

/// Longest cell or arm name accepted (keeps shared-memory file names well under `NAME_MAX`).
pub const MAX_NAME_LEN: usize = 32;

/// Which cell and arm a process serves; every service and node name derives from it.
///
/// `cell`: 1..=32 characters of `[A-Za-z0-9-]` (no `_`: the cell name is embedded in the
/// iceoryx2 file prefix `sc_<cell>_`, and excluding `_` makes no cell's prefix a prefix of
/// another's). `arm` and `prefix` (the first segment of every service name, `sortcell` unless
/// the cell config says otherwise): 1..=32 characters of `[A-Za-z0-9_-]`. Functions that use the names
/// validate them and return [`IpcError::InvalidName`]; [`IpcConfig::new`] validates up front.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct IpcConfig {
    /// The cell (one host may run several): `line1`.
    pub cell: String,
    /// The arm within the cell: `gen3`, `ur10`.
    pub arm: String,
    /// First segment of the service names: `sortcell`.
    pub prefix: String,
    /// The run every message sent is stamped with, and the only run received (0: any).
    pub run_id: u32,
}

/// The default service prefix.
pub const DEFAULT_PREFIX: &str = "sortcell";

/// The pub-sub topics of a cell; each has a paired event service `<topic>/ready`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Topic {
    /// [`GripperSample`](super::GripperSample), driver → estimator (and recorders); lossless.
    GripperSamples,
    /// [`EstimateMsg`](super::EstimateMsg), estimator → orchestrator; lossless.
    Estimates,
    /// [`SkillCommand`](super::SkillCommand), orchestrator → driver; lossless.
    Commands,
    /// [`SkillResult`](super::SkillResult), driver → orchestrator; lossless.
    Results,
    /// [`Heartbeat`](super::Heartbeat), every process → orchestrator; latest wins (overflow).
    Heartbeat,
    /// [`SqueezeVerdict`](super::SqueezeVerdict), orchestrator → driver during a squeeze;
    /// lossless.
    Verdicts,
}

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 6] = [
        Topic::GripperSamples,
        Topic::Estimates,
        Topic::Commands,
        Topic::Results,
        Topic::Heartbeat,
        Topic::Verdicts,
    ];

    /// The last segment of the service name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::GripperSamples => "gripper_samples",
            Topic::Estimates => "estimates",
            Topic::Commands => "commands",
            Topic::Results => "results",
            Topic::Heartbeat => "heartbeat",
            Topic::Verdicts => "verdicts",
        }
    }
}

/// The processes of a cell. The discriminant is the wire code in `Heartbeat::node`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum NodeKind {
    /// Simulated (later real) arm, gripper and conveyor.
    Driver = 0,
    /// Online material estimator on the sample stream.
    Estimator = 1,
    /// The state machine inside the `sortcell run` supervisor.
    Orchestrator = 2,
}

impl NodeKind {
    /// Every process kind.
    pub const ALL: [NodeKind; 3] = [
        NodeKind::Driver,
        NodeKind::Estimator,
        NodeKind::Orchestrator,
    ];

    /// The iceoryx2 node name (`driver`, `estimator`, `orchestrator`).
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::Driver => "driver",
            NodeKind::Estimator => "estimator",
            NodeKind::Orchestrator => "orchestrator",
        }
    }

    /// The wire code (see `Heartbeat::node`).
    pub fn code(self) -> u32 {
        self as u32
    }

    /// Inverse of [`NodeKind::code`].
    pub fn from_code(code: u32) -> Option<NodeKind> {
        NodeKind::ALL.into_iter().find(|k| k.code() == code)
    }
}

impl IpcConfig {
    /// A validated config.
    pub fn new(cell: &str, arm: &str) -> Result<Self, IpcError> {
        IpcConfig::with_prefix(DEFAULT_PREFIX, cell, arm)
    }

    /// A validated config whose services are named `<prefix>/<cell>/<arm>/<topic>`.
    pub fn with_prefix(prefix: &str, cell: &str, arm: &str) -> Result<Self, IpcError> {
        let config = IpcConfig {
            cell: cell.to_owned(),
            arm: arm.to_owned(),
            prefix: prefix.to_owned(),
            run_id: 0,
        };
        config.validate()?;
        Ok(config)
    }

    /// A config with a cell name unique to this process and call: `<base>-<pid>-<n>` (base cut
    /// to 12 characters). For tests and benchmarks that must not meet any other run.
    pub fn unique(base: &str, arm: &str) -> Result<Self, IpcError> {
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let base: String = base.chars().take(12).collect();
        IpcConfig::new(&format!("{base}-{}-{n}", std::process::id()), arm)
    }

    /// The same cell, for messages of run `run_id` only.
    #[must_use]
    pub fn for_run(mut self, run_id: u32) -> Self {
        self.run_id = run_id;
        self
    }

    /// Checks both names (see the type's doc for the rules).
    pub fn validate(&self) -> Result<(), IpcError> {
        check_name("cell name", &self.cell, |c| {
            c.is_ascii_alphanumeric() || c == '-'
        })?;
        let word = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_';
        check_name("arm name", &self.arm, word)?;
        check_name("service prefix", &self.prefix, word)
    }

    /// `<prefix>/<cell>/<arm>/<topic>` (`sortcell/line1/gen3/gripper_samples`).
    pub fn service_name(&self, topic: Topic) -> Result<String, IpcError> {
        self.validate()?;
        Ok(format!(
            "{}/{}/{}/{}",
            self.prefix,
            self.cell,
            self.arm,
            topic.name()
        ))
    }

    /// `<prefix>/<cell>/<arm>/<topic>/ready`: the event service paired with `topic`.
    pub fn ready_name(&self, topic: Topic) -> Result<String, IpcError> {
        Ok(format!("{}/ready", self.service_name(topic)?))
    }
}

fn check_name(
    what: &'static str,
    value: &str,
    allowed: impl Fn(char) -> bool,
) -> Result<(), IpcError> {
    let reason = if value.is_empty() {
        Some("is empty")
    } else if value.len() > MAX_NAME_LEN {
        Some("is longer than 32 characters")
    } else if !value.chars().all(allowed) {
        Some("has a character outside the allowed set")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(IpcError::InvalidName {
            what,
            value: value.to_owned(),
            reason,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn service_names_follow_the_scheme() {
        let cfg = IpcConfig::new("line1", "gen3").unwrap();
        assert_eq!(
            cfg.service_name(Topic::GripperSamples).unwrap(),
            "sortcell/line1/gen3/gripper_samples"
        );
        assert_eq!(
            cfg.ready_name(Topic::Results).unwrap(),
            "sortcell/line1/gen3/results/ready"
        );
    }

    #[test]
    fn bad_names_are_rejected_with_the_field() {
        for (cell, arm, field) in [
            ("", "gen3", "cell name"),
            ("line_1", "gen3", "cell name"),
            ("line/1", "gen3", "cell name"),
            (&"x".repeat(33) as &str, "gen3", "cell name"),
            ("line1", "", "arm name"),
            ("line1", "ge n3", "arm name"),
        ] {
            match IpcConfig::new(cell, arm) {
                Err(IpcError::InvalidName { what, .. }) => {
                    assert_eq!(what, field, "{cell:?}/{arm:?}")
                }
                other => panic!("{cell:?}/{arm:?}: expected InvalidName, got {other:?}"),
            }
        }
        assert!(IpcConfig::new("line-1", "ur10_rg6").is_ok());
    }

    #[test]
    fn unique_configs_differ_and_are_valid() {
        let a = IpcConfig::unique("a-very-long-test-base-name", "gen3").unwrap();
        let b = IpcConfig::unique("a-very-long-test-base-name", "gen3").unwrap();
        assert_ne!(a.cell, b.cell);
        assert!(a.cell.len() <= MAX_NAME_LEN);
    }

    #[test]
    fn node_kind_codes_round_trip() {
        for kind in NodeKind::ALL {
            assert_eq!(NodeKind::from_code(kind.code()), Some(kind));
        }
        assert_eq!(NodeKind::from_code(3), None);
    }
}

//! The payload types every process of a cell exchanges, defined once, with their wire layout.
//!
//! - [`GripperSample`] (`gripper_samples`): one squeeze as `begin`, samples, `end` (or `abort`).
//! - [`EstimateMsg`] (`estimates`): running, provisional and final material estimates.
//! - [`SqueezeVerdict`] (`verdicts`): the early decision's answer to a provisional estimate.
//! - [`SkillCommand`] (`commands`) / [`SkillResult`] (`results`): orchestrator ↔ driver.
//! - [`Heartbeat`] (`heartbeat`): liveness of each process.
//! - [`Message`]: ties each type to its [`Topic`]; small wire enums ([`SampleKind`],
//!   [`EstimateKind`], [`EstimateStatus`], [`CommandKind`], [`ResultStatus`]) decode the `u32`
//!   code fields.
//!
//! # Wire rules (for C++/Python iceoryx2 clients)
//! All types are `#[repr(C)]`, 8-byte aligned, little-endian on this host, no pointers. Offsets
//! and sizes are given in bytes in each type's doc and checked by a test. Enumerations are `u32`
//! codes; unknown codes must be treated as errors. `f64` fields use **NaN for "absent/unknown"**.
//! Padding fields (`_pad`) are written as 0.
//!
//! Strings are iceoryx2 `StaticString<N>` (layout-compatible with the iceoryx2 C++
//! `iox2::bb::StaticString<N>`): `data: [u8; N]` at +0, a NUL terminator byte at +N, then
//! `len: u64` at the next multiple of 8; size `round_up(N + 1, 8) + 8`, alignment 8. Only ASCII
//! (1..=127) bytes are allowed; the constructors here replace other characters by `?` and
//! truncate to `N` bytes.
//!
//! The iceoryx2 type name of each type is `sortcell::vN::<Type>` (see each type); bump `N` when
//! a layout changes so that a stale service of the old layout is reported as incompatible, not
//! misread.
//!
//! Every message carries `run_id`, the identity of the `sortcell run` that sent it (or whose
//! supervisor started the sender): receivers drop messages of another run.
//!
//! The payloads carry only what a real cell exchanges: no simulation ground truth and no
//! fault-injection flags (scenario faults are decorators of the devices, see `crate::fault`).

use std::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_container::string::{StaticString, String as _};
use robots::device::{Device, RawSample};
use skills::estimate::HcErrors;
use skills::policy::{Feature, FeatureSource};

use super::names::{NodeKind, Topic};

/// A payload type and the topic it travels on.
pub trait Message: Debug + Copy + ZeroCopySend + Send + 'static {
    /// The topic (and so the service name) of this type.
    const TOPIC: Topic;
    /// The run that sent it.
    fn run_id(&self) -> u32;
    /// Stamps the run that sends it.
    fn set_run_id(&mut self, run_id: u32);
}

macro_rules! message {
    ($t:ty, $topic:expr) => {
        impl Message for $t {
            const TOPIC: Topic = $topic;
            fn run_id(&self) -> u32 {
                self.run_id
            }
            fn set_run_id(&mut self, run_id: u32) {
                self.run_id = run_id;
            }
        }
    };
}

/// `Some(v)` unless `v` is NaN (the wire's "absent").
pub fn present(v: f64) -> Option<f64> {
    if v.is_nan() {
        None
    } else {
        Some(v)
    }
}

/// A `StaticString<N>` from any text: non-ASCII and NUL characters become `?`, the result is
/// cut to `N` bytes. Never fails.
pub fn ascii_lossy<const N: usize>(text: &str) -> StaticString<N> {
    let bytes: Vec<u8> = text
        .chars()
        .map(|c| {
            if c.is_ascii() && c != '\0' {
                c as u8
            } else {
                b'?'
            }
        })
        .take(N)
        .collect();
    // Cannot fail: every byte is in 1..=127 and there are at most N of them.
    StaticString::from_bytes(&bytes).unwrap_or_default()
}

/// The text of a `StaticString` (always ASCII, see [`ascii_lossy`]).
pub fn text<const N: usize>(s: &StaticString<N>) -> &str {
    s.as_str()
}

macro_rules! wire_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $code:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $code),+
        }

        impl $name {
            /// Every value, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The wire code.
            pub fn code(self) -> u32 {
                self as u32
            }

            /// Decodes a wire code; `None` for an unknown one.
            pub fn from_code(code: u32) -> Option<$name> {
                match code {
                    $($code => Some($name::$variant),)+
                    _ => None,
                }
            }
        }
    };
}

wire_enum!(
    /// `GripperSample::kind`.
    SampleKind {
        /// Start of a squeeze; carries thickness and contact area.
        Begin = 0,
        /// One reading.
        Sample = 1,
        /// The squeeze finished normally.
        End = 2,
        /// The squeeze was cut short (fault); discard what was streamed.
        Abort = 3,
    }
);

wire_enum!(
    /// `EstimateMsg::kind`.
    EstimateKind {
        /// During the squeeze: the maximum strain, force and linear modulus so far.
        Running = 0,
        /// After `end`: every feature, or the reason the squeeze was rejected.
        Final = 1,
        /// During the compression, on the early decision's schedule: the estimate of the samples
        /// so far as if the squeeze ended there, with the Hunt-Crossley fit's standard errors
        /// (all NaN when none could be formed yet); answered by a [`SqueezeVerdict`].
        Provisional = 2,
    }
);

wire_enum!(
    /// `EstimateMsg::status`.
    EstimateStatus {
        /// The estimate is usable.
        Ok = 0,
        /// The estimator rejected the squeeze; `reason` says why.
        Rejected = 1,
    }
);

wire_enum!(
    /// `SkillCommand::kind` and `SkillResult::kind`.
    CommandKind {
        /// Bring the next object to the pick pose (conveyor/vision stub).
        NextObject = 0,
        /// Move above, descend, close to contact.
        Approach = 1,
        /// One compression/release cycle, streaming samples.
        Squeeze = 2,
        /// Move to the bin `bin` and open.
        Place = 3,
        /// Stop the process cleanly.
        Shutdown = 4,
        Grasp = 5,
        Halt = 6,
    }
);

wire_enum!(
    /// `SkillResult::status`.
    ResultStatus {
        /// The skill succeeded.
        Ok = 0,
        /// The skill failed; `error` says why.
        Failed = 1,
        /// `NextObject`: the conveyor is empty.
        NoMoreObjects = 2,
    }
);

/// Wire code of a device in `GripperSample::device`: 0 `force`, 1 `2f85`, 2 `rg6`, 3 `ft300`.
pub fn device_code(device: Device) -> u32 {
    match device {
        Device::Force => 0,
        Device::Robotiq2F85 => 1,
        Device::OnRobotRg6 => 2,
        Device::RobotiqFt300 => 3,
    }
}

/// Inverse of [`device_code`].
pub fn device_from_code(code: u32) -> Option<Device> {
    Device::ALL.into_iter().find(|d| device_code(*d) == code)
}

/// One message of a squeeze stream (topic `gripper_samples`). Size 64, align 8.
///
/// | offset | size | field | |
/// |---|---|---|---|
/// | 0 | 8 | `object_id: u64` | |
/// | 8 | 4 | `attempt: u32` | squeeze attempt of this object, from 0 |
/// | 12 | 4 | `kind: u32` | [`SampleKind`]: 0 begin, 1 sample, 2 end, 3 abort |
/// | 16 | 4 | `device: u32` | [`device_code`]: 0 force, 1 2f85, 2 rg6, 3 ft300 |
/// | 20 | 4 | `run_id: u32` | the run's identity |
/// | 24 | 8 | `time_s: f64` | simulation time |
/// | 32 | 8 | `width_mm: f64` | jaw gap |
/// | 40 | 8 | `effort: f64` | in the device's unit (A for 2f85, N otherwise; see `RawSample`) |
/// | 48 | 8 | `thickness_mm: f64` | `begin` only: object thickness L0 from vision; NaN unknown |
/// | 56 | 8 | `contact_area_mm2: f64` | `begin` only: contact area; NaN elsewhere |
///
/// A `begin` carries the reading at the start of the squeeze, `end`/`abort` only `time_s`
/// (other `f64` fields NaN).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("sortcell::v2::GripperSample")]
#[repr(C)]
pub struct GripperSample {
    pub object_id: u64,
    pub attempt: u32,
    pub kind: u32,
    pub device: u32,
    pub run_id: u32,
    pub time_s: f64,
    pub width_mm: f64,
    pub effort: f64,
    pub thickness_mm: f64,
    pub contact_area_mm2: f64,
}

message!(GripperSample, Topic::GripperSamples);

impl GripperSample {
    fn with(
        object_id: u64,
        attempt: u32,
        kind: SampleKind,
        device: Device,
        raw: RawSample,
    ) -> Self {
        GripperSample {
            object_id,
            attempt,
            kind: kind.code(),
            device: device_code(device),
            run_id: 0,
            time_s: raw.time_s,
            width_mm: raw.width_mm,
            effort: raw.effort,
            thickness_mm: f64::NAN,
            contact_area_mm2: f64::NAN,
        }
    }

    /// The first message of a squeeze: the reading at its start plus the squeeze parameters.
    pub fn begin(
        object_id: u64,
        attempt: u32,
        device: Device,
        start: RawSample,
        thickness_mm: Option<f64>,
        contact_area_mm2: f64,
    ) -> Self {
        GripperSample {
            thickness_mm: thickness_mm.unwrap_or(f64::NAN),
            contact_area_mm2,
            ..Self::with(object_id, attempt, SampleKind::Begin, device, start)
        }
    }

    /// One reading.
    pub fn sample(object_id: u64, attempt: u32, device: Device, raw: RawSample) -> Self {
        Self::with(object_id, attempt, SampleKind::Sample, device, raw)
    }

    /// End (`SampleKind::End`) or abort (`SampleKind::Abort`) of a squeeze at `time_s`.
    pub fn finish(
        object_id: u64,
        attempt: u32,
        device: Device,
        time_s: f64,
        aborted: bool,
    ) -> Self {
        let kind = if aborted {
            SampleKind::Abort
        } else {
            SampleKind::End
        };
        let raw = RawSample {
            time_s,
            width_mm: f64::NAN,
            effort: f64::NAN,
        };
        Self::with(object_id, attempt, kind, device, raw)
    }

    /// The decoded kind; `None` for an unknown code.
    pub fn kind(&self) -> Option<SampleKind> {
        SampleKind::from_code(self.kind)
    }

    /// The decoded device; `None` for an unknown code.
    pub fn device(&self) -> Option<Device> {
        device_from_code(self.device)
    }

    /// The reading as the device reported it.
    pub fn raw(&self) -> RawSample {
        RawSample {
            time_s: self.time_s,
            width_mm: self.width_mm,
            effort: self.effort,
        }
    }
}

/// Strains (fraction) at which `EstimateMsg::moduli_pa` are given: 0, 5, 40, 70 %.
pub const MODULI_STRAINS: [f64; 4] = [0.0, 0.05, 0.40, 0.70];

/// A material estimate of one squeeze (topic `estimates`). Size 352, align 8.
///
/// Every `f64` is NaN when absent (not computed, or not computable, e.g. no viscoelastic fit
/// for the rate-less RG6). SI units (Pa, Pa s, J, N) except the jaw-gap quantities in mm.
///
/// | offset | size | field | |
/// |---|---|---|---|
/// | 0 | 8 | `object_id: u64` | |
/// | 8 | 4 | `attempt: u32` | |
/// | 12 | 4 | `kind: u32` | [`EstimateKind`]: 0 running, 1 final (after `end`), 2 provisional |
/// | 16 | 4 | `status: u32` | [`EstimateStatus`]: 0 ok, 1 rejected |
/// | 20 | 4 | `samples: u32` | stream messages received so far (final: samples used) |
/// | 24 | 4 | `run_id: u32` | the run's identity |
/// | 28 | 4 | `_pad: u32` | 0 |
/// | 32 | 8 | `contact_width_mm: f64` | jaw gap at detected contact |
/// | 40 | 8 | `l0_mm: f64` | initial thickness used for strain |
/// | 48 | 8 | `contact_area_mm2: f64` | |
/// | 56 | 8 | `max_strain: f64` | fraction |
/// | 64 | 8 | `max_force_n: f64` | |
/// | 72 | 8 | `linear_modulus_pa: f64` | one line over the whole loading curve |
/// | 80 | 32 | `moduli_pa: [f64; 4]` | local moduli at [`MODULI_STRAINS`] (0, 5, 40, 70 %) |
/// | 112 | 8 | `kv_k_pa: f64` | Kelvin-Voigt stiffness |
/// | 120 | 8 | `kv_eta_pa_s: f64` | Kelvin-Voigt damping |
/// | 128 | 8 | `kv_r2: f64` | |
/// | 136 | 8 | `hc_k_pa: f64` | Hunt-Crossley stiffness |
/// | 144 | 8 | `hc_eta_pa_s: f64` | Hunt-Crossley damping |
/// | 152 | 8 | `hc_n: f64` | Hunt-Crossley exponent |
/// | 160 | 8 | `hc_r2: f64` | |
/// | 168 | 8 | `hysteresis_energy_j: f64` | loop area |
/// | 176 | 8 | `hc_k_se_pa: f64` | provisional: standard error of `hc_k_pa` |
/// | 184 | 8 | `hc_eta_se_pa_s: f64` | provisional: standard error of `hc_eta_pa_s` |
/// | 192 | 8 | `hc_n_se: f64` | provisional: standard error of `hc_n` |
/// | 200 | 8 | `time_s: f64` | provisional: device time of the last sample it holds |
/// | 208 | 144 | `reason: StaticString<128>` | why rejected (empty when ok) |
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("sortcell::v3::EstimateMsg")]
#[repr(C)]
pub struct EstimateMsg {
    pub object_id: u64,
    pub attempt: u32,
    pub kind: u32,
    pub status: u32,
    pub samples: u32,
    pub run_id: u32,
    pub _pad: u32,
    pub contact_width_mm: f64,
    pub l0_mm: f64,
    pub contact_area_mm2: f64,
    pub max_strain: f64,
    pub max_force_n: f64,
    pub linear_modulus_pa: f64,
    pub moduli_pa: [f64; 4],
    pub kv_k_pa: f64,
    pub kv_eta_pa_s: f64,
    pub kv_r2: f64,
    pub hc_k_pa: f64,
    pub hc_eta_pa_s: f64,
    pub hc_n: f64,
    pub hc_r2: f64,
    pub hysteresis_energy_j: f64,
    pub hc_k_se_pa: f64,
    pub hc_eta_se_pa_s: f64,
    pub hc_n_se: f64,
    pub time_s: f64,
    pub reason: StaticString<128>,
}

message!(EstimateMsg, Topic::Estimates);

impl EstimateMsg {
    /// An `ok` estimate of `kind` with every quantity absent (NaN), no samples, no reason.
    pub fn absent(object_id: u64, attempt: u32, kind: EstimateKind) -> Self {
        EstimateMsg {
            object_id,
            attempt,
            kind: kind.code(),
            status: EstimateStatus::Ok.code(),
            samples: 0,
            run_id: 0,
            _pad: 0,
            contact_width_mm: f64::NAN,
            l0_mm: f64::NAN,
            contact_area_mm2: f64::NAN,
            max_strain: f64::NAN,
            max_force_n: f64::NAN,
            linear_modulus_pa: f64::NAN,
            moduli_pa: [f64::NAN; 4],
            kv_k_pa: f64::NAN,
            kv_eta_pa_s: f64::NAN,
            kv_r2: f64::NAN,
            hc_k_pa: f64::NAN,
            hc_eta_pa_s: f64::NAN,
            hc_n: f64::NAN,
            hc_r2: f64::NAN,
            hysteresis_energy_j: f64::NAN,
            hc_k_se_pa: f64::NAN,
            hc_eta_se_pa_s: f64::NAN,
            hc_n_se: f64::NAN,
            time_s: f64::NAN,
            reason: StaticString::new(),
        }
    }

    /// A final `rejected` estimate with a reason (cut to 128 ASCII bytes).
    pub fn rejected(object_id: u64, attempt: u32, samples: u32, reason: &str) -> Self {
        EstimateMsg {
            status: EstimateStatus::Rejected.code(),
            samples,
            reason: ascii_lossy(reason),
            ..Self::absent(object_id, attempt, EstimateKind::Final)
        }
    }

    /// The decoded kind; `None` for an unknown code.
    pub fn kind(&self) -> Option<EstimateKind> {
        EstimateKind::from_code(self.kind)
    }

    /// True for the final estimate of a squeeze.
    pub fn is_final(&self) -> bool {
        self.kind() == Some(EstimateKind::Final)
    }

    /// The Hunt-Crossley fit's standard errors a provisional estimate carries (`None` without
    /// `K`'s and `n`'s; `eta`'s is `None` when absent).
    pub fn hc_errors(&self) -> Option<HcErrors> {
        let (k_pa, n) = (present(self.hc_k_se_pa)?, present(self.hc_n_se)?);
        Some(HcErrors {
            k_pa,
            eta_pa_s: present(self.hc_eta_se_pa_s),
            n,
        })
    }

    /// The decoded status; `None` for an unknown code.
    pub fn status(&self) -> Option<EstimateStatus> {
        EstimateStatus::from_code(self.status)
    }

    /// The rejection reason.
    pub fn reason_str(&self) -> &str {
        text(&self.reason)
    }
}

/// The features the policy reads, as the estimator published them (NaN: absent).
impl FeatureSource for EstimateMsg {
    fn feature(&self, feature: Feature) -> Option<f64> {
        present(match feature {
            Feature::HcKPa => self.hc_k_pa,
            Feature::HcEtaPaS => self.hc_eta_pa_s,
            Feature::HcN => self.hc_n,
            Feature::HcR2 => self.hc_r2,
            Feature::KvKPa => self.kv_k_pa,
            Feature::KvEtaPaS => self.kv_eta_pa_s,
            Feature::LinearModulusPa => self.linear_modulus_pa,
            Feature::MaxStrain => self.max_strain,
            Feature::MaxForceN => self.max_force_n,
            Feature::HysteresisEnergyJ => self.hysteresis_energy_j,
        })
    }
}

/// A skill request, orchestrator → driver (topic `commands`). Size 104, align 8.
///
/// | offset | size | field | |
/// |---|---|---|---|
/// | 0 | 8 | `seq: u64` | increasing per command; echoed in the result |
/// | 8 | 8 | `object_id: u64` | the object the skill is for (0 for `next_object`) |
/// | 16 | 4 | `kind: u32` | [`CommandKind`]: 0 next_object, 1 approach, 2 squeeze, 3 place, 4 shutdown, 5 grasp, 6 halt |
/// | 20 | 4 | `attempt: u32` | squeeze attempt, from 1 |
/// | 24 | 8 | `speed_mm_s: f64` | squeeze closing speed; NaN = device default |
/// | 32 | 8 | `target_strain: f64` | stop at this strain (fraction); NaN = none |
/// | 40 | 8 | `force_limit_n: f64` | stop at this force; NaN = none |
/// | 48 | 4 | `run_id: u32` | the run's identity |
/// | 52 | 4 | `_pad: u32` | 0 |
/// | 56 | 48 | `bin: StaticString<32>` | `place`: the bin name |
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("sortcell::v3::SkillCommand")]
#[repr(C)]
pub struct SkillCommand {
    pub seq: u64,
    pub object_id: u64,
    pub kind: u32,
    pub attempt: u32,
    pub speed_mm_s: f64,
    pub target_strain: f64,
    pub force_limit_n: f64,
    pub run_id: u32,
    pub _pad: u32,
    pub bin: StaticString<32>,
}

message!(SkillCommand, Topic::Commands);

impl SkillCommand {
    /// A command with no parameters (NaN), attempt 0, no bin, run 0.
    pub fn new(seq: u64, object_id: u64, kind: CommandKind) -> Self {
        SkillCommand {
            seq,
            object_id,
            kind: kind.code(),
            attempt: 0,
            speed_mm_s: f64::NAN,
            target_strain: f64::NAN,
            force_limit_n: f64::NAN,
            run_id: 0,
            _pad: 0,
            bin: StaticString::new(),
        }
    }

    /// Sets the bin (cut to 32 ASCII bytes).
    pub fn with_bin(mut self, bin: &str) -> Self {
        self.bin = ascii_lossy(bin);
        self
    }

    /// The decoded kind; `None` for an unknown code.
    pub fn kind(&self) -> Option<CommandKind> {
        CommandKind::from_code(self.kind)
    }

    /// The bin name.
    pub fn bin_str(&self) -> &str {
        text(&self.bin)
    }
}

/// The outcome of a skill, driver → orchestrator (topic `results`). Size 216, align 8.
///
/// | offset | size | field | |
/// |---|---|---|---|
/// | 0 | 8 | `seq: u64` | the command's `seq` |
/// | 8 | 8 | `object_id: u64` | the command's object; `next_object`: the arrived object's id |
/// | 16 | 4 | `kind: u32` | the command's [`CommandKind`] |
/// | 20 | 4 | `status: u32` | [`ResultStatus`]: 0 ok, 1 failed, 2 no_more_objects |
/// | 24 | 8 | `sim_time_s: f64` | device time at completion (simulated, or the hardware's clock) |
/// | 32 | 8 | `duration_s: f64` | device time the skill took |
/// | 40 | 8 | `thickness_mm: f64` | `next_object`: thickness from the line's gauge; NaN unknown |
/// | 48 | 8 | `face_w_mm: f64` | `next_object`: object face facing the jaws; NaN unknown |
/// | 56 | 8 | `face_h_mm: f64` | |
/// | 64 | 4 | `samples: u32` | `squeeze`: samples streamed |
/// | 68 | 4 | `run_id: u32` | the run's identity |
/// | 72 | 144 | `error: StaticString<128>` | `failed`: what went wrong |
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("sortcell::v2::SkillResult")]
#[repr(C)]
pub struct SkillResult {
    pub seq: u64,
    pub object_id: u64,
    pub kind: u32,
    pub status: u32,
    pub sim_time_s: f64,
    pub duration_s: f64,
    pub thickness_mm: f64,
    pub face_w_mm: f64,
    pub face_h_mm: f64,
    pub samples: u32,
    pub run_id: u32,
    pub error: StaticString<128>,
}

message!(SkillResult, Topic::Results);

impl SkillResult {
    /// The result of `command` with `status`; every other quantity absent (NaN / empty / 0).
    pub fn for_command(command: &SkillCommand, status: ResultStatus) -> Self {
        SkillResult {
            seq: command.seq,
            object_id: command.object_id,
            kind: command.kind,
            status: status.code(),
            sim_time_s: f64::NAN,
            duration_s: f64::NAN,
            thickness_mm: f64::NAN,
            face_w_mm: f64::NAN,
            face_h_mm: f64::NAN,
            samples: 0,
            run_id: command.run_id,
            error: StaticString::new(),
        }
    }

    /// A `failed` result of `command` with an error text (cut to 128 ASCII bytes).
    pub fn failed(command: &SkillCommand, error: &str) -> Self {
        SkillResult {
            error: ascii_lossy(error),
            ..Self::for_command(command, ResultStatus::Failed)
        }
    }

    /// The decoded kind; `None` for an unknown code.
    pub fn kind(&self) -> Option<CommandKind> {
        CommandKind::from_code(self.kind)
    }

    /// The decoded status; `None` for an unknown code.
    pub fn status(&self) -> Option<ResultStatus> {
        ResultStatus::from_code(self.status)
    }

    /// The error text.
    pub fn error_str(&self) -> &str {
        text(&self.error)
    }
}

/// Liveness of one process (topic `heartbeat`). Size 32, align 8.
///
/// | offset | size | field | |
/// |---|---|---|---|
/// | 0 | 4 | `node: u32` | [`NodeKind`]: 0 driver, 1 estimator, 2 orchestrator |
/// | 4 | 4 | `pid: u32` | OS process id |
/// | 8 | 8 | `seq: u64` | increasing per sender |
/// | 16 | 8 | `sim_time_s: f64` | the sender's device time; NaN if it has none |
/// | 24 | 4 | `run_id: u32` | the run's identity |
/// | 28 | 4 | `_pad: u32` | 0 |
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("sortcell::v2::Heartbeat")]
#[repr(C)]
pub struct Heartbeat {
    pub node: u32,
    pub pid: u32,
    pub seq: u64,
    pub sim_time_s: f64,
    pub run_id: u32,
    pub _pad: u32,
}

message!(Heartbeat, Topic::Heartbeat);

impl Heartbeat {
    /// A heartbeat of this process (the sender stamps the run).
    pub fn new(node: NodeKind, seq: u64, sim_time_s: f64) -> Self {
        Heartbeat {
            node: node.code(),
            pid: std::process::id(),
            seq,
            sim_time_s,
            run_id: 0,
            _pad: 0,
        }
    }

    /// The decoded sender kind; `None` for an unknown code.
    pub fn node(&self) -> Option<NodeKind> {
        NodeKind::from_code(self.node)
    }
}

/// The early decision's answer to one provisional estimate, orchestrator → device node (topic
/// `verdicts`). Size 24, align 8.
///
/// | offset | size | field | |
/// |---|---|---|---|
/// | 0 | 8 | `object_id: u64` | the squeeze's object |
/// | 8 | 4 | `attempt: u32` | the squeeze's attempt |
/// | 12 | 4 | `samples: u32` | the provisional estimate answered: after this many stream messages |
/// | 16 | 4 | `release: u32` | 1: the class is certain, release now; 0: squeeze on |
/// | 20 | 4 | `run_id: u32` | the run's identity |
#[derive(Clone, Copy, Debug, PartialEq, Eq, ZeroCopySend)]
#[type_name("sortcell::v1::SqueezeVerdict")]
#[repr(C)]
pub struct SqueezeVerdict {
    pub object_id: u64,
    pub attempt: u32,
    pub samples: u32,
    pub release: u32,
    pub run_id: u32,
}

message!(SqueezeVerdict, Topic::Verdicts);

impl SqueezeVerdict {
    /// The answer to the provisional estimate `provisional`: release, or squeeze on.
    pub fn answering(provisional: &EstimateMsg, release: bool) -> Self {
        SqueezeVerdict {
            object_id: provisional.object_id,
            attempt: provisional.attempt,
            samples: provisional.samples,
            release: u32::from(release),
            run_id: 0,
        }
    }

    /// Whether the squeeze is to release now.
    pub fn releases(&self) -> bool {
        self.release != 0
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use std::mem::{align_of, offset_of, size_of};

    use proptest::prelude::*;

    use super::*;

    /// (offset, size) of a field of `$v: $t`, for comparison with the documented table.
    macro_rules! field {
        ($v:expr, $t:ty, $f:ident) => {
            (offset_of!($t, $f), std::mem::size_of_val(&$v.$f))
        };
    }

    #[test]
    fn static_string_layout_is_as_documented() {
        for (size, capacity_bytes) in [
            (size_of::<StaticString<32>>(), 32usize),
            (size_of::<StaticString<64>>(), 64),
            (size_of::<StaticString<128>>(), 128),
        ] {
            assert_eq!(size, (capacity_bytes + 1).div_ceil(8) * 8 + 8);
        }
        assert_eq!(align_of::<StaticString<32>>(), 8);
    }

    #[test]
    fn gripper_sample_layout() {
        assert_eq!(
            (size_of::<GripperSample>(), align_of::<GripperSample>()),
            (64, 8)
        );
        let v = GripperSample::finish(1, 0, Device::Force, 0.0, false);
        let table = [
            field!(v, GripperSample, object_id),
            field!(v, GripperSample, attempt),
            field!(v, GripperSample, kind),
            field!(v, GripperSample, device),
            field!(v, GripperSample, run_id),
            field!(v, GripperSample, time_s),
            field!(v, GripperSample, width_mm),
            field!(v, GripperSample, effort),
            field!(v, GripperSample, thickness_mm),
            field!(v, GripperSample, contact_area_mm2),
        ];
        let doc = [
            (0, 8),
            (8, 4),
            (12, 4),
            (16, 4),
            (20, 4),
            (24, 8),
            (32, 8),
            (40, 8),
            (48, 8),
            (56, 8),
        ];
        assert_eq!(table, doc);
    }

    #[test]
    fn verdict_layout() {
        assert_eq!(
            (size_of::<SqueezeVerdict>(), align_of::<SqueezeVerdict>()),
            (24, 8)
        );
        let p = EstimateMsg::absent(7, 2, EstimateKind::Provisional);
        let v = SqueezeVerdict::answering(&p, true);
        assert!(v.releases() && v.object_id == 7 && v.attempt == 2);
        let table = [
            field!(v, SqueezeVerdict, object_id),
            field!(v, SqueezeVerdict, attempt),
            field!(v, SqueezeVerdict, samples),
            field!(v, SqueezeVerdict, release),
            field!(v, SqueezeVerdict, run_id),
        ];
        assert_eq!(table, [(0, 8), (8, 4), (12, 4), (16, 4), (20, 4)]);
    }

    #[test]
    fn estimate_layout() {
        assert_eq!(
            (size_of::<EstimateMsg>(), align_of::<EstimateMsg>()),
            (352, 8)
        );
        let v = EstimateMsg::absent(1, 0, EstimateKind::Running);
        let table = [
            field!(v, EstimateMsg, object_id),
            field!(v, EstimateMsg, attempt),
            field!(v, EstimateMsg, kind),
            field!(v, EstimateMsg, status),
            field!(v, EstimateMsg, samples),
            field!(v, EstimateMsg, run_id),
            field!(v, EstimateMsg, _pad),
            field!(v, EstimateMsg, contact_width_mm),
            field!(v, EstimateMsg, l0_mm),
            field!(v, EstimateMsg, contact_area_mm2),
            field!(v, EstimateMsg, max_strain),
            field!(v, EstimateMsg, max_force_n),
            field!(v, EstimateMsg, linear_modulus_pa),
            field!(v, EstimateMsg, moduli_pa),
            field!(v, EstimateMsg, kv_k_pa),
            field!(v, EstimateMsg, kv_eta_pa_s),
            field!(v, EstimateMsg, kv_r2),
            field!(v, EstimateMsg, hc_k_pa),
            field!(v, EstimateMsg, hc_eta_pa_s),
            field!(v, EstimateMsg, hc_n),
            field!(v, EstimateMsg, hc_r2),
            field!(v, EstimateMsg, hysteresis_energy_j),
            field!(v, EstimateMsg, hc_k_se_pa),
            field!(v, EstimateMsg, hc_eta_se_pa_s),
            field!(v, EstimateMsg, hc_n_se),
            field!(v, EstimateMsg, time_s),
            field!(v, EstimateMsg, reason),
        ];
        let doc = [
            (0, 8),
            (8, 4),
            (12, 4),
            (16, 4),
            (20, 4),
            (24, 4),
            (28, 4),
            (32, 8),
            (40, 8),
            (48, 8),
            (56, 8),
            (64, 8),
            (72, 8),
            (80, 32),
            (112, 8),
            (120, 8),
            (128, 8),
            (136, 8),
            (144, 8),
            (152, 8),
            (160, 8),
            (168, 8),
            (176, 8),
            (184, 8),
            (192, 8),
            (200, 8),
            (208, 144),
        ];
        assert_eq!(table, doc);
    }

    #[test]
    fn command_and_result_layout() {
        assert_eq!(
            (size_of::<SkillCommand>(), align_of::<SkillCommand>()),
            (104, 8)
        );
        let c = SkillCommand::new(1, 2, CommandKind::Place);
        let table = [
            field!(c, SkillCommand, seq),
            field!(c, SkillCommand, object_id),
            field!(c, SkillCommand, kind),
            field!(c, SkillCommand, attempt),
            field!(c, SkillCommand, speed_mm_s),
            field!(c, SkillCommand, target_strain),
            field!(c, SkillCommand, force_limit_n),
            field!(c, SkillCommand, run_id),
            field!(c, SkillCommand, _pad),
            field!(c, SkillCommand, bin),
        ];
        let doc = [
            (0, 8),
            (8, 8),
            (16, 4),
            (20, 4),
            (24, 8),
            (32, 8),
            (40, 8),
            (48, 4),
            (52, 4),
            (56, 48),
        ];
        assert_eq!(table, doc);

        assert_eq!(
            (size_of::<SkillResult>(), align_of::<SkillResult>()),
            (216, 8)
        );
        let r = SkillResult::for_command(&c, ResultStatus::Ok);
        let table = [
            field!(r, SkillResult, seq),
            field!(r, SkillResult, object_id),
            field!(r, SkillResult, kind),
            field!(r, SkillResult, status),
            field!(r, SkillResult, sim_time_s),
            field!(r, SkillResult, duration_s),
            field!(r, SkillResult, thickness_mm),
            field!(r, SkillResult, face_w_mm),
            field!(r, SkillResult, face_h_mm),
            field!(r, SkillResult, samples),
            field!(r, SkillResult, run_id),
            field!(r, SkillResult, error),
        ];
        let doc = [
            (0, 8),
            (8, 8),
            (16, 4),
            (20, 4),
            (24, 8),
            (32, 8),
            (40, 8),
            (48, 8),
            (56, 8),
            (64, 4),
            (68, 4),
            (72, 144),
        ];
        assert_eq!(table, doc);
    }

    #[test]
    fn heartbeat_layout() {
        assert_eq!((size_of::<Heartbeat>(), align_of::<Heartbeat>()), (32, 8));
        let h = Heartbeat::new(NodeKind::Estimator, 7, 1.5);
        let table = [
            field!(h, Heartbeat, node),
            field!(h, Heartbeat, pid),
            field!(h, Heartbeat, seq),
            field!(h, Heartbeat, sim_time_s),
            field!(h, Heartbeat, run_id),
            field!(h, Heartbeat, _pad),
        ];
        assert_eq!(table, [(0, 4), (4, 4), (8, 8), (16, 8), (24, 4), (28, 4)]);
        assert_eq!(h.node(), Some(NodeKind::Estimator));
        assert_eq!(h.pid, std::process::id());
    }

    #[test]
    fn wire_enums_round_trip_and_reject_unknown_codes() {
        for k in SampleKind::ALL {
            assert_eq!(SampleKind::from_code(k.code()), Some(*k));
        }
        for k in CommandKind::ALL {
            assert_eq!(CommandKind::from_code(k.code()), Some(*k));
        }
        for k in ResultStatus::ALL {
            assert_eq!(ResultStatus::from_code(k.code()), Some(*k));
        }
        for k in EstimateStatus::ALL {
            assert_eq!(EstimateStatus::from_code(k.code()), Some(*k));
        }
        for k in EstimateKind::ALL {
            assert_eq!(EstimateKind::from_code(k.code()), Some(*k));
        }
        assert_eq!(SampleKind::from_code(4), None);
        assert_eq!(CommandKind::from_code(CommandKind::ALL.len() as u32), None);
        assert_eq!(CommandKind::Shutdown.code(), 4);
        for d in Device::ALL {
            assert_eq!(device_from_code(device_code(d)), Some(d));
        }
        assert_eq!(device_from_code(4), None);
    }

    #[test]
    fn constructors_mark_absent_values_with_nan() {
        let e = EstimateMsg::absent(3, 1, EstimateKind::Final);
        assert!(e.is_final());
        assert_eq!(e.hc_errors(), None);
        let p = EstimateMsg::absent(3, 1, EstimateKind::Provisional);
        assert!(!p.is_final() && p.time_s.is_nan());
        assert_eq!(e.status(), Some(EstimateStatus::Ok));
        assert!(present(e.hc_k_pa).is_none() && e.moduli_pa.iter().all(|m| m.is_nan()));
        assert_eq!(e.reason_str(), "");

        let r = EstimateMsg::rejected(3, 1, 12, "no contact détectée");
        assert_eq!(r.status(), Some(EstimateStatus::Rejected));
        assert_eq!(r.reason_str(), "no contact d?tect?e");
        assert_eq!(r.samples, 12);

        let start = RawSample {
            time_s: 0.5,
            width_mm: 80.0,
            effort: 0.01,
        };
        let b = GripperSample::begin(9, 2, Device::Robotiq2F85, start, None, 825.0);
        assert_eq!(b.kind(), Some(SampleKind::Begin));
        assert_eq!(b.device(), Some(Device::Robotiq2F85));
        assert!(b.thickness_mm.is_nan());
        assert_eq!(b.raw(), start);
        let end = GripperSample::finish(9, 2, Device::Robotiq2F85, 3.0, true);
        assert_eq!(end.kind(), Some(SampleKind::Abort));
        assert!(end.width_mm.is_nan() && end.contact_area_mm2.is_nan());

        let cmd = SkillCommand::new(5, 9, CommandKind::Place).with_bin("paper");
        assert_eq!(
            (cmd.kind(), cmd.bin_str()),
            (Some(CommandKind::Place), "paper")
        );
        let res = SkillResult::failed(&cmd, "bin unreachable");
        assert_eq!(
            (res.seq, res.object_id, res.kind()),
            (5, 9, Some(CommandKind::Place))
        );
        assert_eq!(res.status(), Some(ResultStatus::Failed));
        assert_eq!(res.error_str(), "bin unreachable");
        assert!(res.thickness_mm.is_nan());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn ascii_lossy_keeps_ascii_and_bounds_length(text in "\\PC{0,200}") {
            let s: StaticString<32> = ascii_lossy(&text);
            let out = super::text(&s);
            prop_assert!(out.len() <= 32);
            prop_assert_eq!(out.chars().count(), text.chars().count().min(32));
            for (a, b) in out.chars().zip(text.chars()) {
                if b.is_ascii() && b != '\0' {
                    prop_assert_eq!(a, b);
                } else {
                    prop_assert_eq!(a, '?');
                }
            }
        }

        #[test]
        fn sample_round_trips_the_reading(t in -1e6f64..1e6, w in 0.0f64..200.0, e in -10.0f64..300.0, id: u64, attempt: u32) {
            let raw = RawSample { time_s: t, width_mm: w, effort: e };
            let s = GripperSample::sample(id, attempt, Device::OnRobotRg6, raw);
            prop_assert_eq!(s.raw(), raw);
            prop_assert_eq!((s.object_id, s.attempt, s.kind(), s.device()), (id, attempt, Some(SampleKind::Sample), Some(Device::OnRobotRg6)));
        }
    }
}

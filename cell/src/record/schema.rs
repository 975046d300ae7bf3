//! What a recording holds: the record types, their channels, schemas and encoding.
//!
//! Every record is a plain Rust value the line already has (see [`super`] for the mapping from
//! the iceoryx2 payloads). Each [`Topic`] is one MCAP channel (and one live-view channel) named
//! `<prefix>/<topic>`, with a JSON Schema (`jsonschema`, messages `json`), except the log lines,
//! which use Foxglove's well-known `foxglove.Log` (protobuf, from the `foxglove` crate) so the
//! Log panel shows them.
//!
//! Numbers: JSON has no NaN or infinity. A sample or squeeze field that can be non-finite on
//! the wire (a faulted stream's NaN effort, an infinite width) is written as the string `"NaN"`,
//! `"inf"` or `"-inf"` ([`lossless`]), so a replay sees the stream exactly as the estimator
//! did. Estimate features are `null` when absent. Finite numbers are written in their shortest
//! round-trip form and read back bit for bit (serde_json's `float_roundtrip`).

use std::collections::BTreeMap;

use robots::device::{Device, RawSample};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use skills::estimate::MaterialEstimate;
use skills::policy::{Feature, FeatureSource};

use crate::orchestrator::{EarlyDecided, Estimate, Outcome, PhaseTimings};

/// The channels of a recording, in the order they are registered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// [`RecordedSample`]: one message per sample, logged at the sample's time.
    GripperSamples,
    /// [`SqueezeEvent`]: the begin (device and squeeze parameters) and end of each squeeze.
    Squeezes,
    /// [`RecordedEstimate`]: the final estimate of each squeeze.
    Estimates,
    /// [`RecordedProvisional`]: the provisional estimates during a squeeze that decides early,
    /// with the early decision's verdict on each.
    Provisionals,
    /// [`Decision`]: one per object (class, bin, reason, policy, expected class).
    Decisions,
    /// [`PolicyRecord`]: the text of each policy a decision used (once per content hash).
    Policies,
    /// [`StateTransition`]: the orchestrator's state changes.
    States,
    /// [`FaultRecord`]: injected or detected faults.
    Faults,
    /// [`LogLine`] as `foxglove.Log`.
    Log,
}

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 9] = [
        Topic::GripperSamples,
        Topic::Squeezes,
        Topic::Estimates,
        Topic::Provisionals,
        Topic::Decisions,
        Topic::Policies,
        Topic::States,
        Topic::Faults,
        Topic::Log,
    ];

    /// The last segment of the channel's topic.
    pub fn suffix(self) -> &'static str {
        match self {
            Topic::GripperSamples => "gripper_samples",
            Topic::Squeezes => "squeezes",
            Topic::Estimates => "estimates",
            Topic::Provisionals => "provisional_estimates",
            Topic::Decisions => "decisions",
            Topic::Policies => "policies",
            Topic::States => "states",
            Topic::Faults => "faults",
            Topic::Log => "log",
        }
    }

    /// The topic of a channel name (`/sortcell/line1/gen3/estimates` → `Estimates`).
    pub fn from_channel(topic: &str) -> Option<Topic> {
        let last = topic.rsplit('/').next()?;
        Topic::ALL.into_iter().find(|t| t.suffix() == last)
    }

    /// The schema's name.
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::GripperSamples => "sortcell.GripperSample",
            Topic::Squeezes => "sortcell.Squeeze",
            Topic::Estimates => "sortcell.Estimate",
            Topic::Provisionals => "sortcell.ProvisionalEstimate",
            Topic::Decisions => "sortcell.Decision",
            Topic::Policies => "sortcell.Policy",
            Topic::States => "sortcell.StateTransition",
            Topic::Faults => "sortcell.Fault",
            Topic::Log => "foxglove.Log",
        }
    }

    /// The schema: (encoding, data).
    pub fn schema(self) -> (&'static str, Vec<u8>) {
        if self == Topic::Log {
            // The crate's Log always has a schema; the empty fallback cannot happen.
            let schema = <foxglove::messages::Log as foxglove::Encode>::get_schema();
            return schema.map_or(("protobuf", Vec::new()), |s| ("protobuf", s.data.to_vec()));
        }
        let schema = json_schema(self);
        // A `Value` always serialises.
        (
            "jsonschema",
            serde_json::to_vec(&schema).unwrap_or_default(),
        )
    }

    /// The message encoding.
    pub fn message_encoding(self) -> &'static str {
        if self == Topic::Log {
            "protobuf"
        } else {
            "json"
        }
    }
}

/// `{"anyOf": [number, "NaN"|"inf"|"-inf"]}`: a number that may be non-finite.
fn lossless_number(description: &str) -> Value {
    json!({
        "description": description,
        "anyOf": [{"type": "number"}, {"type": "string", "enum": ["NaN", "inf", "-inf"]}],
    })
}

fn number_or_null(description: &str) -> Value {
    json!({"type": ["number", "null"], "description": description})
}

fn string_or_null(description: &str) -> Value {
    json!({"type": ["string", "null"], "description": description})
}

fn integer(description: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": description})
}

fn object_schema(topic: Topic, description: &str, properties: Value) -> Value {
    let required: Vec<String> = properties
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": topic.schema_name(),
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

fn json_schema(topic: Topic) -> Value {
    match topic {
        Topic::GripperSamples => object_schema(
            topic,
            "One gripper reading of a squeeze, logged at the sample's time",
            json!({
                "object_id": integer("object id"),
                "attempt": integer("squeeze attempt of this object, from 0"),
                "time_s": lossless_number("device time of the sample (s)"),
                "width_mm": lossless_number("gap between the compressing surfaces (mm)"),
                "effort": lossless_number("raw effort in the device's unit (A for the 2F-85 current, N otherwise)"),
                "force_n": lossless_number("calibrated force (N)"),
            }),
        ),
        Topic::Squeezes => {
            let mut properties = json!({
                "event": {"type": "string", "enum": ["begin", "end"], "description": "begin: the squeeze parameters; end: the squeeze finished or was aborted"},
                "object_id": integer("object id"),
                "attempt": integer("squeeze attempt of this object, from 0"),
            });
            let begin = json!({
                "device": {"type": "string", "enum": ["force", "2f85", "rg6", "ft300"], "description": "begin: the device (unit of the efforts)"},
                "clock_s": {"type": "number", "description": "begin: the run's clock at the squeeze's start (s); samples are logged at clock_s + time_s - start_time_s"},
                "start_time_s": lossless_number("begin: device time at the squeeze's start (s)"),
                "start_width_mm": lossless_number("begin: jaw gap at the squeeze's start (mm)"),
                "thickness_mm": number_or_null("begin: object thickness L0 from vision (mm)"),
                "contact_area_mm2": number_or_null("begin: contact area (mm^2); null: the device pad"),
                "speed_mm_s": number_or_null("begin: commanded squeeze speed (mm/s)"),
                "target_strain": number_or_null("begin: the compression stops at this strain"),
                "force_limit_n": number_or_null("begin: ... or at this force (N)"),
                "time_s": lossless_number("end: device time of the end (NaN when aborted without one)"),
                "aborted": {"type": "boolean", "description": "end: the driver aborted the squeeze"},
            });
            if let (Some(p), Some(b)) = (properties.as_object_mut(), begin.as_object()) {
                p.extend(b.clone());
            }
            json!({
                "$schema": "https://json-schema.org/draft/2020-12/schema",
                "title": topic.schema_name(),
                "description": "Begin (device and parameters, enough to re-estimate the squeeze exactly) or end of one squeeze",
                "type": "object",
                "properties": properties,
                "required": ["event", "object_id", "attempt"],
            })
        }
        Topic::Estimates => {
            let mut properties = json!({
                "object_id": integer("object id"),
                "attempt": integer("squeeze attempt"),
                "status": {"type": "string", "enum": ["ok", "rejected"], "description": "rejected: the estimator refused the squeeze (reason)"},
                "reason": {"type": "string", "description": "why rejected; empty when ok"},
                "samples": integer("samples the estimate used"),
            });
            if let Some(p) = properties.as_object_mut() {
                for (name, description) in ESTIMATE_FIELDS {
                    p.insert((*name).to_string(), number_or_null(description));
                }
            }
            object_schema(
                topic,
                "The final material estimate of one squeeze (null: not estimated)",
                properties,
            )
        }
        Topic::Provisionals => object_schema(
            topic,
            "A provisional estimate during a squeeze (the samples so far as if it ended there) and the early decision's verdict",
            json!({
                "object_id": integer("object id"),
                "attempt": integer("squeeze attempt"),
                "samples": integer("stream messages it was formed of"),
                "time_s": {"type": "number", "description": "device time of its last sample (s)"},
                "hc_k_pa": number_or_null("Hunt-Crossley K (Pa)"),
                "hc_k_se_pa": number_or_null("standard error of K (Pa)"),
                "hc_eta_pa_s": number_or_null("Hunt-Crossley eta (Pa s)"),
                "hc_eta_se_pa_s": number_or_null("standard error of eta (Pa s)"),
                "hc_n": number_or_null("Hunt-Crossley n"),
                "hc_n_se": number_or_null("standard error of n"),
                "max_strain": number_or_null("maximum strain so far"),
                "max_force_n": number_or_null("maximum force so far (N)"),
                "linear_modulus_pa": number_or_null("linear modulus so far (Pa)"),
                "certain_class": string_or_null("the class the policy is certain of (the squeeze releases); null: squeeze on"),
            }),
        ),
        Topic::Decisions => object_schema(
            topic,
            "What the cell decided for one object (the last record of the object)",
            json!({
                "object_id": integer("object id"),
                "time_s": {"type": "number", "description": "the run's clock at the decision (s)"},
                "material": {"type": "string", "description": "material name from the conveyor (ground truth in simulation)"},
                "expected": string_or_null("the class the object list expects"),
                "class": string_or_null("the policy's class; null when never classified"),
                "bin": string_or_null("the bin the object was released over"),
                "reason": string_or_null("faults the object went through"),
                "attempt": {"type": ["integer", "null"], "description": "the squeeze attempt whose estimate was classified"},
                "policy_file": {"type": "string", "description": "the policy file"},
                "policy_sha256": {"type": "string", "description": "SHA-256 of the policy file's bytes (its text is on the policies channel)"},
                "squeeze_attempts": integer("squeezes started"),
                "place_attempts": integer("place moves started"),
                "early": {"type": ["object", "null"], "description": "the class the early decision was certain of during the squeeze (absent: none was)", "properties": {
                    "class": {"type": "string"}, "attempt": {"type": "integer"},
                    "at_s": {"type": "number", "description": "device time of the decision in the squeeze (s)"},
                    "samples": {"type": "integer", "description": "stream messages it was formed of"}}},
                "timings": {"type": "object", "description": "phase durations (simulated s)", "properties": {
                    "approach_s": {"type": "number"}, "grasp_s": {"type": "number"},
                    "squeeze_s": {"type": "number"}, "classify_s": {"type": "number"},
                    "place_s": {"type": "number"}, "cycle_s": {"type": "number"}}},
                "arrived_sim_s": {"type": "number", "description": "simulated time the object arrived (s)"},
            }),
        ),
        Topic::Policies => object_schema(
            topic,
            "The text of a policy file, recorded once per content",
            json!({
                "time_s": {"type": "number", "description": "the run's clock when first used (s)"},
                "file": {"type": "string", "description": "the policy file"},
                "sha256": {"type": "string", "description": "SHA-256 of the text's bytes"},
                "text": {"type": "string", "description": "the YAML text"},
            }),
        ),
        Topic::States => object_schema(
            topic,
            "A state change of the orchestrator",
            json!({
                "time_s": {"type": "number", "description": "the run's clock (s)"},
                "object_id": {"type": ["integer", "null"], "description": "the object in the cell"},
                "from": {"type": "string"},
                "to": {"type": "string"},
            }),
        ),
        Topic::Faults => object_schema(
            topic,
            "A fault injected or detected",
            json!({
                "time_s": {"type": "number", "description": "the run's clock (s)"},
                "object_id": {"type": ["integer", "null"]},
                "kind": {"type": "string", "description": "e.g. kill_estimator, nan_samples, estimate_rejected"},
                "detail": {"type": "string"},
            }),
        ),
        Topic::Log => Value::Null,
    }
}

/// The estimate features, each `null` when absent (name, description).
const ESTIMATE_FIELDS: &[(&str, &str)] = &[
    ("contact_width_mm", "jaw gap at detected contact (mm)"),
    ("l0_mm", "initial thickness used for strain (mm)"),
    ("contact_area_mm2", "contact area (mm^2)"),
    ("max_strain", "largest strain reached"),
    ("max_force_n", "largest contact force (N)"),
    (
        "linear_modulus_pa",
        "one line over the whole loading curve (Pa)",
    ),
    ("modulus_0_pa", "local modulus at 0 % strain (Pa)"),
    ("modulus_5_pa", "local modulus at 5 % strain (Pa)"),
    ("modulus_40_pa", "local modulus at 40 % strain (Pa)"),
    ("modulus_70_pa", "local modulus at 70 % strain (Pa)"),
    ("kv_k_pa", "Kelvin-Voigt stiffness (Pa)"),
    ("kv_eta_pa_s", "Kelvin-Voigt damping (Pa s)"),
    ("kv_r2", "R^2 of the Kelvin-Voigt fit"),
    ("hc_k_pa", "Hunt-Crossley stiffness K (Pa)"),
    ("hc_eta_pa_s", "Hunt-Crossley damping eta (Pa s)"),
    ("hc_n", "Hunt-Crossley exponent n"),
    ("hc_r2", "R^2 of the Hunt-Crossley fit"),
    ("hysteresis_energy_j", "energy lost over the squeeze (J)"),
];

/// Serde for an `f64` that may be non-finite: a number, or `"NaN"`, `"inf"`, `"-inf"`.
pub mod lossless {
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else if v.is_nan() {
            s.serialize_str("NaN")
        } else if *v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }

    /// A number, or one of the three strings (a visitor: no buffering, this runs per sample).
    struct Lossless;

    impl serde::de::Visitor<'_> for Lossless {
        type Value = f64;

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a number, \"NaN\", \"inf\" or \"-inf\"")
        }

        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<f64, E> {
            Ok(v)
        }

        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<f64, E> {
            Ok(v as f64)
        }

        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<f64, E> {
            Ok(v as f64)
        }

        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<f64, E> {
            match v {
                "NaN" => Ok(f64::NAN),
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                other => Err(E::custom(format!(
                    "expected a number, \"NaN\", \"inf\" or \"-inf\", got \"{other}\""
                ))),
            }
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        d.deserialize_any(Lossless)
    }
}

/// Serde for a [`Device`] by its name (`2f85`, `force`, `rg6`, `ft300`).
mod device_name {
    use robots::device::Device;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(d: &Device, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(d.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Device, D::Error> {
        let name = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        Device::from_name(&name).ok_or_else(|| {
            serde::de::Error::custom(format!("unknown device '{name}' (force, 2f85, rg6, ft300)"))
        })
    }
}

/// The start of a squeeze: everything the estimator was told, so that a replay re-estimates it
/// exactly (device, thickness, contact area), plus the commanded squeeze.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SqueezeBegin {
    pub object_id: u64,
    pub attempt: u32,
    #[serde(with = "device_name")]
    pub device: Device,
    /// The run's clock at the squeeze's start (s): the samples are logged at
    /// `clock_s + time_s - start_time_s`.
    pub clock_s: f64,
    /// The device's time and gap at the squeeze's start (the begin message's reading).
    #[serde(with = "lossless")]
    pub start_time_s: f64,
    #[serde(with = "lossless")]
    pub start_width_mm: f64,
    /// Object thickness L0 from vision; `None`: the gap at contact.
    pub thickness_mm: Option<f64>,
    /// Contact area; `None`: the device pad.
    pub contact_area_mm2: Option<f64>,
    pub speed_mm_s: Option<f64>,
    pub target_strain: Option<f64>,
    pub force_limit_n: Option<f64>,
}

impl SqueezeBegin {
    /// How the squeeze started, as the line's estimator read it from the begin message
    /// (`None` fields back to the message's NaN).
    pub fn start(&self) -> skills::squeeze::SqueezeStart {
        skills::squeeze::SqueezeStart {
            device: self.device,
            width_mm: self.start_width_mm,
            thickness_mm: self.thickness_mm.filter(|v| v.is_finite()),
            contact_area_mm2: self.contact_area_mm2.unwrap_or(f64::NAN),
        }
    }

    /// The estimator options the line's estimator builds from this begin.
    pub fn estimate_options(&self) -> skills::estimate::EstimateOptions {
        skills::squeeze::estimate_options(&self.start())
    }
}

/// The end of a squeeze (`aborted`: the driver cut it short; the estimator discards it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SqueezeEnd {
    pub object_id: u64,
    pub attempt: u32,
    #[serde(with = "lossless")]
    pub time_s: f64,
    pub aborted: bool,
}

/// A message of the `squeezes` channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum SqueezeEvent {
    Begin(SqueezeBegin),
    End(SqueezeEnd),
}

/// One gripper reading.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedSample {
    pub object_id: u64,
    pub attempt: u32,
    #[serde(with = "lossless")]
    pub time_s: f64,
    #[serde(with = "lossless")]
    pub width_mm: f64,
    /// In the device's unit (see [`RawSample`]).
    #[serde(with = "lossless")]
    pub effort: f64,
    /// The device's calibration of `effort`.
    #[serde(with = "lossless")]
    pub force_n: f64,
}

impl RecordedSample {
    /// Reads a sample message: the exact form [`Encoder`] writes (keys in order, no spaces)
    /// directly, anything else through serde_json. Both give the same value; the direct path
    /// is several times faster, and replay reads millions of samples.
    pub fn from_json(bytes: &[u8]) -> Result<Self, serde_json::Error> {
        match Self::from_own_json(bytes) {
            Some(s) => Ok(s),
            None => serde_json::from_slice(bytes),
        }
    }

    /// The direct path of [`RecordedSample::from_json`]; `None` for any other form.
    fn from_own_json(bytes: &[u8]) -> Option<Self> {
        struct Cursor<'a>(&'a [u8]);
        impl Cursor<'_> {
            fn key(&mut self, key: &[u8]) -> Option<()> {
                self.0 = self.0.strip_prefix(key)?;
                Some(())
            }
            fn token(&mut self) -> &[u8] {
                let n = self
                    .0
                    .iter()
                    .position(|b| matches!(b, b',' | b'}'))
                    .unwrap_or(self.0.len());
                let (token, rest) = self.0.split_at(n);
                self.0 = rest;
                token
            }
            fn uint(&mut self) -> Option<u64> {
                std::str::from_utf8(self.token()).ok()?.parse().ok()
            }
            fn number(&mut self) -> Option<f64> {
                match self.token() {
                    b"\"NaN\"" => Some(f64::NAN),
                    b"\"inf\"" => Some(f64::INFINITY),
                    b"\"-inf\"" => Some(f64::NEG_INFINITY),
                    // Only what serde_json writes for a finite f64 (Rust's parse also takes
                    // "inf" and "NaN", which are not JSON).
                    t if t.iter().all(|b| {
                        b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E')
                    }) && !t.is_empty() =>
                    {
                        std::str::from_utf8(t).ok()?.parse().ok()
                    }
                    _ => None,
                }
            }
        }
        let mut c = Cursor(bytes);
        c.key(b"{\"object_id\":")?;
        let object_id = c.uint()?;
        c.key(b",\"attempt\":")?;
        let attempt = u32::try_from(c.uint()?).ok()?;
        c.key(b",\"time_s\":")?;
        let time_s = c.number()?;
        c.key(b",\"width_mm\":")?;
        let width_mm = c.number()?;
        c.key(b",\"effort\":")?;
        let effort = c.number()?;
        c.key(b",\"force_n\":")?;
        let force_n = c.number()?;
        (c.0 == b"}").then_some(RecordedSample {
            object_id,
            attempt,
            time_s,
            width_mm,
            effort,
            force_n,
        })
    }

    /// A reading with its calibrated force.
    pub fn from_raw(object_id: u64, attempt: u32, device: Device, raw: RawSample) -> Self {
        RecordedSample {
            object_id,
            attempt,
            time_s: raw.time_s,
            width_mm: raw.width_mm,
            effort: raw.effort,
            force_n: device.effort_to_force_n(raw.effort),
        }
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

/// Whether the estimator accepted the squeeze.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimateStatus {
    Ok,
    Rejected,
}

/// The final estimate of one squeeze: the fields of the line's `EstimateMsg`, absent values
/// `None` (and written `null`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedEstimate {
    pub object_id: u64,
    pub attempt: u32,
    pub status: EstimateStatus,
    /// Why rejected; empty when ok.
    pub reason: String,
    pub samples: u64,
    pub contact_width_mm: Option<f64>,
    pub l0_mm: Option<f64>,
    pub contact_area_mm2: Option<f64>,
    pub max_strain: Option<f64>,
    pub max_force_n: Option<f64>,
    pub linear_modulus_pa: Option<f64>,
    pub modulus_0_pa: Option<f64>,
    pub modulus_5_pa: Option<f64>,
    pub modulus_40_pa: Option<f64>,
    pub modulus_70_pa: Option<f64>,
    pub kv_k_pa: Option<f64>,
    pub kv_eta_pa_s: Option<f64>,
    pub kv_r2: Option<f64>,
    pub hc_k_pa: Option<f64>,
    pub hc_eta_pa_s: Option<f64>,
    pub hc_n: Option<f64>,
    pub hc_r2: Option<f64>,
    pub hysteresis_energy_j: Option<f64>,
}

/// A provisional estimate and the early decision's verdict on it (`certain_class`: the class
/// the policy was certain of, and the squeeze released; `None`: it squeezed on).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedProvisional {
    pub object_id: u64,
    pub attempt: u32,
    pub samples: u32,
    pub time_s: f64,
    pub hc_k_pa: Option<f64>,
    pub hc_k_se_pa: Option<f64>,
    pub hc_eta_pa_s: Option<f64>,
    pub hc_eta_se_pa_s: Option<f64>,
    pub hc_n: Option<f64>,
    pub hc_n_se: Option<f64>,
    pub max_strain: Option<f64>,
    pub max_force_n: Option<f64>,
    pub linear_modulus_pa: Option<f64>,
    pub certain_class: Option<String>,
}

impl RecordedProvisional {
    /// The record of the provisional estimator message `msg` answered with `certain_class`.
    pub fn from_msg(msg: &crate::ipc::EstimateMsg, certain_class: Option<&str>) -> Self {
        let f = |v: f64| finite(Some(v));
        RecordedProvisional {
            object_id: msg.object_id,
            attempt: msg.attempt,
            samples: msg.samples,
            time_s: msg.time_s,
            hc_k_pa: f(msg.hc_k_pa),
            hc_k_se_pa: f(msg.hc_k_se_pa),
            hc_eta_pa_s: f(msg.hc_eta_pa_s),
            hc_eta_se_pa_s: f(msg.hc_eta_se_pa_s),
            hc_n: f(msg.hc_n),
            hc_n_se: f(msg.hc_n_se),
            max_strain: f(msg.max_strain),
            max_force_n: f(msg.max_force_n),
            linear_modulus_pa: f(msg.linear_modulus_pa),
            certain_class: certain_class.map(str::to_string),
        }
    }
}

fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|x| x.is_finite())
}

impl RecordedEstimate {
    /// A rejected squeeze: no quantity, a reason.
    pub fn rejected(object_id: u64, attempt: u32, samples: u64, reason: &str) -> Self {
        RecordedEstimate {
            object_id,
            attempt,
            status: EstimateStatus::Rejected,
            reason: reason.to_string(),
            samples,
            contact_width_mm: None,
            l0_mm: None,
            contact_area_mm2: None,
            max_strain: None,
            max_force_n: None,
            linear_modulus_pa: None,
            modulus_0_pa: None,
            modulus_5_pa: None,
            modulus_40_pa: None,
            modulus_70_pa: None,
            kv_k_pa: None,
            kv_eta_pa_s: None,
            kv_r2: None,
            hc_k_pa: None,
            hc_eta_pa_s: None,
            hc_n: None,
            hc_r2: None,
            hysteresis_energy_j: None,
        }
    }

    /// The record of an estimate, with exactly the values the line's estimator message carries
    /// (non-finite values absent).
    pub fn from_estimate(object_id: u64, attempt: u32, e: &MaterialEstimate) -> Self {
        let modulus = |i: usize| finite(e.moduli[i].fit.map(|f| f.modulus_pa));
        let kv = e.kelvin_voigt.as_ref();
        let hc = e.hunt_crossley.as_ref();
        RecordedEstimate {
            status: EstimateStatus::Ok,
            reason: String::new(),
            samples: e.samples as u64,
            contact_width_mm: finite(Some(e.contact_width_mm)),
            l0_mm: finite(Some(e.l0_mm)),
            contact_area_mm2: finite(Some(e.contact_area_mm2)),
            max_strain: finite(Some(e.max_strain)),
            max_force_n: finite(Some(e.max_force_n)),
            linear_modulus_pa: finite(e.linear_modulus_pa),
            modulus_0_pa: modulus(0),
            modulus_5_pa: modulus(1),
            modulus_40_pa: modulus(2),
            modulus_70_pa: modulus(3),
            kv_k_pa: finite(kv.map(|k| k.k_pa)),
            kv_eta_pa_s: finite(kv.and_then(|k| k.eta_pa_s)),
            kv_r2: finite(kv.map(|k| k.r2)),
            hc_k_pa: finite(hc.map(|h| h.k_pa)),
            hc_eta_pa_s: finite(hc.and_then(|h| h.eta_pa_s)),
            hc_n: finite(hc.map(|h| h.n)),
            hc_r2: finite(hc.map(|h| h.r2)),
            hysteresis_energy_j: finite(e.hysteresis_energy_j),
            ..RecordedEstimate::rejected(object_id, attempt, 0, "")
        }
    }

    /// The record of the line's final estimator message.
    pub fn from_msg(msg: &crate::ipc::EstimateMsg) -> Self {
        let v = |x: f64| Some(x).filter(|x| x.is_finite());
        let status = match msg.status() {
            Some(crate::ipc::EstimateStatus::Ok) => EstimateStatus::Ok,
            _ => EstimateStatus::Rejected,
        };
        RecordedEstimate {
            object_id: msg.object_id,
            attempt: msg.attempt,
            status,
            reason: msg.reason_str().to_string(),
            samples: u64::from(msg.samples),
            contact_width_mm: v(msg.contact_width_mm),
            l0_mm: v(msg.l0_mm),
            contact_area_mm2: v(msg.contact_area_mm2),
            max_strain: v(msg.max_strain),
            max_force_n: v(msg.max_force_n),
            linear_modulus_pa: v(msg.linear_modulus_pa),
            modulus_0_pa: v(msg.moduli_pa[0]),
            modulus_5_pa: v(msg.moduli_pa[1]),
            modulus_40_pa: v(msg.moduli_pa[2]),
            modulus_70_pa: v(msg.moduli_pa[3]),
            kv_k_pa: v(msg.kv_k_pa),
            kv_eta_pa_s: v(msg.kv_eta_pa_s),
            kv_r2: v(msg.kv_r2),
            hc_k_pa: v(msg.hc_k_pa),
            hc_eta_pa_s: v(msg.hc_eta_pa_s),
            hc_n: v(msg.hc_n),
            hc_r2: v(msg.hc_r2),
            hysteresis_energy_j: v(msg.hysteresis_energy_j),
        }
    }

    /// Whether the estimator accepted the squeeze.
    pub fn is_ok(&self) -> bool {
        self.status == EstimateStatus::Ok
    }

    /// The quantities by name, in [`ESTIMATE_FIELDS`] order.
    pub fn quantities(&self) -> [(&'static str, Option<f64>); 18] {
        [
            ("contact_width_mm", self.contact_width_mm),
            ("l0_mm", self.l0_mm),
            ("contact_area_mm2", self.contact_area_mm2),
            ("max_strain", self.max_strain),
            ("max_force_n", self.max_force_n),
            ("linear_modulus_pa", self.linear_modulus_pa),
            ("modulus_0_pa", self.modulus_0_pa),
            ("modulus_5_pa", self.modulus_5_pa),
            ("modulus_40_pa", self.modulus_40_pa),
            ("modulus_70_pa", self.modulus_70_pa),
            ("kv_k_pa", self.kv_k_pa),
            ("kv_eta_pa_s", self.kv_eta_pa_s),
            ("kv_r2", self.kv_r2),
            ("hc_k_pa", self.hc_k_pa),
            ("hc_eta_pa_s", self.hc_eta_pa_s),
            ("hc_n", self.hc_n),
            ("hc_r2", self.hc_r2),
            ("hysteresis_energy_j", self.hysteresis_energy_j),
        ]
    }

    /// The first difference from `other` beyond `rel_tol` (relative to the larger magnitude):
    /// status, reason, sample count or a quantity, described for people; `None` when they agree.
    /// A reason cut to the line's 128-byte message field matches its full text.
    pub fn difference(&self, other: &RecordedEstimate, rel_tol: f64) -> Option<String> {
        if self.status != other.status {
            return Some(format!("status {:?} vs {:?}", self.status, other.status));
        }
        let (short, long) = if self.reason.len() <= other.reason.len() {
            (&self.reason, &other.reason)
        } else {
            (&other.reason, &self.reason)
        };
        let cut = short.len() == crate::record::REASON_BYTES && long.starts_with(short.as_str());
        if short != long && !cut {
            return Some(format!("reason '{}' vs '{}'", self.reason, other.reason));
        }
        if self.samples != other.samples {
            return Some(format!("samples {} vs {}", self.samples, other.samples));
        }
        for ((name, a), (_, b)) in self.quantities().iter().zip(other.quantities()) {
            match (a, b) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    let scale = a.abs().max(b.abs());
                    if (a - b).abs() > rel_tol * scale {
                        return Some(format!("{name} {a} vs {b}"));
                    }
                }
                _ => return Some(format!("{name} {a:?} vs {b:?}")),
            }
        }
        None
    }

    /// The estimate the orchestrator classifies and journals.
    pub fn to_estimate(&self) -> Estimate {
        Estimate::from_features(self)
    }
}

impl FeatureSource for RecordedEstimate {
    fn feature(&self, feature: Feature) -> Option<f64> {
        match feature {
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
        }
    }
}

/// What the cell decided for one object; written last for the object, it ends the object in
/// the file (the recorder finishes its chunk there).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    pub object_id: u64,
    /// The run's clock at the decision.
    pub time_s: f64,
    pub material: String,
    pub expected: Option<String>,
    pub class: Option<String>,
    pub bin: Option<String>,
    pub reason: Option<String>,
    /// The squeeze attempt whose estimate was classified (`None`: the last usable one).
    pub attempt: Option<u32>,
    pub policy_file: String,
    /// [`policy_sha256`] of the policy text the decision used.
    pub policy_sha256: String,
    pub squeeze_attempts: u32,
    pub place_attempts: u32,
    /// The early decision during the squeeze, if one was certain.
    #[serde(default)]
    pub early: Option<EarlyDecided>,
    pub timings: PhaseTimings,
    pub arrived_sim_s: f64,
}

impl Decision {
    /// The decision of a journal outcome made with the policy `policy_file` whose text hashes
    /// to `policy_sha256`, at `time_s` on the run's clock.
    pub fn from_outcome(o: &Outcome, time_s: f64, policy_file: &str, policy_sha256: &str) -> Self {
        Decision {
            object_id: o.object_id,
            time_s,
            material: o.material.clone(),
            expected: o.expected.clone(),
            class: o.class.clone(),
            bin: o.bin.clone(),
            reason: o.reason.clone(),
            attempt: None,
            policy_file: policy_file.to_string(),
            policy_sha256: policy_sha256.to_string(),
            squeeze_attempts: o.squeeze_attempts,
            place_attempts: o.place_attempts,
            early: o.early.clone(),
            timings: o.timings.clone(),
            arrived_sim_s: o.arrived_sim_s,
        }
    }

    /// The outcome record of this decision, with `estimate` (the one classified).
    pub fn to_outcome(&self, estimate: Option<Estimate>) -> Outcome {
        Outcome {
            object_id: self.object_id,
            material: self.material.clone(),
            expected: self.expected.clone(),
            class: self.class.clone(),
            bin: self.bin.clone(),
            reason: self.reason.clone(),
            squeeze_attempts: self.squeeze_attempts,
            place_attempts: self.place_attempts,
            estimate,
            early: self.early.clone(),
            timings: self.timings.clone(),
            arrived_sim_s: self.arrived_sim_s,
            wall_clock_unix_s: 0.0,
        }
    }
}

/// SHA-256 of a policy file's bytes, lower-case hex.
pub fn policy_sha256(text: &str) -> String {
    use std::fmt::Write;
    Sha256::digest(text.as_bytes())
        .iter()
        .fold(String::with_capacity(64), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// A policy file's text, recorded once per content so that a replay can classify with the
/// policy each object was decided on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyRecord {
    pub time_s: f64,
    pub file: String,
    pub sha256: String,
    pub text: String,
}

impl PolicyRecord {
    /// The record of `text` read from `file`.
    pub fn new(file: &str, text: &str, time_s: f64) -> Self {
        PolicyRecord {
            time_s,
            file: file.to_string(),
            sha256: policy_sha256(text),
            text: text.to_string(),
        }
    }
}

/// A state change of the orchestrator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateTransition {
    pub time_s: f64,
    pub object_id: Option<u64>,
    pub from: String,
    pub to: String,
}

/// A fault, injected or detected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaultRecord {
    pub time_s: f64,
    pub object_id: Option<u64>,
    pub kind: String,
    pub detail: String,
}

/// Severity of a [`LogLine`] (foxglove.Log's levels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogLevel {
    Debug,
    Info,
    Warning,
    Error,
}

/// One log line of a process.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogLine {
    pub time_s: f64,
    pub level: LogLevel,
    /// The process or module (`supervisor`, `estimator`).
    pub name: String,
    pub message: String,
}

impl LogLine {
    /// As foxglove.Log, stamped `origin_unix_s + time_s`.
    pub fn to_foxglove(&self, origin_unix_s: f64) -> foxglove::messages::Log {
        use foxglove::messages::log::Level;
        let ns = nanos(origin_unix_s + self.time_s);
        let level = match self.level {
            LogLevel::Debug => Level::Debug,
            LogLevel::Info => Level::Info,
            LogLevel::Warning => Level::Warning,
            LogLevel::Error => Level::Error,
        };
        foxglove::messages::Log {
            timestamp: Some(foxglove::messages::Timestamp::new(
                u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
                (ns % 1_000_000_000) as u32,
            )),
            level: level as i32,
            message: self.message.clone(),
            name: self.name.clone(),
            file: String::new(),
            line: 0,
        }
    }

    /// From foxglove.Log (the inverse of [`LogLine::to_foxglove`]).
    pub fn from_foxglove(log: &foxglove::messages::Log, origin_unix_s: f64) -> Self {
        use foxglove::messages::log::Level;
        let t = log
            .timestamp
            .map_or(0.0, |t| f64::from(t.sec()) + f64::from(t.nsec()) * 1e-9);
        let level = match Level::try_from(log.level) {
            Ok(Level::Debug) => LogLevel::Debug,
            Ok(Level::Warning) => LogLevel::Warning,
            Ok(Level::Error) | Ok(Level::Fatal) => LogLevel::Error,
            _ => LogLevel::Info,
        };
        LogLine {
            time_s: t - origin_unix_s,
            level,
            name: log.name.clone(),
            message: log.message.clone(),
        }
    }
}

/// Seconds to whole nanoseconds (0 for negative or non-finite times).
pub fn nanos(t_s: f64) -> u64 {
    if t_s.is_finite() && t_s > 0.0 {
        // Saturating float-to-int conversion.
        (t_s * 1e9).round() as u64
    } else {
        0
    }
}

/// One record of a run, by reference (what [`super::RecordSink`]s take).
#[derive(Clone, Copy, Debug)]
pub enum Record<'a> {
    SqueezeBegin(&'a SqueezeBegin),
    Sample(&'a RecordedSample),
    SqueezeEnd(&'a SqueezeEnd),
    Estimate(&'a RecordedEstimate),
    Provisional(&'a RecordedProvisional),
    Policy(&'a PolicyRecord),
    Decision(&'a Decision),
    State(&'a StateTransition),
    Fault(&'a FaultRecord),
    Log(&'a LogLine),
}

impl Record<'_> {
    /// The channel it goes on.
    pub fn topic(&self) -> Topic {
        match self {
            Record::SqueezeBegin(_) | Record::SqueezeEnd(_) => Topic::Squeezes,
            Record::Sample(_) => Topic::GripperSamples,
            Record::Estimate(_) => Topic::Estimates,
            Record::Provisional(_) => Topic::Provisionals,
            Record::Policy(_) => Topic::Policies,
            Record::Decision(_) => Topic::Decisions,
            Record::State(_) => Topic::States,
            Record::Fault(_) => Topic::Faults,
            Record::Log(_) => Topic::Log,
        }
    }
}

/// Turns records into channel messages: the bytes and the log time. Samples are logged on the
/// run's clock: their squeeze's `clock_s` plus their device time since its start; an estimate
/// at its squeeze's last logged time; everything else at its own `time_s`. All times are
/// offset by `origin_unix_s` (0: the run's clock starts at the Unix epoch).
#[derive(Clone, Debug, Default)]
pub struct Encoder {
    origin_unix_s: f64,
    /// The open squeeze: (object, attempt) → (clock_s - start_time_s), its last log time.
    squeezes: BTreeMap<(u64, u32), (f64, f64)>,
}

impl Encoder {
    pub fn new(origin_unix_s: f64) -> Self {
        Encoder {
            origin_unix_s,
            squeezes: BTreeMap::new(),
        }
    }

    /// Appends the message bytes of `record` to `buf` and returns its log time (ns).
    pub fn encode(&mut self, record: Record<'_>, buf: &mut Vec<u8>) -> Result<u64, RecordError> {
        let time_s = match record {
            Record::SqueezeBegin(b) => {
                let offset = if b.start_time_s.is_finite() {
                    b.clock_s - b.start_time_s
                } else {
                    b.clock_s
                };
                // Bounded: one entry per squeeze in flight (the oldest go when a run leaves
                // squeezes unfinished).
                if self.squeezes.len() >= 16 {
                    self.squeezes.pop_first();
                }
                self.squeezes
                    .insert((b.object_id, b.attempt), (offset, b.clock_s));
                serde_json::to_writer(&mut *buf, &SqueezeEventRef::Begin(b))?;
                b.clock_s
            }
            Record::Sample(s) => {
                let t = self.squeeze_time(s.object_id, s.attempt, s.time_s);
                serde_json::to_writer(&mut *buf, s)?;
                t
            }
            Record::SqueezeEnd(e) => {
                let t = self.squeeze_time(e.object_id, e.attempt, e.time_s);
                serde_json::to_writer(&mut *buf, &SqueezeEventRef::End(e))?;
                t
            }
            Record::Estimate(e) => {
                let t = self
                    .squeezes
                    .remove(&(e.object_id, e.attempt))
                    .map_or(0.0, |(_, last)| last);
                serde_json::to_writer(&mut *buf, e)?;
                t
            }
            Record::Provisional(p) => {
                let t = self.squeeze_time(p.object_id, p.attempt, p.time_s);
                serde_json::to_writer(&mut *buf, p)?;
                t
            }
            Record::Policy(p) => {
                serde_json::to_writer(&mut *buf, p)?;
                p.time_s
            }
            Record::Decision(d) => {
                serde_json::to_writer(&mut *buf, d)?;
                d.time_s
            }
            Record::State(s) => {
                serde_json::to_writer(&mut *buf, s)?;
                s.time_s
            }
            Record::Fault(f) => {
                serde_json::to_writer(&mut *buf, f)?;
                f.time_s
            }
            Record::Log(l) => {
                use foxglove::Encode;
                l.to_foxglove(self.origin_unix_s)
                    .encode(buf)
                    .map_err(|e| RecordError::Encode(e.to_string()))?;
                l.time_s
            }
        };
        Ok(nanos(self.origin_unix_s + time_s))
    }

    /// The run-clock time of a device time in a squeeze (and remembers it as the squeeze's
    /// last time); a squeeze without a begin logs at the device time.
    fn squeeze_time(&mut self, object_id: u64, attempt: u32, device_time_s: f64) -> f64 {
        match self.squeezes.get_mut(&(object_id, attempt)) {
            Some((offset, last)) => {
                if device_time_s.is_finite() {
                    *last = *offset + device_time_s;
                }
                *last
            }
            None => device_time_s,
        }
    }
}

/// [`SqueezeEvent`] by reference, for writing without a copy.
#[derive(Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
enum SqueezeEventRef<'a> {
    Begin(&'a SqueezeBegin),
    End(&'a SqueezeEnd),
}

/// An error writing or reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("encoding: {0}")]
    Encode(String),
    #[error("live view: {0}")]
    Live(String),
    #[error("{0}")]
    Invalid(String),
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn begin() -> SqueezeBegin {
        SqueezeBegin {
            object_id: 3,
            attempt: 1,
            device: Device::Robotiq2F85,
            clock_s: 100.0,
            start_time_s: 0.0,
            start_width_mm: 78.0,
            thickness_mm: Some(73.0),
            contact_area_mm2: Some(825.0),
            speed_mm_s: Some(1.6),
            target_strain: Some(0.8),
            force_limit_n: Some(50.0),
        }
    }

    /// The keys of every message are exactly its schema's properties (and the required ones
    /// are present).
    #[test]
    fn messages_match_their_json_schemas() {
        let sample = RecordedSample::from_raw(
            3,
            1,
            Device::Force,
            RawSample {
                time_s: 0.5,
                width_mm: f64::NAN,
                effort: 2.0,
            },
        );
        let estimate = RecordedEstimate::rejected(3, 1, 12, "no contact");
        let decision = Decision {
            object_id: 3,
            time_s: 120.0,
            material: "steel_can".into(),
            expected: Some("metal".into()),
            class: None,
            bin: Some("reject".into()),
            reason: Some("squeeze: estimate rejected".into()),
            attempt: Some(1),
            policy_file: "policies/recycling.yaml".into(),
            policy_sha256: policy_sha256("x"),
            squeeze_attempts: 2,
            place_attempts: 1,
            early: Some(EarlyDecided {
                class: "metal".into(),
                attempt: 1,
                at_s: 0.4,
                samples: 120,
            }),
            timings: PhaseTimings::default(),
            arrived_sim_s: 90.0,
        };
        let mut msg = crate::ipc::EstimateMsg::absent(3, 1, crate::ipc::EstimateKind::Provisional);
        msg.hc_k_pa = 2.0e5;
        msg.hc_k_se_pa = 1.0e3;
        msg.samples = 120;
        msg.time_s = 0.4;
        let provisional = RecordedProvisional::from_msg(&msg, Some("metal"));
        let policy = PolicyRecord::new("p.yaml", "version: 1\n", 1.0);
        let state = StateTransition {
            time_s: 1.0,
            object_id: None,
            from: "idle".into(),
            to: "waiting".into(),
        };
        let fault = FaultRecord {
            time_s: 1.0,
            object_id: Some(2),
            kind: "nan_samples".into(),
            detail: String::new(),
        };
        let b = begin();
        let end = SqueezeEnd {
            object_id: 3,
            attempt: 1,
            time_s: f64::NAN,
            aborted: true,
        };
        let records = [
            Record::SqueezeBegin(&b),
            Record::SqueezeEnd(&end),
            Record::Sample(&sample),
            Record::Estimate(&estimate),
            Record::Provisional(&provisional),
            Record::Decision(&decision),
            Record::Policy(&policy),
            Record::State(&state),
            Record::Fault(&fault),
        ];
        let mut encoder = Encoder::new(0.0);
        for record in records {
            let mut buf = Vec::new();
            encoder.encode(record, &mut buf).unwrap();
            let message: Value = serde_json::from_slice(&buf).unwrap();
            let (encoding, data) = record.topic().schema();
            assert_eq!(encoding, "jsonschema");
            let schema: Value = serde_json::from_slice(&data).unwrap();
            let properties = schema["properties"].as_object().unwrap();
            for key in message.as_object().unwrap().keys() {
                assert!(
                    properties.contains_key(key),
                    "{:?}: {key} not in the schema",
                    record.topic()
                );
            }
            for key in schema["required"].as_array().unwrap() {
                assert!(
                    message.get(key.as_str().unwrap()).is_some(),
                    "{:?}: required {key} missing",
                    record.topic()
                );
            }
        }
        // Every property of the estimate and decision schemas is written.
        for (record, topic) in [
            (Record::Estimate(&estimate), Topic::Estimates),
            (Record::Decision(&decision), Topic::Decisions),
        ] {
            let mut buf = Vec::new();
            encoder.encode(record, &mut buf).unwrap();
            let message: Value = serde_json::from_slice(&buf).unwrap();
            let schema: Value = serde_json::from_slice(&topic.schema().1).unwrap();
            assert_eq!(
                schema["properties"].as_object().unwrap().len(),
                message.as_object().unwrap().len()
            );
        }
    }

    #[test]
    fn samples_are_logged_on_the_run_clock_and_estimates_at_the_squeeze_end() {
        let mut encoder = Encoder::new(0.0);
        let mut buf = Vec::new();
        let b = begin();
        assert_eq!(
            encoder.encode(Record::SqueezeBegin(&b), &mut buf).unwrap(),
            100_000_000_000
        );
        let s = RecordedSample::from_raw(
            3,
            1,
            Device::Robotiq2F85,
            RawSample {
                time_s: 2.5,
                width_mm: 70.0,
                effort: 0.2,
            },
        );
        assert_eq!(
            encoder.encode(Record::Sample(&s), &mut buf).unwrap(),
            102_500_000_000
        );
        let e = RecordedEstimate::rejected(3, 1, 1, "x");
        assert_eq!(
            encoder.encode(Record::Estimate(&e), &mut buf).unwrap(),
            102_500_000_000
        );
        // A sample of an unknown squeeze is logged at its device time.
        let other = RecordedSample { object_id: 9, ..s };
        assert_eq!(
            encoder.encode(Record::Sample(&other), &mut buf).unwrap(),
            2_500_000_000
        );
    }

    #[test]
    fn log_lines_round_trip_through_foxglove_log() {
        use foxglove::{Decode, Encode};
        let line = LogLine {
            time_s: 12.25,
            level: LogLevel::Warning,
            name: "supervisor".into(),
            message: "estimator restarted".into(),
        };
        let mut buf = Vec::new();
        line.to_foxglove(1.0e9).encode(&mut buf).unwrap();
        let back = foxglove::messages::Log::decode(buf.as_slice()).unwrap();
        let back = LogLine::from_foxglove(&back, 1.0e9);
        assert_eq!(back.level, line.level);
        assert_eq!(
            (back.name.as_str(), back.message.as_str()),
            ("supervisor", "estimator restarted")
        );
        assert!((back.time_s - 12.25).abs() < 1e-6);
        assert_eq!(Topic::Log.schema().0, "protobuf");
        assert!(!Topic::Log.schema().1.is_empty());
    }

    #[test]
    fn topics_are_found_from_channel_names() {
        for t in Topic::ALL {
            assert_eq!(
                Topic::from_channel(&format!("/sortcell/line1/gen3/{}", t.suffix())),
                Some(t)
            );
        }
        assert_eq!(Topic::from_channel("/sortcell/line1/gen3/heartbeat"), None);
    }

    #[test]
    fn policy_hash_is_sha256_of_the_bytes() {
        // The SHA-256 of "abc" (FIPS 180-2 example).
        assert_eq!(
            policy_sha256("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>(),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            -1e3f64..1e3,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Samples read back bit for bit, non-finite values included.
        #[test]
        fn samples_round_trip_exactly(t in any_f64(), w in any_f64(), e in any_f64(), id: u64, attempt: u32) {
            let s = RecordedSample { object_id: id, attempt, time_s: t, width_mm: w, effort: e, force_n: e * 3.0 };
            let text = serde_json::to_vec(&s).unwrap();
            let back: RecordedSample = serde_json::from_slice(&text).unwrap();
            for (a, b) in [(s.time_s, back.time_s), (s.width_mm, back.width_mm), (s.effort, back.effort), (s.force_n, back.force_n)] {
                prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{} -> {}", a, b);
            }
            prop_assert_eq!((back.object_id, back.attempt), (id, attempt));
        }

        /// The direct reader and serde_json agree on every sample the encoder writes, and the
        /// direct path is the one taken.
        #[test]
        fn samples_read_directly_as_serde_reads_them(t in any_f64(), w in any_f64(), e in any_f64(), id: u64, attempt: u32) {
            let s = RecordedSample { object_id: id, attempt, time_s: t, width_mm: w, effort: e, force_n: -e };
            let text = serde_json::to_vec(&s).unwrap();
            let direct = RecordedSample::from_own_json(&text);
            prop_assert!(direct.is_some(), "{}", String::from_utf8_lossy(&text));
            let direct = direct.unwrap();
            let serde: RecordedSample = serde_json::from_slice(&text).unwrap();
            let bits = |s: &RecordedSample| [s.time_s, s.width_mm, s.effort, s.force_n].map(|v| if v.is_nan() { u64::MAX } else { v.to_bits() });
            prop_assert_eq!(bits(&direct), bits(&serde));
            prop_assert_eq!((direct.object_id, direct.attempt), (id, attempt));
        }

        /// Estimate quantities read back bit for bit.
        #[test]
        fn estimates_round_trip_exactly(k in 1.0f64..1e7, eta in -1e5f64..1e5, n in 0.01f64..10.0) {
            let mut e = RecordedEstimate::rejected(1, 0, 100, "");
            e.status = EstimateStatus::Ok;
            e.hc_k_pa = Some(k);
            e.hc_eta_pa_s = Some(eta);
            e.hc_n = Some(n);
            let back: RecordedEstimate = serde_json::from_slice(&serde_json::to_vec(&e).unwrap()).unwrap();
            prop_assert_eq!(&back, &e);
            prop_assert!(back.difference(&e, 0.0).is_none());
        }
    }

    #[test]
    fn samples_in_another_form_are_read_through_serde_or_refused() {
        let spaced = br#"{ "attempt": 1, "object_id": 2, "time_s": 1, "width_mm": "inf", "effort": 0.5, "force_n": 2 }"#;
        assert!(RecordedSample::from_own_json(spaced).is_none());
        let s = RecordedSample::from_json(spaced).unwrap();
        assert_eq!(
            (s.object_id, s.attempt, s.time_s, s.width_mm),
            (2, 1, 1.0, f64::INFINITY)
        );
        let bad = br#"{"object_id":2,"attempt":1,"time_s":"soon","width_mm":1.0,"effort":0.5,"force_n":2.0}"#;
        assert!(RecordedSample::from_json(bad).is_err());
        let trailing = br#"{"object_id":2,"attempt":1,"time_s":1.0,"width_mm":1.0,"effort":0.5,"force_n":2.0,"x":1}"#;
        assert!(RecordedSample::from_own_json(trailing).is_none());
    }

    #[test]
    fn differences_are_named() {
        let mut a = RecordedEstimate::rejected(1, 0, 100, "");
        a.status = EstimateStatus::Ok;
        a.hc_k_pa = Some(15000.0);
        let mut b = a.clone();
        b.hc_k_pa = Some(15000.0 * (1.0 + 1e-12));
        assert!(a.difference(&b, 1e-9).is_none());
        b.hc_k_pa = Some(15001.0);
        assert!(a.difference(&b, 1e-9).unwrap().starts_with("hc_k_pa"));
        b.hc_k_pa = None;
        assert!(a.difference(&b, 1e-9).is_some());
        let long = "x".repeat(200);
        let cut = RecordedEstimate::rejected(1, 0, 5, &long[..crate::record::REASON_BYTES]);
        assert!(RecordedEstimate::rejected(1, 0, 5, &long)
            .difference(&cut, 1e-9)
            .is_none());
    }
}

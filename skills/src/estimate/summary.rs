//! The JSON view of an estimate that the CLI prints (the lead adds file, device and class).
//!
//! - [`EstimateSummary`]: `samples`, `contact_width_mm`, `contact_area_mm2`, `max_strain`,
//!   `max_force_n`, `linear_modulus_pa`, `moduli_pa`, `kelvin_voigt`, `hunt_crossley`,
//!   `hysteresis_energy_j`, in that order; missing parts serialise as `null`.
//! - [`ModuliSummary`]: the local moduli keyed by strain: `"0.00"`, `"0.05"`, `"0.40"`, `"0.70"`.

use serde::Serialize;

use super::{HuntCrossley, KelvinVoigt, MaterialEstimate};

/// The JSON-able summary of a [`MaterialEstimate`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EstimateSummary {
    pub samples: usize,
    pub contact_width_mm: f64,
    pub contact_area_mm2: f64,
    pub max_strain: f64,
    pub max_force_n: f64,
    pub linear_modulus_pa: Option<f64>,
    pub moduli_pa: ModuliSummary,
    pub kelvin_voigt: Option<KelvinVoigt>,
    pub hunt_crossley: Option<HuntCrossley>,
    pub hysteresis_energy_j: Option<f64>,
}

/// Local moduli (Pa) at 0, 5, 40 and 70 % strain.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ModuliSummary {
    #[serde(rename = "0.00")]
    pub at_0_pa: Option<f64>,
    #[serde(rename = "0.05")]
    pub at_5_pa: Option<f64>,
    #[serde(rename = "0.40")]
    pub at_40_pa: Option<f64>,
    #[serde(rename = "0.70")]
    pub at_70_pa: Option<f64>,
}

impl MaterialEstimate {
    /// The summary the CLI prints as JSON.
    pub fn summary(&self) -> EstimateSummary {
        let m = self.moduli.map(|m| m.fit.map(|f| f.modulus_pa));
        EstimateSummary {
            samples: self.samples,
            contact_width_mm: self.contact_width_mm,
            contact_area_mm2: self.contact_area_mm2,
            max_strain: self.max_strain,
            max_force_n: self.max_force_n,
            linear_modulus_pa: self.linear_modulus_pa,
            moduli_pa: ModuliSummary {
                at_0_pa: m[0],
                at_5_pa: m[1],
                at_40_pa: m[2],
                at_70_pa: m[3],
            },
            kelvin_voigt: self.kelvin_voigt,
            hunt_crossley: self.hunt_crossley,
            hysteresis_energy_j: self.hysteresis_energy_j,
        }
    }
}

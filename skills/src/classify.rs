//! Classifying an estimate: the policy reads a [`MaterialEstimate`]'s features.

use crate::estimate::MaterialEstimate;
use crate::policy::{Feature, FeatureSource};

impl FeatureSource for MaterialEstimate {
    fn feature(&self, feature: Feature) -> Option<f64> {
        let hc = self.hunt_crossley.as_ref();
        let kv = self.kelvin_voigt.as_ref();
        match feature {
            Feature::HcKPa => hc.map(|h| h.k_pa),
            Feature::HcEtaPaS => hc.and_then(|h| h.eta_pa_s),
            Feature::HcN => hc.map(|h| h.n),
            Feature::HcR2 => hc.map(|h| h.r2),
            Feature::KvKPa => kv.map(|k| k.k_pa),
            Feature::KvEtaPaS => kv.and_then(|k| k.eta_pa_s),
            Feature::LinearModulusPa => self.linear_modulus_pa,
            Feature::MaxStrain => Some(self.max_strain),
            Feature::MaxForceN => Some(self.max_force_n),
            Feature::HysteresisEnergyJ => self.hysteresis_energy_j,
        }
    }
}

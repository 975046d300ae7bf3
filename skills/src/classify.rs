//! The classify skill: the policy reads an estimate's features and names the class and bin.
//!
//! [`classify`] is [`Policy::classify`] over any [`FeatureSource`]; [`MaterialEstimate`] is one
//! (every [`Feature`] the estimator computes, here and nowhere else).
//!
//! During a squeeze, [`certain_class`] is [`Policy::certain_class`] over a provisional estimate's
//! intervals, once its fit separates `eta` from `K`: what the final estimate would be if the squeeze stopped
//! now. The Hunt-Crossley K, eta and n: the estimate plus and minus `sigmas` standard errors (the
//! model's parameters do not depend on where the squeeze stops). The maximum strain and force:
//! at least what they are now (a squeeze that went on would reach more; so a soft item is never
//! taken for "too stiff" because it was stopped early). The linear modulus: its value now (the
//! final estimate of a squeeze stopped now has it). The fit's R², Kelvin-Voigt and the
//! hysteresis energy (the release is still to come): unbounded, so a box that names them is
//! never certain.

use crate::estimate::{HcErrors, MaterialEstimate};
use crate::policy::{Classification, Feature, FeatureSource, IntervalSource, Policy};

/// The class and bin of an estimate under `policy`.
pub fn classify(policy: &Policy, estimate: &dyn FeatureSource) -> Classification {
    policy.classify(estimate)
}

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

/// The class an estimate with the Hunt-Crossley fit's standard errors `errors` certainly has at
/// `sigmas` standard errors (module doc), or `None` while it is not certain. Never before the
/// fit tells `eta` from `K` (after a speed change, or with a release): until then its `K` is
/// `K + eta rate`, a biased estimate however small its error. `features` is a provisional
/// estimate, in process or as the estimator published it.
pub fn certain_class(
    policy: &Policy,
    features: &dyn FeatureSource,
    errors: Option<&HcErrors>,
    sigmas: f64,
) -> Option<Classification> {
    let errors = errors?;
    errors.eta_pa_s?;
    policy.certain_class(&ProvisionalIntervals {
        features,
        errors,
        sigmas,
    })
}

/// A provisional estimate's intervals at `sigmas` standard errors (module doc).
#[derive(Clone, Copy)]
struct ProvisionalIntervals<'a> {
    features: &'a dyn FeatureSource,
    errors: &'a HcErrors,
    sigmas: f64,
}

impl IntervalSource for ProvisionalIntervals<'_> {
    fn interval(&self, feature: Feature) -> Option<(f64, f64)> {
        let errors = self.errors;
        let around = |x: f64, se: f64| (x - self.sigmas * se, x + self.sigmas * se);
        if matches!(
            feature,
            Feature::HcR2 | Feature::KvKPa | Feature::KvEtaPaS | Feature::HysteresisEnergyJ
        ) {
            return Some((f64::NEG_INFINITY, f64::INFINITY));
        }
        let value = self.features.feature(feature)?;
        match feature {
            Feature::HcKPa => Some(around(value, errors.k_pa)),
            Feature::HcEtaPaS => Some(around(value, errors.eta_pa_s?)),
            Feature::HcN => Some(around(value, errors.n)),
            Feature::MaxStrain | Feature::MaxForceN => Some((value, f64::INFINITY)),
            // The linear modulus (the others returned above).
            _ => Some((value, value)),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::pick::{approach, grasp};
    use crate::squeeze::squeeze_and_estimate;
    use crate::test_cell::{cell, pick_plan, squeeze_plan};
    use robots::device::{Device, Gripper, ObjectSource};

    const POLICY: &str = include_str!("../../policies/recycling.yaml");

    #[test]
    fn the_waste_set_classifies_into_its_classes_in_process() {
        let policy = Policy::from_yaml_str(POLICY).unwrap();
        let names = [
            "small_box",
            "carton",
            "small_bottle",
            "aluminium_can",
            "steel_can",
        ];
        let mut c = cell(Device::Robotiq2F85, &names);
        let plan = pick_plan(Device::Robotiq2F85);
        for _ in names {
            let object = c.conveyor.next_object().unwrap().unwrap();
            approach(&mut c.arm, &mut c.gripper, &plan, &object).unwrap();
            grasp(&mut c.gripper, &plan, &object).unwrap();
            let (_, estimate) =
                squeeze_and_estimate(&mut c.gripper, &squeeze_plan(1.6), &object).unwrap();
            let got = classify(&policy, &estimate.unwrap());
            let (_, truth) = c.truth(object.id).unwrap();
            assert_eq!(Some(got.class), truth, "object {}", object.id);
            c.gripper.open().unwrap();
        }
    }
}

//! One simulated object in the gripper: a grasp's own parameters and its deformation state.
//!
//! [`SimObject`] draws its law around the material's table values once per grasp (the
//! grasp-to-grasp spread), then tracks how it was deformed: the largest strain reached (beyond
//! the elastic limit the excess stays as a permanent crush, so the rest length shortens) and
//! where its surface is while it springs back (at most `recovery_mm_s`). The simulated devices
//! call [`SimObject::step`] once per time step with the gap between their compressing surfaces.
//!
//! Strain is engineering strain on the initial thickness L0, eps = (L0 - gap) / L0. Once crushed
//! (peak strain eps_pk beyond the limit eps_lim, permanent strain eps_p = eps_pk - eps_lim), the
//! item unloads and reloads below eps_pk along the law evaluated at
//! eps_pk (eps - eps_p) / (eps_pk - eps_p): continuous at eps_pk, zero at the new rest length.

use crate::device::contact_area_mm2;

use super::material::{Law, Material};
use super::noise::Noise;

/// An object instance being squeezed.
#[derive(Clone, Debug, PartialEq)]
pub struct SimObject {
    material: String,
    class: Option<String>,
    law: Law,
    thickness_mm: f64,
    face_mm: Option<(f64, f64)>,
    elastic_limit_strain: Option<f64>,
    recovery_mm_s: Option<f64>,
    peak_strain: f64,
    surface_mm: f64,
}

impl SimObject {
    /// A grasp of `material` whose law is drawn around the table values with the material's
    /// spread (deterministic for `seed`).
    pub fn grasp(material: &Material, seed: u64) -> SimObject {
        let mut noise = Noise::new(seed);
        let s = material.spread;
        let mut factor = |rel: f64| 1.0 + rel * noise.clipped_standard_normal(s.clip_sigma);
        let (k, eta, n) = (factor(s.k_rel), factor(s.eta_rel), factor(s.n_rel));
        SimObject {
            law: material.law.scaled(k, eta, n),
            ..SimObject::nominal(material)
        }
    }

    /// A grasp of `material` with exactly the table values (no spread).
    pub fn nominal(material: &Material) -> SimObject {
        SimObject {
            material: material.name.clone(),
            class: material.class.clone(),
            law: material.law,
            thickness_mm: material.thickness_mm,
            face_mm: material.face_mm,
            elastic_limit_strain: material.elastic_limit_strain,
            recovery_mm_s: material.recovery_mm_s,
            peak_strain: 0.0,
            surface_mm: material.thickness_mm,
        }
    }

    pub fn material(&self) -> &str {
        &self.material
    }

    pub fn class(&self) -> Option<&str> {
        self.class.as_deref()
    }

    /// This grasp's law (the table values with the drawn spread).
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// Initial thickness L0 (mm), what the vision stub reports.
    pub fn thickness_mm(&self) -> f64 {
        self.thickness_mm
    }

    pub fn face_mm(&self) -> Option<(f64, f64)> {
        self.face_mm
    }

    /// Contact area (mm²) with a pad: the smaller of the pad and the object's face.
    pub fn contact_area_mm2(&self, pad_area_mm2: f64) -> f64 {
        contact_area_mm2(pad_area_mm2, self.face_mm)
    }

    /// Largest strain reached so far.
    pub fn peak_strain(&self) -> f64 {
        self.peak_strain
    }

    /// Strain that stays after unloading (0 unless crushed beyond the elastic limit).
    pub fn permanent_strain(&self) -> f64 {
        match self.elastic_limit_strain {
            Some(limit) => (self.peak_strain - limit).max(0.0),
            None => 0.0,
        }
    }

    pub fn is_crushed(&self) -> bool {
        self.permanent_strain() > 0.0
    }

    /// Unloaded thickness now (mm): L0, or shorter once crushed.
    pub fn rest_mm(&self) -> f64 {
        self.thickness_mm * (1.0 - self.permanent_strain())
    }

    /// Where the free surface is now (mm): the rest length, or less while springing back.
    pub fn surface_mm(&self) -> f64 {
        self.surface_mm
    }

    /// Stress (Pa) the law gives at `gap_mm` closing at `closing_rate_mm_s`, assuming contact,
    /// on the current unloading/reloading branch (see the module doc).
    pub fn stress_pa(&self, gap_mm: f64, closing_rate_mm_s: f64) -> f64 {
        let strain = (self.thickness_mm - gap_mm) / self.thickness_mm;
        let rate = closing_rate_mm_s / self.thickness_mm;
        let (peak, permanent) = (self.peak_strain, self.permanent_strain());
        if permanent > 0.0 && strain < peak {
            let gain = peak / (peak - permanent);
            self.law.stress_pa(gain * (strain - permanent), gain * rate)
        } else {
            self.law.stress_pa(strain, rate)
        }
    }

    /// Advances the object by `dt_s` with the compressing surfaces at `gap_mm`, closing at
    /// `closing_rate_mm_s` (negative while opening); returns the contact stress (Pa, >= 0).
    ///
    /// The surface springs back towards the rest length at most at `recovery_mm_s`; while the
    /// gap is wider than the surface there is no contact (zero stress).
    pub fn step(&mut self, gap_mm: f64, closing_rate_mm_s: f64, dt_s: f64) -> f64 {
        let rest = self.rest_mm();
        let free = match self.recovery_mm_s {
            Some(v) => (self.surface_mm + v * dt_s.max(0.0)).min(rest),
            None => rest,
        };
        if gap_mm >= free {
            self.surface_mm = free;
            return 0.0;
        }
        self.surface_mm = gap_mm;
        let strain = (self.thickness_mm - gap_mm) / self.thickness_mm;
        self.peak_strain = self.peak_strain.max(strain);
        self.stress_pa(gap_mm, closing_rate_mm_s)
    }

    /// [`SimObject::step`] as a force (N) on a pad of `pad_area_mm2`.
    pub fn step_force_n(
        &mut self,
        gap_mm: f64,
        closing_rate_mm_s: f64,
        dt_s: f64,
        pad_area_mm2: f64,
    ) -> f64 {
        self.step(gap_mm, closing_rate_mm_s, dt_s) * self.contact_area_mm2(pad_area_mm2) * 1e-6
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::sim::material::{HuntCrossley, Spread};
    use proptest::prelude::*;

    fn material(hc: HuntCrossley, limit: Option<f64>, recovery: Option<f64>) -> Material {
        Material {
            name: "m".into(),
            class: Some("paper".into()),
            law: Law::HuntCrossley(hc),
            thickness_mm: 50.0,
            face_mm: Some((20.0, 30.0)),
            spread: Spread::default(),
            elastic_limit_strain: limit,
            recovery_mm_s: recovery,
        }
    }

    const HC: HuntCrossley = HuntCrossley {
        k_pa: 20000.0,
        eta_pa_s: 10000.0,
        n: 1.5,
    };

    #[test]
    fn force_equals_the_hunt_crossley_law() {
        let mut o = SimObject::nominal(&material(HC, None, None));
        // gap 30 of 50 mm: strain 0.4; closing 2 mm/s: rate 0.04 /s; area min(825, 600) = 600.
        let f = o.step_force_n(30.0, 2.0, 0.01, 825.0);
        let expected = 0.4_f64.powf(1.5) * (20000.0 + 10000.0 * 0.04) * 600e-6;
        assert!((f - expected).abs() < 1e-12, "{f} vs {expected}");
        assert_eq!(o.step_force_n(50.0, 0.0, 0.01, 825.0), 0.0);
    }

    #[test]
    fn elastic_items_recover_fully_and_crushed_ones_lose_contact_earlier() {
        let mut elastic = SimObject::nominal(&material(HC, None, None));
        elastic.step(20.0, 1.0, 0.1);
        assert!(!elastic.is_crushed());
        assert_eq!(elastic.rest_mm(), 50.0);
        assert!(elastic.step(45.0, -1.0, 0.1) > 0.0);

        let mut can = SimObject::nominal(&material(HC, Some(0.2), None));
        let before = can.step(25.0, 0.0, 0.1); // strain 0.5: permanent 0.3
        assert!(can.is_crushed());
        assert!((can.permanent_strain() - 0.3).abs() < 1e-12);
        assert!((can.rest_mm() - 35.0).abs() < 1e-9);
        // Continuous at the peak, zero from the new rest length on, no contact above it.
        assert!((can.step(25.0, 0.0, 0.1) - before).abs() < 1e-9);
        assert!(can.step(34.0, 0.0, 0.1) > 0.0);
        assert_eq!(can.step(35.5, 0.0, 0.1), 0.0);
        assert_eq!(can.step(45.0, 0.0, 0.1), 0.0);
        // Reloading retraces the unloading branch, then the virgin curve beyond the peak.
        let mid = can.stress_pa(30.0, 0.0);
        assert!(mid > 0.0 && mid < before);
        assert_eq!(can.step(20.0, 0.0, 0.1), HC.stress_pa(0.6, 0.0));
    }

    #[test]
    fn slow_recovery_loses_contact_while_the_jaws_open_faster() {
        let mut o = SimObject::nominal(&material(HC, None, Some(1.0)));
        assert!(o.step(30.0, 2.0, 0.1) > 0.0);
        // Jaws open at 5 mm/s, the surface follows at 1 mm/s: no contact after the first step.
        assert_eq!(o.step(30.5, -5.0, 0.1), 0.0);
        assert!((o.surface_mm() - 30.1).abs() < 1e-12);
        // Jaws stop: the surface catches up with them and pushes again.
        for _ in 0..4 {
            o.step(30.5, 0.0, 0.1);
        }
        assert!(o.step(30.5, 0.0, 0.1) > 0.0);
        assert_eq!(o.surface_mm(), 30.5);
    }

    #[test]
    fn grasps_differ_and_are_deterministic() {
        let m = material(HC, None, None);
        let (a, b, c) = (
            SimObject::grasp(&m, 1),
            SimObject::grasp(&m, 1),
            SimObject::grasp(&m, 2),
        );
        assert_eq!(a, b);
        assert_ne!(a.law(), c.law());
        let none = Material {
            spread: Spread::NONE,
            ..m
        };
        assert_eq!(SimObject::grasp(&none, 3).law(), &none.law);
    }

    #[test]
    fn spread_statistics_match_the_table() {
        let m = material(HC, None, None);
        let draws: Vec<HuntCrossley> = (0..4000)
            .map(|seed| match SimObject::grasp(&m, seed).law {
                Law::HuntCrossley(hc) => hc,
                Law::Stiffening(_) => unreachable!(),
            })
            .collect();
        let rel_std = |f: &dyn Fn(&HuntCrossley) -> f64, table: f64| {
            let xs: Vec<f64> = draws.iter().map(|d| f(d) / table - 1.0).collect();
            let mean = xs.iter().sum::<f64>() / xs.len() as f64;
            let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
            let max = xs.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
            (mean, std, max)
        };
        for (f, table, rel) in [
            (
                &(|d: &HuntCrossley| d.k_pa) as &dyn Fn(&HuntCrossley) -> f64,
                HC.k_pa,
                0.03,
            ),
            (&|d: &HuntCrossley| d.eta_pa_s, HC.eta_pa_s, 0.10),
            (&|d: &HuntCrossley| d.n, HC.n, 0.03),
        ] {
            let (mean, std, max) = rel_std(f, table);
            assert!(mean.abs() < 0.1 * rel, "{mean}");
            assert!((std / rel - 1.0).abs() < 0.06, "{std} vs {rel}");
            assert!(max <= 4.0 * rel + 1e-12, "{max}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Loading then unloading a crushed item: stress never negative, never above the
        /// loading stress at the same gap, zero at and above the new rest length.
        #[test]
        fn unloading_is_bounded_by_loading(limit in 0.05..0.5_f64, peak in 0.05..0.9_f64, n in 0.3..4.0_f64) {
            let hc = HuntCrossley { n, ..HC };
            let mut o = SimObject::nominal(&material(hc, Some(limit), None));
            let steps = 100;
            let gaps: Vec<f64> = (0..=steps).map(|i| 50.0 * (1.0 - peak * i as f64 / steps as f64)).collect();
            let loading: Vec<f64> = gaps.iter().map(|&g| o.step(g, 0.0, 0.01)).collect();
            for (g, l) in gaps.iter().zip(&loading).rev() {
                let u = o.step(*g, 0.0, 0.01);
                prop_assert!(u >= 0.0 && u <= l + 1e-9);
                if *g >= o.rest_mm() {
                    prop_assert_eq!(u, 0.0);
                }
            }
        }
    }
}

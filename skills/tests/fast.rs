//! The fast squeeze on the simulator (issue: fast sorting): the profiled squeeze of
//! config/cell_fast.yaml (131.33 mm/s, then 40 mm/s from 32 N but not before 8 % strain) tells
//! K from eta within the compression, on the 2F-85's 10 mA current counts and on a force device, and the early decision
//! of policies/recycling_fast.yaml never picks a wrong class.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
use robots::device::{Device, Gripper, SpeedChange, SqueezeCommand, SqueezeProfile, StopCondition};
use robots::sim::gripper::SimGripper;
use robots::sim::material::{HuntCrossley, Law, Material, MaterialLibrary, Spread};
use robots::sim::object::SimObject;
use robots::sim::simulate_object_squeeze;
use skills::classify::classify;
use skills::decide::EarlyDecision;
use skills::estimate::{estimate, EstimateOptions, MIN_FIT_SAMPLES};
use skills::policy::Policy;
use skills::squeeze::{estimate_options, SqueezeStart, SqueezeWatch};

const LIBRARY: &str = include_str!("../../config/materials.yaml");
const FAST_POLICY: &str = include_str!("../../policies/recycling_fast.yaml");
const WASTE: [&str; 7] = robots::sim::conveyor::WASTE_SORTING_SET;

/// The fast cell's squeeze: 131.33 mm/s, 40 mm/s from 32 N (not before 8 % strain), to 80 %
/// strain or 60 N.
fn fast_command(thickness_mm: f64) -> SqueezeCommand {
    SqueezeCommand {
        speed_mm_s: FULL_SPEED_MM_S,
        profile: SqueezeProfile::with_changes(&[SpeedChange {
            at_strain: None,
            at_force_n: Some(32.0),
            not_before_strain: Some(0.08),
            speed_mm_s: 40.0,
        }])
        .unwrap(),
        stop: StopCondition::strain_or_force(0.8, 60.0),
        thickness_mm: Some(thickness_mm),
    }
}

const FULL_SPEED_MM_S: f64 = 131.33;

/// The fast cell's squeeze started at `speed_mm_s` instead, its profile scaled to it
/// ([`SqueezeProfile::scaled`], as `sortcell bench throughput` does).
fn command_started_at(thickness_mm: f64, speed_mm_s: f64) -> SqueezeCommand {
    let fast = fast_command(thickness_mm);
    SqueezeCommand {
        speed_mm_s,
        profile: fast.profile.scaled(
            speed_mm_s / FULL_SPEED_MM_S,
            &Device::Robotiq2F85.speed_range_mm_s(),
        ),
        ..fast
    }
}

/// Relative K and eta errors of one simulated fast squeeze of `object`, or `None` when its
/// release keeps contact (the case the release already separates, not tested here) or eta times
/// the starting rate is below 2 % of K. A fit without eta is an error of 100 %.
fn fast_errors(object: SimObject, device: Device, noise_seed: Option<u64>) -> Option<(f64, f64)> {
    let cmd = fast_command(object.thickness_mm());
    squeeze_errors(object, device, &cmd, noise_seed)
}

/// [`fast_errors`] for the squeeze `cmd`.
fn squeeze_errors(
    object: SimObject,
    device: Device,
    cmd: &SqueezeCommand,
    noise_seed: Option<u64>,
) -> Option<(f64, f64)> {
    let Law::HuntCrossley(truth) = *object.law() else {
        panic!("a Hunt-Crossley item")
    };
    let thickness_mm = object.thickness_mm();
    if truth.eta_pa_s * cmd.speed_mm_s / thickness_mm < 0.02 * truth.k_pa {
        return None;
    }
    let area_mm2 = object.contact_area_mm2(device.default_pad_area_mm2());
    let (device, samples, _) = simulate_object_squeeze(object, device, cmd, noise_seed).unwrap();
    let opts = EstimateOptions {
        thickness_mm: Some(thickness_mm),
        contact_area_mm2: Some(area_mm2),
        ..EstimateOptions::new(device)
    };
    let e = estimate(&samples, &opts).unwrap();
    if e.contact_end_index - e.peak_index > MIN_FIT_SAMPLES {
        return None;
    }
    let hc = e.hunt_crossley?;
    Some(match hc.eta_pa_s {
        Some(eta) => (
            (hc.k_pa / truth.k_pa - 1.0).abs(),
            (eta / truth.eta_pa_s - 1.0).abs(),
        ),
        None => (1.0, 1.0),
    })
}

#[test]
fn the_waste_set_squeezed_fast_gives_k_and_eta_apart() {
    let library = MaterialLibrary::from_yaml_str(LIBRARY).unwrap();
    for device in [Device::Robotiq2F85, Device::Force] {
        let mut errors = Vec::new();
        for name in WASTE {
            let m = library.get(name).unwrap();
            for grasp in 0..GRASPS {
                let object = SimObject::grasp(m, grasp);
                if let Some((dk, deta)) = fast_errors(object, device, Some(grasp + 1000)) {
                    eprintln!("{device:?} {name} {grasp} {dk:.3} {deta:.3}");
                    errors.push((name, grasp, dk, deta));
                }
            }
        }
        let within = errors.iter().filter(|e| e.2 < 0.05 && e.3 < 0.15).count();
        eprintln!("{device:?}: {within} of {}", errors.len());
        // The issue asks every such squeeze within 5 % (K) and 15 % (eta). Measured on this
        // seed set with the shipped squeeze (the change at 32 N but not before 8 % strain, the
        // force limit at 60 N): the force device 122 of 122 (K and eta within 0.5 %), the
        // 2F-85's counts 122 of 122 (K within 3.2 %, eta within 4.0 %). With the floor at 6 %
        // 119 of 123, without it 109 of 123, at 25 N 83: the aluminium can's fast piece then
        // held a few samples, and its K came out 5-16 % off with or without noise.
        assert!(errors.len() >= 100, "{device:?}: {} squeezes", errors.len());
        assert!(
            within == errors.len(),
            "{device:?}: {within} of {} within 5 % / 15 %",
            errors.len()
        );
    }
}

const GRASPS: u64 = 30;

#[test]
fn the_waste_set_squeezed_from_slower_starts_gives_k_and_eta_apart() {
    // The same profile started at lower speeds (the throughput bench's `profile` strategy): its
    // speeds scale with the start, its force trigger less (SqueezeProfile::scaled). Fewer
    // releases lose contact at once the slower the start (8 of 210 at 30 mm/s).
    let library = MaterialLibrary::from_yaml_str(LIBRARY).unwrap();
    for speed_mm_s in [30.0, 50.0, 80.0, 95.0, 110.0] {
        for device in [Device::Robotiq2F85, Device::Force] {
            let (mut checked, mut within) = (0, 0);
            for name in WASTE {
                let m = library.get(name).unwrap();
                for grasp in 0..GRASPS {
                    let object = SimObject::grasp(m, grasp);
                    let cmd = command_started_at(object.thickness_mm(), speed_mm_s);
                    if let Some((dk, deta)) =
                        squeeze_errors(object, device, &cmd, Some(grasp + 1000))
                    {
                        checked += 1;
                        within += usize::from(dk < 0.05 && deta < 0.15);
                        if dk >= 0.05 || deta >= 0.15 {
                            eprintln!("{speed_mm_s} {device:?} {name} {grasp}: {dk:.3} {deta:.3}");
                        }
                    }
                }
            }
            eprintln!("{speed_mm_s} mm/s {device:?}: {within} of {checked}");
            assert!(
                checked >= 5,
                "{speed_mm_s} mm/s {device:?}: {checked} squeezes"
            );
            // Measured (2026-12-22): the force device every squeeze at every start (K and eta
            // within 0.7 %); the 2F-85's counts 8 of 8 at 30 mm/s, 90 of 90 at 50, 118 of 120 at
            // 80 (two cans, K 5.1 and 5.4 % off), 117 of 120 at 95 (two small boxes K 5.5 and
            // 7.9 % off, a big box that reached its change too late for an eta), 120 of 120 at
            // 110. With the force trigger scaled like the speed (before): 6 of 7 at 30 mm/s
            // (a big box's eta 55 % off) and 109 of 120 at 80.
            let missed = checked - within;
            let allowed = match device {
                Device::Force => 0,
                _ => 3,
            };
            assert!(
                missed <= allowed,
                "{speed_mm_s} mm/s {device:?}: {within} of {checked} within 5 % / 15 %"
            );
        }
    }
}

/// Generated items per device in [`random_damped_items_squeezed_fast_are_recovered`].
const GENERATED: usize = 1500;

/// A generated item like the boxes, the carton and the cans: eta x the starting rate is 1-4 x K,
/// so the release loses contact at once.
fn damped_item((k_pa, viscous, n, thickness_mm): (f64, f64, f64, f64)) -> Material {
    Material {
        name: "random".into(),
        class: None,
        law: Law::HuntCrossley(HuntCrossley {
            k_pa,
            eta_pa_s: viscous * k_pa * thickness_mm / FULL_SPEED_MM_S,
            n,
        }),
        thickness_mm,
        face_mm: None,
        spread: Spread::NONE,
        elastic_limit_strain: None,
        recovery_mm_s: None,
    }
}

#[test]
fn random_damped_items_squeezed_fast_are_recovered() {
    // Measured (2026-12-22, these items): the force device 1,114 of 1,114 (K and eta within
    // 0.9 %); the 2F-85's counts 1,082 of 1,085 (K 5.3-6.0 % off: two stiff, damped items,
    // K 38-39 kPa, changing at 8-10 % strain, and a soft one, K 13 kPa and n 0.32, at 32 %).
    recover_generated_items(FULL_SPEED_MM_S, 0.985);
}

#[test]
fn random_damped_items_squeezed_from_80_mm_s_are_recovered() {
    // The profile started at 80 mm/s (scaled as the throughput bench does). Measured
    // (2026-12-22, these items): the force device 913 of 913 (K and eta within 0.9 %); the
    // 2F-85's counts 878 of 915 (96.0 %; worst K 12 % and eta 20 % off). From an 80 mm/s
    // start the simulated 2F-85 samples every 4.23 ms, 0.34 mm of travel: within 1.5 % of one
    // 0.33 mm position count per sample (BENCHMARKS.md: the misses against the start).
    recover_generated_items(80.0, 0.955);
}

/// Generates [`GENERATED`] damped items per device (deterministically: the same items every
/// run), squeezes each with the fast profile started at `speed_mm_s`, fits, compares with the
/// truth. Counted rather than asserted per item: a few per thousand miss on the 2F-85's counts
/// (see the callers), so a per-item property would fail at random. At least 99.9 % on the force
/// device must be within 5 % (K) / 15 % (eta), at least `floor_2f85` on the 2F-85's counts.
fn recover_generated_items(speed_mm_s: f64, floor_2f85: f64) {
    let items = (1.2e4f64..4.5e4, 1.0f64..4.0, 0.3f64..0.8, 45.0f64..80.0);
    let mut runner = TestRunner::deterministic();
    for device in [Device::Force, Device::Robotiq2F85] {
        let (mut checked, mut within) = (0, 0);
        let mut worst = (0.0_f64, 0.0_f64);
        for seed in 0..GENERATED as u64 {
            let material = damped_item(items.new_tree(&mut runner).unwrap().current());
            let Law::HuntCrossley(hc) = material.law else {
                unreachable!("a Hunt-Crossley item")
            };
            // The fast piece needs room before the force reaches 32 N (at full speed), and the
            // slow piece after it before 80 % strain.
            let area_m2 = device.default_pad_area_mm2() * 1e-6;
            let fast_stress_pa = hc.k_pa + hc.eta_pa_s * FULL_SPEED_MM_S / material.thickness_mm;
            let trigger_strain = (32.0 / (fast_stress_pa * area_m2)).powf(1.0 / hc.n);
            if !(0.05..0.5).contains(&trigger_strain) {
                continue;
            }
            let object = SimObject::nominal(&material);
            let cmd = command_started_at(object.thickness_mm(), speed_mm_s);
            if let Some((dk, deta)) = squeeze_errors(object, device, &cmd, Some(seed)) {
                checked += 1;
                within += usize::from(dk < 0.05 && deta < 0.15);
                worst = (worst.0.max(dk), worst.1.max(deta));
            }
        }
        eprintln!("{speed_mm_s} mm/s {device:?}: {within} of {checked} within, worst {worst:?}");
        assert!(checked >= GENERATED / 4, "{device:?}: {checked} checked");
        let floor = match device {
            Device::Force => 0.999,
            _ => floor_2f85,
        };
        assert!(
            within as f64 >= floor * checked as f64,
            "{speed_mm_s} mm/s {device:?}: {within} of {checked} within 5 % / 15 %"
        );
    }
}

#[test]
fn a_soft_item_whose_release_comes_off_at_once_is_recovered_with_and_without_noise() {
    // Found by the generated items (K 14 kPa, eta x rate 3.7 K, n 0.42, 59 mm: the 32 N change
    // at 29 % strain, the release off the jaws within four samples). The force device's
    // estimate was K 29 % off with one noise seed (837: a single release sample, at the
    // opposite rate, entered the fit) and had no eta without noise (exact widths: no piece
    // counted as straight against a width noise of 0).
    let material = Material {
        name: "generated".into(),
        class: None,
        law: Law::HuntCrossley(HuntCrossley {
            k_pa: 13_867.546,
            eta_pa_s: 23_232.481,
            n: 0.41738,
        }),
        thickness_mm: 59.3777,
        face_mm: None,
        spread: Spread::NONE,
        elastic_limit_strain: None,
        recovery_mm_s: None,
    };
    for noise in [Some(837), Some(836), None] {
        for device in [Device::Force, Device::Robotiq2F85] {
            let (dk, deta) =
                fast_errors(SimObject::nominal(&material), device, noise).expect("checked");
            assert!(
                dk < 0.05 && deta < 0.15,
                "{device:?} {noise:?}: {dk} {deta}"
            );
        }
    }
}

/// One fast squeeze of a grasp of `m` on the simulated 2F-85, watched by the fast policy's early
/// decision: (the class decided early if any, the final estimate's class, squeeze seconds).
fn decided_squeeze(policy: &Policy, m: &Material, grasp: u64) -> (Option<String>, String, f64) {
    let object = SimObject::grasp(m, grasp);
    let device = Device::Robotiq2F85;
    let start = SqueezeStart {
        device,
        width_mm: m.thickness_mm + 5.0,
        thickness_mm: Some(m.thickness_mm),
        contact_area_mm2: object.contact_area_mm2(device.default_pad_area_mm2()),
    };
    let mut gripper = SimGripper::new(device, grasp + 1000);
    gripper.place(object);
    gripper.move_to_width(start.width_mm).unwrap();
    let mut decision = EarlyDecision::new(policy).unwrap();
    decision.begin(&start);
    let mut samples = Vec::new();
    let report = gripper
        .squeeze_controlled(&fast_command(m.thickness_mm), &mut |s| {
            samples.push(s);
            decision.sample(&s)
        })
        .unwrap();
    let e = estimate(&samples, &estimate_options(&start)).unwrap();
    let early = decision.decided().map(|(c, _)| c.class.clone());
    (early, classify(policy, &e).class, report.duration_s)
}

#[test]
fn the_fast_policy_decides_early_and_never_wrongly() {
    let policy = Policy::from_yaml_str(FAST_POLICY).unwrap();
    let library = MaterialLibrary::from_yaml_str(LIBRARY).unwrap();
    let grasps = 25;
    let mut decided = 0;
    for name in WASTE {
        let m = library.get(name).unwrap();
        let truth = m.class.clone().unwrap();
        for grasp in 0..grasps {
            let (early, last, _) = decided_squeeze(&policy, m, grasp);
            if let Some(early) = early {
                decided += 1;
                assert_eq!(early, truth, "{name} grasp {grasp}: decided early");
            }
            assert_eq!(last, truth, "{name} grasp {grasp}: the final estimate");
        }
    }
    // Most squeezes end early (the bottles, which never slow down, may not).
    assert!(
        decided * 2 > WASTE.len() * grasps as usize,
        "{decided} early decisions"
    );
}

#[test]
fn an_early_decision_shortens_the_squeeze() {
    let policy = Policy::from_yaml_str(FAST_POLICY).unwrap();
    let library = MaterialLibrary::from_yaml_str(LIBRARY).unwrap();
    let m = library.get("small_box").unwrap();
    let (early, _, decided_s) = decided_squeeze(&policy, m, 3);
    assert!(early.is_some());
    let cmd = fast_command(m.thickness_mm);
    let (_, _, full) = simulate_object_squeeze(
        SimObject::grasp(m, 3),
        Device::Robotiq2F85,
        &cmd,
        Some(1003),
    )
    .unwrap();
    assert!(
        decided_s < full.duration_s,
        "{decided_s} s decided, {} s in full",
        full.duration_s
    );
}

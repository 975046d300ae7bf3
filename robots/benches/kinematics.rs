//! Kinematics speed, per call and per arm: URDF load, FK of the TCP, FK to every frame, IK from
//! a nearby seed (the cell's usual case: from the current joints), IK from an unrelated random
//! seed (restarts), IK of an unreachable pose (every seed fails), and the plan of a move
//! re-targeted while the arm moves (a lift blended into the carry: Ruckig plus the joint-range
//! check on the sampled trajectory).
//!
//! Run: `cargo bench -p robots --bench kinematics`.

// Bench setup panics on a broken fixture, like a test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use divan::{black_box, Bencher};
use nalgebra::{Isometry3, Translation3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::kinematics::{Arm, ArmModel, JointLimits, JointMove, JointState, RetargetMove};

fn main() {
    divan::main();
}

const ARMS: [&str; 2] = ["kinova_gen3", "ur10"];
const POSES: usize = 256;

fn arm(name: &str) -> Arm {
    ArmModel::from_name(name).unwrap().load().unwrap()
}

fn random_joints(arm: &Arm, rng: &mut ChaCha8Rng) -> Vec<f64> {
    arm.joints()
        .iter()
        .map(|j| match j.limits {
            JointLimits::Continuous => rng.random_range(-3.0..3.0),
            JointLimits::Bounded {
                lower_rad,
                upper_rad,
            } => rng.random_range(lower_rad..upper_rad),
        })
        .collect()
}

/// `POSES` (target, seed) pairs; the seed is the truth plus `offset_rad` noise per joint, or an
/// unrelated random configuration if `offset_rad` is `None`.
fn problems(arm: &Arm, offset_rad: Option<f64>) -> Vec<(Isometry3<f64>, Vec<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    (0..POSES)
        .map(|_| {
            let truth = random_joints(arm, &mut rng);
            let seed = match offset_rad {
                Some(offset) => truth
                    .iter()
                    .zip(arm.joints())
                    .map(|(q, j)| j.limits.clamp(q + rng.random_range(-offset..offset)))
                    .collect(),
                None => random_joints(arm, &mut rng),
            };
            (arm.fk_tcp(&truth).unwrap(), seed)
        })
        .collect()
}

fn bench_ik(bencher: Bencher, arm: &Arm, problems: &[(Isometry3<f64>, Vec<f64>)]) {
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % problems.len();
        let (target, seed) = &problems[i];
        arm.ik(black_box(target), black_box(seed)).unwrap()
    });
}

#[divan::bench(args = ARMS)]
fn load_urdf(bencher: Bencher, name: &str) {
    let model = ArmModel::from_name(name).unwrap();
    bencher.bench(|| model.load().unwrap());
}

#[divan::bench(args = ARMS)]
fn fk_tcp(bencher: Bencher, name: &str) {
    let arm = arm(name);
    let q = random_joints(&arm, &mut ChaCha8Rng::seed_from_u64(1));
    bencher.bench(|| arm.fk_tcp(black_box(&q)).unwrap());
}

#[divan::bench(args = ARMS)]
fn fk_named_frame(bencher: Bencher, name: &str) {
    let arm = arm(name);
    let q = random_joints(&arm, &mut ChaCha8Rng::seed_from_u64(1));
    let frame = arm.tcp_frame().to_string();
    bencher.bench(|| arm.fk(black_box(&q), black_box(&frame)).unwrap());
}

#[divan::bench(args = ARMS)]
fn ik_seed_near(bencher: Bencher, name: &str) {
    let arm = arm(name);
    let problems = problems(&arm, Some(0.2));
    bench_ik(bencher, &arm, &problems);
}

#[divan::bench(args = ARMS)]
fn ik_seed_random(bencher: Bencher, name: &str) {
    let arm = arm(name);
    let problems = problems(&arm, None);
    bench_ik(bencher, &arm, &problems);
}

#[divan::bench(args = ARMS, sample_count = 20)]
fn ik_unreachable(bencher: Bencher, name: &str) {
    let arm = arm(name);
    let far = Translation3::new(3.0, 0.0, 0.0) * arm.fk_tcp(arm.home_rad()).unwrap();
    bencher.bench(|| arm.ik(black_box(&far), arm.home_rad()).unwrap_err());
}

#[divan::bench(args = ARMS)]
fn retarget_from_a_moving_state(bencher: Bencher, name: &str) {
    // Half-way through a move from home to one configuration, re-targeted to another.
    let arm = arm(name);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cases: Vec<(JointState, Vec<f64>)> = (0..64)
        .map(|_| {
            let to = random_joints(&arm, &mut rng);
            let line = JointMove::plan(&arm, arm.home_rad(), &to, 3.0).unwrap();
            (
                line.sample(0.5 * line.duration_s()),
                random_joints(&arm, &mut rng),
            )
        })
        .collect();
    let mut i = 0;
    bencher.bench_local(|| {
        let (state, to) = &cases[i % cases.len()];
        i += 1;
        let _ = black_box(RetargetMove::plan(&arm, state, to, f64::INFINITY, 3.0));
    });
}

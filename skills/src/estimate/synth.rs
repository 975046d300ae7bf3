//! Synthetic squeezes for the tests, shaped like the study's recordings (and the shared samples):
//! free air before contact, closing at constant speed (trapezoidal velocity profile), release at
//! the same speed back to the start; Hunt-Crossley force clipped at 0 (the jaws cannot pull);
//! Gaussian force and width noise; 2F-85 current quantised to 1 mA.
//!
//! - [`Squeeze`]: the parameters; [`Squeeze::generate`] the samples.
//! - [`rg6_steps`]: an OnRobot RG6 recording (1 mm steps, threshold ramp, no rate).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;
use robots::device::{onrobot_rg6, robotiq_2f85, Device, RawSample};

/// 2F-85 current readout step used by the sample recordings.
pub const CURRENT_STEP_A: f64 = 0.001;

/// The material law of a synthetic object.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// `stress = strain^n (K + eta rate)`.
    HuntCrossley,
    /// `stress = K strain + eta rate` (`n` unused).
    KelvinVoigt,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Squeeze {
    pub device: Device,
    pub model: Model,
    pub k_pa: f64,
    pub eta_pa_s: f64,
    pub n: f64,
    pub thickness_mm: f64,
    pub area_mm2: f64,
    pub speed_mm_s: f64,
    /// Jaw acceleration (mm/s²); `None` for an instant start/stop/reversal.
    pub accel_mm_s2: Option<f64>,
    pub max_strain: f64,
    /// Free-air travel before contact (mm).
    pub free_air_mm: f64,
    pub samples_per_compression: usize,
    pub force_noise_n: f64,
    pub width_noise_mm: f64,
    pub seed: u64,
}

impl Squeeze {
    /// A squeeze like the shared samples: 825 mm² pad, 50 % strain, 5 mm free air, about
    /// 500/300/100/50 samples per compression at 1.6/30/80/131 mm/s, 400 mm/s² acceleration,
    /// 0.05 N force noise, width noise 0.05 mm (2F-85) or 0.01 mm (force devices).
    pub fn like_samples(
        device: Device,
        k_pa: f64,
        eta_pa_s: f64,
        n: f64,
        thickness_mm: f64,
        speed_mm_s: f64,
    ) -> Self {
        let samples_per_compression = if speed_mm_s <= 1.6 {
            500
        } else if speed_mm_s <= 30.0 {
            300
        } else if speed_mm_s <= 80.0 {
            100
        } else {
            50
        };
        Self {
            device,
            model: Model::HuntCrossley,
            k_pa,
            eta_pa_s,
            n,
            thickness_mm,
            area_mm2: 825.0,
            speed_mm_s,
            accel_mm_s2: Some(400.0),
            max_strain: 0.5,
            free_air_mm: 5.0,
            samples_per_compression,
            force_noise_n: 0.05,
            width_noise_mm: if device == Device::Robotiq2F85 {
                0.05
            } else {
                0.01
            },
            seed: 1,
        }
    }

    /// Without noise (exact-recovery tests).
    pub fn noiseless(mut self) -> Self {
        self.force_noise_n = 0.0;
        self.width_noise_mm = 0.0;
        self
    }

    /// True jaw gap (mm) and its rate (mm/s) at time `t`.
    pub fn trajectory(&self, t: f64) -> (f64, f64) {
        let start = self.thickness_mm + self.free_air_mm;
        let travel = self.free_air_mm + self.max_strain * self.thickness_mm;
        let profile = Trapezoid::new(travel, self.speed_mm_s, self.accel_mm_s2);
        if t <= profile.duration {
            let (s, v) = profile.at(t);
            (start - s, -v)
        } else {
            let (s, v) = profile.at((t - profile.duration).min(profile.duration));
            (
                start - travel + s,
                if t > 2.0 * profile.duration { 0.0 } else { v },
            )
        }
    }

    /// The true calibrated force (N) at gap `w` and gap rate `w_dot`.
    pub fn force_n(&self, w: f64, w_dot: f64) -> f64 {
        let strain = (self.thickness_mm - w) / self.thickness_mm;
        if strain <= 0.0 {
            return 0.0;
        }
        let rate = -w_dot / self.thickness_mm;
        let stress = match self.model {
            Model::HuntCrossley => strain.powf(self.n) * (self.k_pa + self.eta_pa_s * rate),
            Model::KelvinVoigt => self.k_pa * strain + self.eta_pa_s * rate,
        };
        (stress * self.area_mm2 * 1e-6).max(0.0)
    }

    /// The recording.
    #[allow(clippy::expect_used)]
    pub fn generate(&self) -> Vec<RawSample> {
        let travel = self.free_air_mm + self.max_strain * self.thickness_mm;
        let duration = 2.0 * Trapezoid::new(travel, self.speed_mm_s, self.accel_mm_s2).duration;
        let dt = self.max_strain * self.thickness_mm
            / self.speed_mm_s
            / self.samples_per_compression as f64;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        // Standard deviations are non-negative by construction.
        let force_noise = Normal::new(0.0, self.force_noise_n).expect("noise sd >= 0");
        let width_noise = Normal::new(0.0, self.width_noise_mm).expect("noise sd >= 0");
        let count = (duration / dt).floor() as usize + 1;
        (0..count)
            .map(|k| {
                let t = k as f64 * dt;
                let (w, w_dot) = self.trajectory(t);
                let force = self.force_n(w, w_dot) + rng.sample(force_noise);
                let effort = match self.device {
                    Device::Robotiq2F85 => {
                        (robotiq_2f85::force_to_current_a(force) / CURRENT_STEP_A).round()
                            * CURRENT_STEP_A
                    }
                    Device::OnRobotRg6 => onrobot_rg6::force_to_raw_n(force),
                    Device::Force | Device::RobotiqFt300 => force,
                };
                RawSample {
                    time_s: t,
                    width_mm: w + rng.sample(width_noise),
                    effort,
                }
            })
            .collect()
    }
}

/// A one-way move of `distance` with speed `v` and acceleration `a` (trapezoid, or triangle
/// when the distance is too short to reach `v`).
struct Trapezoid {
    accel: Option<f64>,
    v_top: f64,
    t_ramp: f64,
    distance: f64,
    duration: f64,
}

impl Trapezoid {
    fn new(distance: f64, v: f64, accel: Option<f64>) -> Self {
        match accel {
            None => Self {
                accel,
                v_top: v,
                t_ramp: 0.0,
                distance,
                duration: distance / v,
            },
            Some(a) => {
                let v_top = v.min((a * distance).sqrt());
                let t_ramp = v_top / a;
                let cruise = (distance - v_top * t_ramp) / v_top;
                Self {
                    accel,
                    v_top,
                    t_ramp,
                    distance,
                    duration: 2.0 * t_ramp + cruise,
                }
            }
        }
    }

    /// Distance covered and speed at `t` in `[0, duration]`.
    fn at(&self, t: f64) -> (f64, f64) {
        let a = self.accel.unwrap_or(f64::INFINITY);
        if t < self.t_ramp {
            (0.5 * a * t * t, a * t)
        } else if t > self.duration - self.t_ramp {
            let r = self.duration - t;
            (self.distance - 0.5 * a * r * r, a * r)
        } else {
            (
                0.5 * self.v_top * self.t_ramp + self.v_top * (t - self.t_ramp),
                self.v_top,
            )
        }
    }
}

/// An RG6 recording of an elastic `stress = K strain^n` object: the jaw closes in 1 mm steps
/// from 2 mm above the object until the force reaches the threshold, which then rises from 25 to
/// 120 N (raw) in 1 N steps; one sample per threshold reached, 0.1 s apart.
pub fn rg6_steps(k_pa: f64, n: f64, thickness_mm: f64, area_mm2: f64) -> Vec<RawSample> {
    let force_at = |w: f64| {
        let strain = ((thickness_mm - w) / thickness_mm).max(0.0);
        k_pa * strain.powf(n) * area_mm2 * 1e-6
    };
    let mut width = thickness_mm + 2.0;
    let mut samples = vec![];
    let mut raw = onrobot_rg6::THRESHOLD_START_N;
    while raw <= onrobot_rg6::THRESHOLD_END_N && width > 1.0 {
        if force_at(width) >= onrobot_rg6::raw_to_force_n(raw) {
            samples.push(RawSample {
                time_s: 0.1 * samples.len() as f64,
                width_mm: width,
                effort: raw,
            });
            raw += onrobot_rg6::THRESHOLD_STEP_N;
        } else {
            width -= onrobot_rg6::STEP_MM;
        }
    }
    samples
}

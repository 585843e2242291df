//! `[faults]`: sensor and actuator faults injected into the closed loop, deterministic from the
//! scenario's seed (their own random stream, so that switching a fault on does not reshuffle the
//! sensors' noise).
//!
//! Applied by [`crate::simulate`] each tick in this order: tip readings (bias, stuck sensor,
//! outlier bursts, then latency), obstacle detections (missed detections, position noise), and
//! the tendon rates the plant applies (stuck tendon, rate saturation, then actuator lag). The
//! estimator is always told the commanded rates, not the applied ones.

use std::collections::VecDeque;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use continuum_nav_core::obstacles::{Obstacles, PointCloud};
use continuum_nav_core::Result;

use crate::scenario::checks::{check_nonneg, check_prob, check_vec, scenario_err};

/// Most ticks of tip-sensor latency (bounds the buffer).
pub const MAX_LATENCY: usize = 10_000;

/// A tip sensor that reports the same reading from `start` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StuckSensor {
    /// Tip sensor index (0: segment 1).
    pub tip: usize,
    /// From this time on \[s\].
    #[serde(default)]
    pub start: f64,
}

/// A tip sensor whose readings are offset by `vector` from `start` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BiasedSensor {
    pub tip: usize,
    /// Offset \[m\].
    pub vector: [f64; 3],
    #[serde(default)]
    pub start: f64,
}

/// A tendon that stops moving from `start` on (the plant applies zero rate to it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StuckTendon {
    /// Tendon index (0..3N).
    pub index: usize,
    #[serde(default)]
    pub start: f64,
}

/// Bursts of outliers on every tip sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutlierBursts {
    /// Bursts per second (a burst starts in a tick with probability `rate * dt`).
    pub rate: f64,
    /// Ticks a burst lasts.
    pub length: usize,
    /// Standard deviation of an outlier's error \[m\].
    #[serde(default = "default_burst_scale")]
    pub scale: f64,
}

fn default_burst_scale() -> f64 {
    0.02
}

/// `[faults]`: every fault off by default.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultSpec {
    /// Tip readings arrive this many ticks late (missing until the first one arrives).
    pub tip_latency: usize,
    /// First-order time constant of the tendon actuators \[s\]; 0: none.
    pub actuator_lag: f64,
    /// The actuators saturate at this rate \[m/s\]; 0: no saturation beyond the rate limits.
    pub rate_saturation: f64,
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "crate::scenario::tables::table_opt")]
    pub stuck_sensor: Option<StuckSensor>,
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "crate::scenario::tables::table_opt")]
    pub biased_sensor: Option<BiasedSensor>,
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "crate::scenario::tables::table_opt")]
    pub stuck_tendon: Option<StuckTendon>,
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "crate::scenario::tables::table_opt")]
    pub outlier_bursts: Option<OutlierBursts>,
    /// Probability per tick that the obstacle sensor misses a sphere (or a surface point).
    pub missed_detection: f64,
    /// Standard deviation of the extra position error of every detection \[m\].
    pub obstacle_noise: f64,
}

impl FaultSpec {
    /// Whether any fault is on.
    pub fn any(&self) -> bool {
        *self != FaultSpec::default()
    }

    /// Checks every value for a robot of `n_segments`; the error names the key path.
    pub fn validate(&self, n_segments: usize) -> Result<()> {
        if self.tip_latency > MAX_LATENCY {
            return Err(scenario_err("faults.tip_latency", &format!("at most {MAX_LATENCY} ticks"), self.tip_latency));
        }
        check_nonneg("faults.actuator_lag", self.actuator_lag)?;
        check_nonneg("faults.rate_saturation", self.rate_saturation)?;
        if let Some(s) = &self.stuck_sensor {
            check_tip("faults.stuck_sensor.tip", s.tip, n_segments)?;
            check_nonneg("faults.stuck_sensor.start", s.start)?;
        }
        if let Some(b) = &self.biased_sensor {
            check_tip("faults.biased_sensor.tip", b.tip, n_segments)?;
            check_vec("faults.biased_sensor.vector", &b.vector)?;
            check_nonneg("faults.biased_sensor.start", b.start)?;
        }
        if let Some(s) = &self.stuck_tendon {
            if s.index >= 3 * n_segments {
                return Err(scenario_err("faults.stuck_tendon.index", &format!("a tendon index below {}", 3 * n_segments), s.index));
            }
            check_nonneg("faults.stuck_tendon.start", s.start)?;
        }
        if let Some(o) = &self.outlier_bursts {
            check_nonneg("faults.outlier_bursts.rate", o.rate)?;
            if !(1..=MAX_LATENCY).contains(&o.length) {
                return Err(scenario_err("faults.outlier_bursts.length", &format!("a tick count in [1, {MAX_LATENCY}]"), o.length));
            }
            check_nonneg("faults.outlier_bursts.scale", o.scale)?;
        }
        check_prob("faults.missed_detection", self.missed_detection)?;
        check_nonneg("faults.obstacle_noise", self.obstacle_noise)?;
        Ok(())
    }
}

fn check_tip(key: &str, tip: usize, n: usize) -> Result<()> {
    if tip >= n {
        return Err(scenario_err(key, &format!("a tip sensor index below {n}"), tip));
    }
    Ok(())
}

/// The running faults of one simulation.
#[derive(Debug, Clone)]
pub struct Faults {
    spec: FaultSpec,
    dt: f64,
    rng: ChaCha8Rng,
    delayed: VecDeque<Vec<f64>>,
    frozen: Option<[f64; 3]>,
    burst_left: usize,
    applied: Vec<f64>,
}

/// Stream of the fault injection, apart from the sensors' (any fixed odd constant).
const FAULT_STREAM: u64 = 0x5DEE_CE66_D1CE_4E5B;

impl Faults {
    /// The faults of `spec` for `n3` tendons at tick `dt`, seeded by the scenario's `seed`.
    pub fn new(spec: &FaultSpec, n3: usize, dt: f64, seed: u64) -> Self {
        Faults {
            spec: spec.clone(),
            dt,
            rng: ChaCha8Rng::seed_from_u64(seed ^ FAULT_STREAM),
            delayed: VecDeque::with_capacity(spec.tip_latency + 1),
            frozen: None,
            burst_left: 0,
            applied: vec![0.0; n3],
        }
    }

    /// Corrupts the tip readings `y` (3N) of time `t` \[s\] in place.
    pub fn tips(&mut self, t: f64, y: &mut [f64]) {
        if let Some(b) = &self.spec.biased_sensor {
            if t >= b.start {
                (0..3).for_each(|k| y[3 * b.tip + k] += b.vector[k]);
            }
        }
        if let Some(s) = &self.spec.stuck_sensor {
            if t >= s.start {
                let now = [y[3 * s.tip], y[3 * s.tip + 1], y[3 * s.tip + 2]];
                // Frozen at its first available reading from `start` on.
                if self.frozen.is_none() && now.iter().all(|v| !v.is_nan()) {
                    self.frozen = Some(now);
                }
                if let Some(f) = self.frozen {
                    y[3 * s.tip..3 * s.tip + 3].copy_from_slice(&f);
                }
            }
        }
        if let Some(o) = &self.spec.outlier_bursts {
            if self.burst_left == 0 && self.rng.random::<f64>() < o.rate * self.dt {
                self.burst_left = o.length;
            }
            if self.burst_left > 0 {
                self.burst_left -= 1;
                for v in y.iter_mut() {
                    let e: f64 = StandardNormal.sample(&mut self.rng);
                    *v += e * o.scale;
                }
            }
        }
        if self.spec.tip_latency > 0 {
            self.delayed.push_back(y.to_vec());
            if self.delayed.len() > self.spec.tip_latency {
                let old = self.delayed.pop_front().unwrap_or_default();
                y.copy_from_slice(&old);
            } else {
                y.iter_mut().for_each(|v| *v = f64::NAN);
            }
        }
    }

    /// Drops missed detections from `seen` and adds position noise.
    pub fn obstacles(&mut self, seen: &mut Obstacles) {
        let p = self.spec.missed_detection;
        // The cloud is immutable (its index is built with it): changed points make a new one.
        let mut points: Option<Vec<Vector3<f64>>> = None;
        if p > 0.0 {
            let rng = &mut self.rng;
            seen.spheres.retain(|_| rng.random::<f64>() >= p);
            points = Some(seen.points.iter().copied().filter(|_| rng.random::<f64>() >= p).collect());
        }
        let sigma = self.spec.obstacle_noise;
        if sigma > 0.0 {
            let jitter = |rng: &mut ChaCha8Rng| -> Vector3<f64> {
                Vector3::new(StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng)) * sigma
            };
            for s in &mut seen.spheres {
                s.center += jitter(&mut self.rng);
            }
            for x in points.get_or_insert_with(|| seen.points.to_vec()) {
                *x += jitter(&mut self.rng);
            }
        }
        if let Some(points) = points {
            seen.points = PointCloud::with_error(points, seen.points.distance_error());
        }
    }

    /// The rates the plant applies at time `t` for the commanded `u` (3N).
    pub fn actuate(&mut self, t: f64, u: &[f64]) -> &[f64] {
        let sat = self.spec.rate_saturation;
        let alpha = if self.spec.actuator_lag > 0.0 { 1.0 - (-self.dt / self.spec.actuator_lag).exp() } else { 1.0 };
        for (j, (a, &c)) in self.applied.iter_mut().zip(u).enumerate() {
            let mut target = if sat > 0.0 { c.clamp(-sat, sat) } else { c };
            if self.spec.stuck_tendon.as_ref().is_some_and(|s| s.index == j && t >= s.start) {
                target = 0.0;
                *a = 0.0;
            }
            // Without lag the plant applies the command exactly (a + (c - a) may round).
            if alpha == 1.0 {
                *a = target;
            } else {
                *a += alpha * (target - *a);
            }
        }
        &self.applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use continuum_nav_core::obstacles::Sphere;

    fn spec() -> FaultSpec {
        FaultSpec::default()
    }

    #[test]
    fn bad_values_name_their_key_path() {
        spec().validate(3).unwrap();
        let cases = [
            (FaultSpec { actuator_lag: -1.0, ..spec() }, "faults.actuator_lag"),
            (FaultSpec { tip_latency: MAX_LATENCY + 1, ..spec() }, "faults.tip_latency"),
            (FaultSpec { missed_detection: 1.5, ..spec() }, "faults.missed_detection"),
            (FaultSpec { stuck_sensor: Some(StuckSensor { tip: 3, start: 0.0 }), ..spec() }, "faults.stuck_sensor.tip"),
            (FaultSpec { biased_sensor: Some(BiasedSensor { tip: 0, vector: [f64::NAN, 0.0, 0.0], start: 0.0 }), ..spec() }, "faults.biased_sensor.vector[0]"),
            (FaultSpec { stuck_tendon: Some(StuckTendon { index: 9, start: 0.0 }), ..spec() }, "faults.stuck_tendon.index"),
            (FaultSpec { outlier_bursts: Some(OutlierBursts { rate: 1.0, length: 0, scale: 0.02 }), ..spec() }, "faults.outlier_bursts.length"),
        ];
        for (s, key) in cases {
            let e = s.validate(3).unwrap_err().to_string();
            assert!(e.contains(&format!("{key}: expected")), "{e}");
        }
    }

    #[test]
    fn each_fault_has_its_effect_and_is_deterministic() {
        let y0: Vec<f64> = (0..9).map(|k| k as f64 * 0.01).collect();
        // Bias from t = 1.
        let mut f = Faults::new(&FaultSpec { biased_sensor: Some(BiasedSensor { tip: 1, vector: [0.005, 0.0, 0.0], start: 1.0 }), ..spec() }, 9, 0.01, 1);
        let mut y = y0.clone();
        f.tips(0.5, &mut y);
        assert_eq!(y, y0);
        f.tips(1.0, &mut y);
        assert_eq!(y[3], y0[3] + 0.005);
        // Stuck from t = 1: the first reading from then on, forever.
        let mut f = Faults::new(&FaultSpec { stuck_sensor: Some(StuckSensor { tip: 2, start: 1.0 }), ..spec() }, 9, 0.01, 1);
        let mut y = y0.clone();
        f.tips(1.0, &mut y);
        let mut y2: Vec<f64> = y0.iter().map(|v| v + 1.0).collect();
        f.tips(1.01, &mut y2);
        assert_eq!(&y2[6..9], &y0[6..9]);
        assert_eq!(y2[0], y0[0] + 1.0);
        // Latency: NaN until the buffer fills, then the reading of 2 ticks ago.
        let mut f = Faults::new(&FaultSpec { tip_latency: 2, ..spec() }, 9, 0.01, 1);
        let seq: Vec<Vec<f64>> = (0..5).map(|k| vec![k as f64; 9]).collect();
        let got: Vec<f64> = seq
            .iter()
            .map(|s| {
                let mut y = s.clone();
                f.tips(0.0, &mut y);
                y[0]
            })
            .collect();
        assert!(got[0].is_nan() && got[1].is_nan() && got[2] == 0.0 && got[4] == 2.0, "{got:?}");
        // Outlier bursts: `length` corrupted ticks in a row; the same seed, the same bursts.
        let burst = FaultSpec { outlier_bursts: Some(OutlierBursts { rate: 5.0, length: 7, scale: 0.02 }), ..spec() };
        let run = |seed| {
            let mut f = Faults::new(&burst, 9, 0.01, seed);
            (0..2000)
                .map(|_| {
                    let mut y = y0.clone();
                    f.tips(0.0, &mut y);
                    y != y0
                })
                .collect::<Vec<bool>>()
        };
        let a = run(3);
        assert_eq!(a, run(3));
        assert_ne!(a, run(4));
        let bad = a.iter().filter(|b| **b).count();
        assert!(bad % 7 == 0 || a[a.len() - 1], "bursts of 7 (the last may be cut off): {bad}");
        // A burst of 7 about every 19 clean ticks: 7/26 of 2000 ~ 540.
        assert!((350..750).contains(&bad), "{bad}");
    }

    #[test]
    fn detections_are_missed_at_their_rate_and_actuators_lag_saturate_and_stick() {
        let mut f = Faults::new(&FaultSpec { missed_detection: 0.3, ..spec() }, 9, 0.01, 5);
        let mut kept = 0;
        for _ in 0..10_000 {
            let mut o = Obstacles { spheres: vec![Sphere::new(Vector3::zeros(), 0.01)], points: Default::default() };
            f.obstacles(&mut o);
            kept += o.spheres.len();
        }
        // Binomial(10000, 0.7): sd 46.
        assert!((6800..7200).contains(&kept), "{kept}");
        let mut f = Faults::new(&FaultSpec { obstacle_noise: 0.01, ..spec() }, 9, 0.01, 5);
        let mut o = Obstacles { spheres: vec![Sphere::new(Vector3::zeros(), 0.01)], points: Default::default() };
        f.obstacles(&mut o);
        assert!(o.spheres[0].center.norm() > 0.0);

        let tau = 0.1;
        let mut f = Faults::new(
            &FaultSpec { actuator_lag: tau, rate_saturation: 0.015, stuck_tendon: Some(StuckTendon { index: 4, start: 0.5 }), ..spec() },
            9,
            0.01,
            5,
        );
        let u = [0.01, 0.02, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0];
        let mut last = vec![];
        for k in 0..10 {
            last = f.actuate(k as f64 * 0.01, &u).to_vec();
        }
        // First-order step response after 10 ticks: 1 - exp(-0.1 / tau).
        let frac = 1.0 - (-0.1f64 / tau).exp();
        assert!((last[0] - 0.01 * frac).abs() < 1e-12, "{}", last[0]);
        assert!((last[1] - 0.015 * frac).abs() < 1e-12, "saturated: {}", last[1]);
        assert!(last[4] > 0.0);
        assert_eq!(f.actuate(0.5, &u)[4], 0.0);
        let f0 = Faults::new(&spec(), 9, 0.01, 5);
        assert!(!spec().any() && f0.applied.iter().all(|v| *v == 0.0));
    }
}

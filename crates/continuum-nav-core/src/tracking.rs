//! Obstacle memory: velocity estimates of the sensed spheres and persistence of the ones the
//! sensor stopped reporting.
//!
//! Each sensed sphere is matched to a track (by key when the sensor gives identities, else to the
//! nearest track of the same radius, predicted to now), its velocity estimated from the centre
//! difference and smoothed exponentially. A track that is not seen is kept for `memory` seconds
//! after it was last seen, its centre extrapolated with its velocity and its radius inflated by
//! `margin_rate` per second since last seen (what the sensor would have shown may have moved
//! that much more than the extrapolation says). The environment stays unknown: only what the
//! sensor reported is used.

use nalgebra::Vector3;

use crate::error::{check_non_negative, invalid, Result};
use crate::obstacles::{Obstacles, Sphere};

/// Settings of the [`SphereTracker`] (the `[tracker]` table of a scenario file).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(deny_unknown_fields, default))]
pub struct TrackerConfig {
    /// How long a sphere that is no longer seen is kept \[s\]; 0: no memory.
    pub memory: f64,
    /// Growth of a remembered sphere's radius per second since it was last seen \[m/s\].
    pub margin_rate: f64,
    /// Weight of the previous velocity in the smoothed estimate.
    pub smoothing: f64,
    /// Weight of the predicted centre against the sensed one (an alpha-beta filter for noisy
    /// detections); 0: the sensed centre as it is.
    pub position_smoothing: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig { memory: 0.5, margin_rate: 0.02, smoothing: 0.7, position_smoothing: 0.0 }
    }
}

/// Longest memory \[s\] (a remembered sphere is extrapolated open loop: beyond this it means nothing).
pub const MAX_MEMORY: f64 = 3600.0;

impl TrackerConfig {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<()> {
        check_non_negative("memory", self.memory)?;
        if self.memory > MAX_MEMORY {
            return Err(invalid("memory", format!("at most {MAX_MEMORY} s"), self.memory));
        }
        check_non_negative("margin_rate", self.margin_rate)?;
        if !(self.smoothing.is_finite() && (0.0..1.0).contains(&self.smoothing)) {
            return Err(invalid("smoothing", "a number in [0, 1)", self.smoothing));
        }
        if !(self.position_smoothing.is_finite() && (0.0..1.0).contains(&self.position_smoothing)) {
            return Err(invalid("position_smoothing", "a number in [0, 1)", self.position_smoothing));
        }
        Ok(())
    }
}

/// One tracked sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Centre when last seen \[m\].
    pub center: Vector3<f64>,
    /// Radius as sensed \[m\].
    pub radius: f64,
    /// Smoothed velocity \[m/s\].
    pub velocity: Vector3<f64>,
    /// Time since last seen \[s\] (0: seen this update).
    pub age: f64,
    /// The sensor's identity of the sphere, if it gives one.
    pub key: Option<u64>,
}

impl Track {
    /// The centre predicted `age` after it was last seen \[m\].
    pub fn predicted(&self) -> Vector3<f64> {
        if self.age > 0.0 {
            self.center + self.velocity * self.age
        } else {
            self.center
        }
    }
}

/// The tracker (see the module documentation).
#[derive(Debug, Clone, Default)]
pub struct SphereTracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
}

impl SphereTracker {
    pub fn new(config: TrackerConfig) -> Result<Self> {
        config.validate()?;
        Ok(SphereTracker { config, tracks: Vec::new() })
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The tracks after the last update: the seen spheres first (in the order they were seen),
    /// then the remembered ones.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Forgets every track.
    pub fn clear(&mut self) {
        self.tracks.clear();
    }

    /// One update `dt` \[s\] after the previous one: fills in `seen.spheres[k].velocity` and
    /// appends the remembered spheres (extrapolated, inflated, with their velocity). `keys`: the
    /// sensor's identity of each sensed sphere (matched by key instead of by nearest centre).
    pub fn update(&mut self, seen: &mut Obstacles, dt: f64, keys: Option<&[u64]>) -> Result<()> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(invalid("dt", "a non-negative finite time step [s]", dt));
        }
        if let Some(k) = keys {
            if k.len() != seen.spheres.len() {
                return Err(invalid("keys", format!("one key per sensed sphere ({})", seen.spheres.len()), k.len()));
            }
        }
        let a = self.config.smoothing;
        let mut used = vec![false; self.tracks.len()];
        let mut next: Vec<Track> = Vec::with_capacity(self.tracks.len() + seen.spheres.len());
        for (idx, s) in seen.spheres.iter_mut().enumerate() {
            let key = keys.map(|k| k[idx]);
            let matched = match key {
                Some(key) => self.tracks.iter().position(|t| t.key == Some(key)),
                None => self
                    .tracks
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| (p.radius - s.radius).abs() <= 1e-3 * s.radius.max(1e-6))
                    .min_by(|(_, a), (_, b)| (a.predicted() - s.center).norm().total_cmp(&(b.predicted() - s.center).norm()))
                    .map(|(i, _)| i),
            };
            let mut velocity = Vector3::zeros();
            if let Some(i) = matched {
                let p = &self.tracks[i];
                used[i] = true;
                let jump = (p.predicted() - s.center).norm();
                let span = p.age + dt;
                // A match further away than a sphere's radius from where it was predicted is
                // another object; an update at the same instant keeps the estimate.
                if span <= 0.0 {
                    velocity = p.velocity;
                } else if jump < s.radius {
                    let ps = self.config.position_smoothing;
                    if ps > 0.0 {
                        let predicted = p.center + p.velocity * span;
                        s.center = predicted * ps + s.center * (1.0 - ps);
                    }
                    let raw = (s.center - p.center) / span;
                    velocity = p.velocity * a + raw * (1.0 - a);
                }
            }
            s.velocity = velocity;
            next.push(Track { center: s.center, radius: s.radius, velocity, age: 0.0, key });
        }
        for (t, u) in self.tracks.iter().zip(&used) {
            let age = t.age + dt;
            if !u && age <= self.config.memory && self.config.memory > 0.0 {
                let kept = Track { age, ..*t };
                let grown = kept.radius + self.config.margin_rate * age;
                seen.spheres.push(Sphere { center: kept.predicted(), radius: grown, velocity: kept.velocity });
                next.push(kept);
            }
        }
        self.tracks = next;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(c: Vector3<f64>) -> Obstacles {
        Obstacles { spheres: vec![Sphere::new(c, 0.02)], points: Default::default() }
    }

    #[test]
    fn bad_values_are_named() {
        TrackerConfig::default().validate().unwrap();
        for (cfg, key) in [
            (TrackerConfig { memory: -1.0, ..Default::default() }, "memory"),
            (TrackerConfig { memory: 1e9, ..Default::default() }, "memory"),
            (TrackerConfig { margin_rate: f64::NAN, ..Default::default() }, "margin_rate"),
            (TrackerConfig { smoothing: 1.0, ..Default::default() }, "smoothing"),
            (TrackerConfig { position_smoothing: -0.1, ..Default::default() }, "position_smoothing"),
        ] {
            let e = SphereTracker::new(cfg).unwrap_err().to_string();
            assert!(e.starts_with(&format!("{key}: expected")), "{e}");
        }
        let mut t = SphereTracker::default();
        assert!(t.update(&mut one(Vector3::zeros()), f64::NAN, None).is_err());
        assert!(t.update(&mut one(Vector3::zeros()), 0.01, Some(&[1, 2])).is_err());
    }

    #[test]
    fn velocity_persistence_extrapolation_margin_growth_and_expiry() {
        let cfg = TrackerConfig { memory: 0.3, margin_rate: 0.05, smoothing: 0.0, ..Default::default() };
        let mut tr = SphereTracker::new(cfg).unwrap();
        let v = Vector3::new(0.02, 0.0, 0.0);
        let dt = 0.01;
        let mut last = Vector3::zeros();
        for k in 0..10 {
            last = v * (k as f64 * dt);
            let mut s = one(last);
            tr.update(&mut s, dt, None).unwrap();
            if k > 0 {
                assert!((s.spheres[0].velocity - v).norm() < 1e-12);
            }
        }
        // Unseen from now on: remembered, extrapolated, growing, then gone.
        let mut gone_at = None;
        for k in 1..=40 {
            let mut s = Obstacles::default();
            tr.update(&mut s, dt, None).unwrap();
            let age = k as f64 * dt;
            if s.spheres.is_empty() {
                gone_at.get_or_insert(age);
                continue;
            }
            let r = &s.spheres[0];
            assert!((r.center - (last + v * age)).norm() < 1e-12, "extrapolated");
            assert!((r.radius - (0.02 + 0.05 * age)).abs() < 1e-12, "margin grows");
            assert!((r.velocity - v).norm() < 1e-12);
        }
        let gone = gone_at.expect("expired");
        // Kept while age <= memory (summed ticks: the boundary tick may fall either side).
        assert!((0.3 - 1e-9..=0.31 + 1e-9).contains(&gone), "{gone}");
        // No memory: an unseen sphere is dropped at once.
        let mut tr = SphereTracker::new(TrackerConfig { memory: 0.0, ..Default::default() }).unwrap();
        tr.update(&mut one(Vector3::zeros()), dt, None).unwrap();
        let mut s = Obstacles::default();
        tr.update(&mut s, dt, None).unwrap();
        assert!(s.spheres.is_empty());
    }

    #[test]
    fn position_smoothing_reduces_the_noise_of_the_centre() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let spread = |ps: f64, rng: &mut rand_chacha::ChaCha8Rng| {
            let mut tr = SphereTracker::new(TrackerConfig { position_smoothing: ps, ..Default::default() }).unwrap();
            let mut se = 0.0;
            for k in 0..2000 {
                let noise = Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5) * 0.01;
                let mut s = one(noise);
                tr.update(&mut s, 0.01, None).unwrap();
                if k > 100 {
                    se += s.spheres[0].center.norm_squared();
                }
            }
            se
        };
        let raw = spread(0.0, &mut rng);
        let smooth = spread(0.8, &mut rng);
        assert!(smooth < 0.5 * raw, "{smooth} vs {raw}");
    }

    #[test]
    fn a_sphere_seen_again_after_a_gap_is_the_same_track() {
        let mut tr = SphereTracker::new(TrackerConfig { smoothing: 0.0, ..Default::default() }).unwrap();
        let v = Vector3::new(0.0, 0.03, 0.0);
        tr.update(&mut one(Vector3::zeros()), 0.01, None).unwrap();
        tr.update(&mut one(v * 0.01), 0.01, None).unwrap();
        tr.update(&mut Obstacles::default(), 0.01, None).unwrap();
        tr.update(&mut Obstacles::default(), 0.01, None).unwrap();
        let mut s = one(v * 0.04);
        tr.update(&mut s, 0.01, None).unwrap();
        assert_eq!(s.spheres.len(), 1, "the remembered track was re-seen, not duplicated");
        assert!((s.spheres[0].velocity - v).norm() < 1e-9);
        // By key: two spheres of the same radius keep their identities.
        let mut tr = SphereTracker::default();
        let mut two = Obstacles { spheres: vec![Sphere::new(Vector3::zeros(), 0.02), Sphere::new(Vector3::new(0.001, 0.0, 0.0), 0.02)], points: Default::default() };
        tr.update(&mut two, 0.01, Some(&[7, 8])).unwrap();
        let mut swapped = Obstacles { spheres: vec![Sphere::new(Vector3::new(0.002, 0.0, 0.0), 0.02)], points: Default::default() };
        tr.update(&mut swapped, 0.01, Some(&[7])).unwrap();
        assert_eq!(tr.tracks()[0].key, Some(7));
        assert!((swapped.spheres[0].velocity.x - 0.3 * 0.2).abs() < 1e-9);
        assert_eq!(tr.tracks()[1].key, Some(8));
    }
}

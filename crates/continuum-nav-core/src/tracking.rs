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
//!
//! Noisy detections: each track keeps a running mean square of its innovation, the sensed centre
//! minus the one predicted at constant velocity from the two previous sensed centres (a second
//! difference: white noise of standard deviation sigma per axis gives an innovation of variance
//! sigma^2 (1 + (1 + r)^2 + r^2) per axis, r the ratio of the two time steps, 6 sigma^2 at a
//! constant step; the running mean is normalised by that factor, so it estimates sigma^2). The
//! part of that scatter above `noise_floor` (in quadrature: the floor is what the
//! constant-velocity model itself leaves, a velocity change dv in one tick gives dv dt) is taken
//! as sensor noise, sigma_n. The navigator then sees every sphere of the track with its radius
//! inflated by `noise_sigmas` sigma_n (the centre error). Differencing noisy centres would read
//! the noise as motion (the smoothed difference alone reads sigma_n (1 - a) / dt sqrt(2 / (1 + a))
//! per axis, `a` the velocity smoothing, about 0.33 m/s per axis for 10 mm at dt 0.01 s and a =
//! 0.7), so a noisy track's velocity is a least-squares fit instead (below). Zero scatter (or
//! scatter under the floor) changes nothing.
//!
//! What the safety filter needs is not a small velocity but a bound on its error (docs/safety.md,
//! "Obstacle motion"): each reported sphere carries `speed_uncertainty`, the largest error of its
//! velocity along any direction. A sphere seen for the first time (or matched too far from its
//! prediction) has an unknown velocity: 0 with the uncertainty `speed_bound`, the stated bound on
//! every obstacle's speed. Without detection noise the smoothed velocity of a constant-velocity
//! sphere converges from that start as `smoothing^k`, and so does the uncertainty. With noise the
//! reported velocity is the exponentially weighted least-squares slope of the sensed centres
//! ([`crate::motion::VelocityFit`], effective window `velocity_window` updates), not shrunk, and
//! the uncertainty is `noise_sigmas` of its standard errors; where that exceeds the speed bound
//! the sphere is reported as unknown instead (velocity 0, uncertainty `speed_bound`).
//! Point clouds get their motion from [`crate::cloud_motion::CloudMotion`] with the same bound.

use nalgebra::Vector3;

use crate::cloud_motion::CloudMotion;
use crate::error::{check_non_negative, invalid, Result};
use crate::motion::VelocityFit;
use crate::obstacles::{Obstacles, PointCloud, Sphere};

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
    /// Standard deviations of estimated detection noise added to the radius, and subtracted
    /// (in velocity standard errors) from the speed; 0: the noise estimate is not used.
    pub noise_sigmas: f64,
    /// Scatter of the detections attributed to the constant-velocity model, not to noise \[m\]
    /// (subtracted in quadrature).
    pub noise_floor: f64,
    /// Effective number of updates in the running mean square of the innovations.
    pub noise_window: u32,
    /// The bound on every obstacle's speed \[m/s\]: the uncertainty of a velocity not (yet)
    /// estimated (the safety guarantee's speed assumption, docs/safety.md).
    pub speed_bound: f64,
    /// Effective number of updates in the least-squares velocity of a noisy track.
    pub velocity_window: u32,
    /// Neighbour distance that joins cloud points into one cluster (one object) \[m\].
    pub cloud_link: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            memory: 0.5,
            margin_rate: 0.02,
            smoothing: 0.7,
            position_smoothing: 0.0,
            noise_sigmas: 3.0,
            noise_floor: 5e-4,
            noise_window: 50,
            speed_bound: 0.05,
            velocity_window: 30,
            cloud_link: 0.02,
        }
    }
}

/// Largest `noise_sigmas` (beyond it every sphere would be inflated out of all proportion).
pub const MAX_NOISE_SIGMAS: f64 = 10.0;
/// Largest `noise_window` \[updates\].
pub const MAX_NOISE_WINDOW: u32 = 1_000_000;

/// Longest memory \[s\] (a remembered sphere is extrapolated open loop: beyond this it means nothing).
pub const MAX_MEMORY: f64 = 3600.0;
/// Largest `speed_bound` \[m/s\].
pub const MAX_SPEED_BOUND: f64 = 100.0;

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
        check_non_negative("noise_sigmas", self.noise_sigmas)?;
        if self.noise_sigmas > MAX_NOISE_SIGMAS {
            return Err(invalid("noise_sigmas", format!("at most {MAX_NOISE_SIGMAS}"), self.noise_sigmas));
        }
        check_non_negative("noise_floor", self.noise_floor)?;
        if self.noise_floor > 1.0 {
            return Err(invalid("noise_floor", "at most 1 m", self.noise_floor));
        }
        if !(1..=MAX_NOISE_WINDOW).contains(&self.noise_window) {
            return Err(invalid("noise_window", format!("a number of updates in [1, {MAX_NOISE_WINDOW}]"), self.noise_window));
        }
        check_non_negative("speed_bound", self.speed_bound)?;
        if self.speed_bound > MAX_SPEED_BOUND {
            return Err(invalid("speed_bound", format!("at most {MAX_SPEED_BOUND} m/s"), self.speed_bound));
        }
        if !(2..=MAX_NOISE_WINDOW).contains(&self.velocity_window) {
            return Err(invalid("velocity_window", format!("a number of updates in [2, {MAX_NOISE_WINDOW}]"), self.velocity_window));
        }
        if !(self.cloud_link.is_finite() && self.cloud_link > 0.0 && self.cloud_link <= 1.0) {
            return Err(invalid("cloud_link", "a distance in (0, 1] m", self.cloud_link));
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
    /// Centre as sensed when last seen (before any position smoothing) \[m\].
    pub sensed: Vector3<f64>,
    /// The previous sensed step (centre difference \[m\], its time span \[s\]), if the last
    /// update matched this track.
    pub step: Option<(Vector3<f64>, f64)>,
    /// Running mean square of the normalised innovations, an estimate of sigma^2 per axis \[m^2\].
    pub scatter: f64,
    /// Number of innovations in `scatter`.
    pub samples: u32,
    /// Detection noise sigma_n (scatter above the floor) \[m\].
    pub noise: f64,
    /// The velocity the navigator sees \[m/s\].
    pub reported_velocity: Vector3<f64>,
    /// Bound on the error of `reported_velocity` along any direction \[m/s\].
    pub speed_uncertainty: f64,
    /// Least-squares fit of the sensed centres since the track was (re)started.
    pub fit: VelocityFit,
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

    /// The centre the navigator sees for a remembered track (extrapolated with the reported
    /// velocity) \[m\].
    pub fn reported_center(&self) -> Vector3<f64> {
        if self.age > 0.0 {
            self.center + self.reported_velocity * self.age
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
    cloud: CloudMotion,
}

impl SphereTracker {
    pub fn new(config: TrackerConfig) -> Result<Self> {
        config.validate()?;
        Ok(SphereTracker { config, tracks: Vec::new(), cloud: CloudMotion::default() })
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
        self.cloud.clear();
    }

    /// One update `dt` \[s\] after the previous one: fills in `seen.spheres[k].velocity` and
    /// `speed_uncertainty`, appends the remembered spheres (extrapolated, inflated, with their
    /// velocity) and gives the point cloud its motion ([`CloudMotion`]). `keys`: the sensor's
    /// identity of each sensed sphere (matched by key instead of by nearest centre).
    pub fn update(&mut self, seen: &mut Obstacles, dt: f64, keys: Option<&[u64]>) -> Result<()> {
        self.update_spheres(seen, dt, keys)?;
        seen.points = self.update_cloud(&seen.points, dt)?;
        Ok(())
    }

    /// The point cloud `cloud` of this update, `dt` \[s\] after the previous cloud, with its
    /// motion ([`CloudMotion`], the speed bound and `cloud_link` of the settings). An empty cloud
    /// ends the previous one's history.
    pub fn update_cloud(&mut self, cloud: &PointCloud, dt: f64) -> Result<PointCloud> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(invalid("dt", "a non-negative finite time step [s]", dt));
        }
        if cloud.is_empty() {
            self.cloud.clear();
            return Ok(cloud.clone());
        }
        self.cloud.update(cloud, dt, self.config.speed_bound, self.config.cloud_link)
    }

    /// The sphere part of [`SphereTracker::update`] (the cloud's history is left as it is).
    pub fn update_spheres(&mut self, seen: &mut Obstacles, dt: f64, keys: Option<&[u64]>) -> Result<()> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(invalid("dt", "a non-negative finite time step [s]", dt));
        }
        if let Some(k) = keys {
            if k.len() != seen.spheres.len() {
                return Err(invalid("keys", format!("one key per sensed sphere ({})", seen.spheres.len()), k.len()));
            }
        }
        let a = self.config.smoothing;
        let k = self.config.noise_sigmas;
        let floor2 = self.config.noise_floor * self.config.noise_floor;
        let window = self.config.noise_window;
        let bound = self.config.speed_bound;
        let lambda = 1.0 - 1.0 / f64::from(self.config.velocity_window);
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
            let sensed = s.center;
            let mut velocity = Vector3::zeros();
            let (mut step, mut scatter, mut samples) = (None, 0.0, 0u32);
            // Unknown until matched: the speed bound.
            let (mut uncertainty, mut fit) = (bound, VelocityFit::default());
            if let Some(i) = matched {
                let p = &self.tracks[i];
                used[i] = true;
                // The noise is the sensor's: it outlives a broken match.
                (scatter, samples) = (p.scatter, p.samples);
                let jump = (p.predicted() - s.center).norm();
                let span = p.age + dt;
                // Raw scatter (no floor) widens the gate: two noisy centres differ by about
                // sqrt(2 * 3) sigma in norm.
                let gate = s.radius + k * (6.0 * p.scatter).sqrt();
                // A match further away than a sphere's radius (plus the noise) from where it was
                // predicted is another object; an update at the same instant keeps the estimate.
                if span <= 0.0 {
                    velocity = p.velocity;
                    step = p.step;
                    (uncertainty, fit) = (p.speed_uncertainty, p.fit);
                } else if jump < gate {
                    fit = p.fit;
                    let d = sensed - p.sensed;
                    if let Some((d_prev, span_prev)) = p.step {
                        if span_prev > 0.0 {
                            let r = span / span_prev;
                            let innovation = d - d_prev * r;
                            let gain = 1.0 + (1.0 + r) * (1.0 + r) + r * r;
                            let x = innovation.norm_squared() / (3.0 * gain);
                            samples = samples.saturating_add(1);
                            scatter += (x - scatter) / f64::from(samples.min(window));
                        }
                    }
                    step = Some((d, span));
                    let ps = self.config.position_smoothing;
                    if ps > 0.0 {
                        let predicted = p.center + p.velocity * span;
                        s.center = predicted * ps + s.center * (1.0 - ps);
                    }
                    let raw = (s.center - p.center) / span;
                    velocity = p.velocity * a + raw * (1.0 - a);
                    // The smoothed velocity's error shrinks by `a` per update at constant velocity.
                    uncertainty = p.speed_uncertainty * a;
                }
                if fit.velocity().is_none() || span > 0.0 && jump < gate {
                    fit.push(sensed, span.max(0.0), lambda);
                }
            } else {
                fit.push(sensed, 0.0, lambda);
            }
            let noise = (scatter - floor2).max(0.0).sqrt();
            let mut reported = velocity;
            if noise > 0.0 && k > 0.0 {
                reported = fit.velocity().unwrap_or_default();
                uncertainty = k * fit.standard_error(noise);
            }
            if uncertainty > bound {
                // Less than the speed bound alone says: report that.
                reported = Vector3::zeros();
                uncertainty = bound;
            }
            s.velocity = reported;
            s.speed_uncertainty = uncertainty;
            let radius = s.radius;
            s.radius += k * noise;
            next.push(Track {
                center: s.center,
                radius,
                velocity,
                age: 0.0,
                key,
                sensed,
                step,
                scatter,
                samples,
                noise,
                reported_velocity: reported,
                speed_uncertainty: uncertainty,
                fit,
            });
        }
        for (t, u) in self.tracks.iter().zip(&used) {
            let age = t.age + dt;
            if !u && age <= self.config.memory && self.config.memory > 0.0 {
                let kept = Track { age, ..*t };
                let grown = kept.radius + self.config.margin_rate * age + k * kept.noise;
                seen.spheres.push(Sphere {
                    center: kept.reported_center(),
                    radius: grown,
                    velocity: kept.reported_velocity,
                    speed_uncertainty: kept.speed_uncertainty,
                });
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

    /// The differenced-noise reference the module documentation quotes (0.33 m/s per axis for
    /// 10 mm): standard error per axis \[m/s\] of the exponentially smoothed velocity (weight `a`
    /// of the previous one) of centres with white noise `sigma` \[m\] per axis, differenced over
    /// `dt` \[s\]: the smoothed difference is (1 - a) / dt (n_k - (1 - a) sum_j a^(j-1) n_(k-j)),
    /// of variance sigma^2 (1 - a)^2 / dt^2 (1 + (1 - a) / (1 + a)).
    fn velocity_standard_error(sigma: f64, a: f64, dt: f64) -> f64 {
        if sigma <= 0.0 || dt <= 0.0 {
            return 0.0;
        }
        sigma * (1.0 - a) / dt * (2.0 / (1.0 + a)).sqrt()
    }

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
            (TrackerConfig { noise_sigmas: -1.0, ..Default::default() }, "noise_sigmas"),
            (TrackerConfig { noise_sigmas: 11.0, ..Default::default() }, "noise_sigmas"),
            (TrackerConfig { noise_floor: f64::INFINITY, ..Default::default() }, "noise_floor"),
            (TrackerConfig { noise_window: 0, ..Default::default() }, "noise_window"),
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
        let mut two =
            Obstacles { spheres: vec![Sphere::new(Vector3::zeros(), 0.02), Sphere::new(Vector3::new(0.001, 0.0, 0.0), 0.02)], points: Default::default() };
        tr.update(&mut two, 0.01, Some(&[7, 8])).unwrap();
        let mut swapped = Obstacles { spheres: vec![Sphere::new(Vector3::new(0.002, 0.0, 0.0), 0.02)], points: Default::default() };
        tr.update(&mut swapped, 0.01, Some(&[7])).unwrap();
        assert_eq!(tr.tracks()[0].key, Some(7));
        assert!((swapped.spheres[0].velocity.x - 0.3 * 0.2).abs() < 1e-9);
        assert_eq!(tr.tracks()[1].key, Some(8));
    }

    fn gaussian(rng: &mut rand_chacha::ChaCha8Rng, sigma: f64) -> Vector3<f64> {
        use rand_distr::{Distribution, StandardNormal};
        Vector3::new(StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng)) * sigma
    }

    #[test]
    fn scatter_converges_to_the_injected_sigma() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let v = Vector3::new(0.02, -0.01, 0.0);
        let dt = 0.01;
        for sigma in [0.002, 0.01] {
            let mut tr = SphereTracker::new(TrackerConfig { noise_floor: 0.0, ..Default::default() }).unwrap();
            // Averaged over the last 1000 of 3000 updates (the window is 50: single values
            // scatter by about 15 %); the sphere is big enough that every match is gated.
            let mut sum = 0.0;
            for k in 0..3000 {
                let mut s = Obstacles { spheres: vec![Sphere::new(v * (k as f64 * dt) + gaussian(&mut rng, sigma), 0.2)], points: Default::default() };
                tr.update(&mut s, dt, None).unwrap();
                if k >= 2000 {
                    sum += tr.tracks()[0].noise;
                }
            }
            let est = sum / 1000.0;
            assert!((est / sigma - 1.0).abs() < 0.05, "sigma {sigma}: estimated {est}");
            // With the floor, the noise is the scatter above it in quadrature.
            let t = tr.tracks()[0];
            let floor = 0.5 * sigma;
            let mut with_floor = SphereTracker::new(TrackerConfig { noise_floor: floor, ..Default::default() }).unwrap();
            with_floor.tracks = vec![Track { noise: 0.0, ..t }];
            let mut s = Obstacles { spheres: vec![Sphere::new(t.sensed + t.step.unwrap().0, 0.2)], points: Default::default() };
            with_floor.update(&mut s, dt, None).unwrap();
            let u = with_floor.tracks()[0];
            assert!((u.noise - (u.scatter - floor * floor).sqrt()).abs() < 1e-15);
            assert!((s.spheres[0].radius - (0.2 + 3.0 * u.noise)).abs() < 1e-15, "inflated by 3 sigma");
        }
    }

    #[test]
    fn velocity_standard_error_matches_a_monte_carlo() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (sigma, a, dt) = (0.01, 0.7, 0.01);
        let (mut v, mut prev, mut ss, mut n) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..200_000 {
            let c = gaussian(&mut rng, sigma).x;
            v = a * v + (1.0 - a) * (c - prev) / dt;
            prev = c;
            if k > 100 {
                ss += v * v;
                n += 1.0;
            }
        }
        let mc = (ss / n).sqrt();
        let se = velocity_standard_error(sigma, a, dt);
        assert!((mc / se - 1.0).abs() < 0.02, "{mc} vs {se}");
    }

    #[test]
    fn without_noise_the_noise_rule_changes_nothing() {
        // A sphere that waits, then moves at constant speed, turns, is missed for a while: the
        // outputs with the rule on are bit-identical to those with it off.
        let run = |k: f64| {
            let mut tr = SphereTracker::new(TrackerConfig { noise_sigmas: k, ..Default::default() }).unwrap();
            let mut out = Vec::new();
            let mut c = Vector3::new(0.1, 0.0, 0.2);
            for step in 0..300 {
                let v = match step {
                    0..=49 => Vector3::zeros(),
                    50..=149 => Vector3::new(-0.03, 0.0, 0.0),
                    _ => Vector3::new(0.0, 0.02, -0.01),
                };
                c += v * 0.01;
                let mut s = if (200..230).contains(&step) { Obstacles::default() } else { one(c) };
                tr.update(&mut s, 0.01, None).unwrap();
                out.extend(s.spheres.iter().map(|x| (x.center, x.radius, x.velocity)));
                if k > 0.0 {
                    assert!(tr.tracks().iter().all(|t| t.noise == 0.0), "step {step}: {:?}", tr.tracks());
                }
            }
            out
        };
        assert_eq!(run(3.0), run(0.0));
    }

    #[test]
    fn noisy_velocity_is_fitted_and_its_uncertainty_bounds_the_error() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let sigma = 0.001;
        let v = Vector3::new(0.04, 0.0, 0.0);
        let cfg = TrackerConfig::default();
        let mut tr = SphereTracker::new(cfg.clone()).unwrap();
        let (mut covered, mut n, mut err) = (0, 0, 0.0);
        for step in 0..2000 {
            let c = v * (step as f64 * 0.01) + gaussian(&mut rng, sigma);
            let mut s = Obstacles { spheres: vec![Sphere::new(c, 0.2)], points: Default::default() };
            tr.update(&mut s, 0.01, None).unwrap();
            let sp = s.spheres[0];
            assert_eq!(sp.radius, 0.2 + 3.0 * tr.tracks()[0].noise);
            if step == 0 {
                assert_eq!((sp.velocity, sp.speed_uncertainty), (Vector3::zeros(), cfg.speed_bound), "unknown at first");
            }
            if step >= 200 {
                // Along a fixed direction (the x axis, the motion's) the error is within the bound
                // at about the rate 3 sigma promises (a two-sided 3-sigma miss is 0.27 %).
                n += 1;
                covered += usize::from((sp.velocity.x - v.x).abs() <= sp.speed_uncertainty);
                err += (sp.velocity - v).norm() / 1800.0;
                assert!(sp.speed_uncertainty < 0.5 * cfg.speed_bound, "{}", sp.speed_uncertainty);
            }
        }
        assert!(covered as f64 >= 0.99 * n as f64, "{covered}/{n}");
        // The fit is not shrunk toward zero: the mean error is a small fraction of the speed.
        assert!(err < 0.2 * v.norm(), "{err}");
    }

    #[test]
    fn without_noise_a_new_sphere_starts_unknown_and_converges_as_the_smoothing() {
        let cfg = TrackerConfig::default();
        let mut tr = SphereTracker::new(cfg.clone()).unwrap();
        let v = Vector3::new(0.0, 0.03, 0.0);
        for step in 0..40 {
            let mut s = one(v * (step as f64 * 0.01));
            tr.update(&mut s, 0.01, None).unwrap();
            let sp = s.spheres[0];
            let expected = cfg.speed_bound * cfg.smoothing.powi(step);
            assert!((sp.speed_uncertainty - expected).abs() <= 1e-15, "{step}: {}", sp.speed_uncertainty);
            // The bound holds: the true velocity is within it.
            assert!((sp.velocity - v).norm() <= sp.speed_uncertainty + 1e-12, "{step}");
        }
    }
}

//! Per-tick arrays of a run (row-major), kept only when asked for; the clearance series is always
//! kept (sweeps summarise it).

use nalgebra::Vector3;

use continuum_nav_core::obstacles::Sphere;

use crate::metrics::TickSample;

/// The recorded arrays: T ticks, N segments, K spheres.
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    pub n_segments: usize,
    pub n_spheres: usize,
    /// Whether every array below is filled (else only `clearance`).
    pub full: bool,
    pub t: Vec<f64>,
    pub q_true: Vec<f64>,
    pub q_est: Vec<f64>,
    pub commands: Vec<f64>,
    pub measurements: Vec<f64>,
    pub tips_true: Vec<f64>,
    pub tips_est: Vec<f64>,
    pub goals: Vec<f64>,
    pub spheres: Vec<f64>,
    pub clearance: Vec<f64>,
    pub tip_error: Vec<f64>,
    pub ready: Vec<bool>,
    pub active_segments: Vec<u32>,
    /// Navigator mode per tick: 0 navigate, 1 hold, 2 retreat (safe mode).
    pub mode: Vec<u8>,
    /// No estimator health flag raised.
    pub healthy: Vec<bool>,
    /// The margin the safety filter's rows kept per tick \[m\] (NaN without an estimate).
    pub margin: Vec<f64>,
}

/// Largest full record a scenario may ask for [bytes] (2 GiB): the run's arrays, then the
/// Python arrays and the files written from them, each hold about this much.
pub const MAX_RECORD_BYTES: usize = 2 << 30;

/// Most bytes reserved up front [bytes]: the arrays grow as ticks come (a run that stops early
/// at its goal never touches the rest).
pub const MAX_RESERVE_BYTES: usize = 16 << 20;

/// Bytes one recorded tick adds to a full record of `n_segments` segments and `n_spheres`
/// obstacles (every array of [`Recorder`]).
pub fn bytes_per_tick(n_segments: usize, n_spheres: usize) -> usize {
    let n3 = 3 * n_segments;
    let f64s = 1 + 6 * n3 + 3 + 4 * n_spheres + 3; // t, q/q_est/u/y/tips, goal, spheres, clearance, tip error, margin
    8 * f64s + 1 + 4 + 1 + 1 // ready, active segments, mode, healthy
}

/// Fails (naming `duration`) when a full record of `ticks` ticks would exceed
/// [`MAX_RECORD_BYTES`].
pub fn check_record_size(n_segments: usize, n_spheres: usize, ticks: usize, duration: f64) -> continuum_nav_core::Result<()> {
    let bytes = (bytes_per_tick(n_segments, n_spheres) as f64) * ticks as f64;
    if bytes > MAX_RECORD_BYTES as f64 {
        return Err(continuum_nav_core::Error::Scenario(format!(
            "duration: expected a run whose record fits in {} GiB, got {duration} s = {ticks} ticks of {} kB ({n_segments} segments, \
             {n_spheres} obstacles) = {:.1} GB: shorten duration, raise dt or use fewer obstacles",
            MAX_RECORD_BYTES >> 30,
            bytes_per_tick(n_segments, n_spheres) as f64 / 1e3,
            bytes / 1e9
        )));
    }
    Ok(())
}

impl Recorder {
    /// A recorder for a run of about `capacity` ticks; at most [`MAX_RESERVE_BYTES`] are
    /// reserved up front, the arrays grow beyond it as ticks are recorded.
    pub fn new(n_segments: usize, n_spheres: usize, capacity: usize, full: bool) -> Self {
        let per_tick = if full { bytes_per_tick(n_segments, n_spheres) } else { 8 };
        let capacity = capacity.min(MAX_RESERVE_BYTES / per_tick);
        // Only `clearance` is filled without `full`: reserve nothing for the others.
        let (wide, n3, k) = if full { (capacity, 3 * n_segments, n_spheres) } else { (0, 0, 0) };
        Recorder {
            n_segments,
            n_spheres,
            full,
            t: Vec::with_capacity(wide),
            q_true: Vec::with_capacity(wide * n3),
            q_est: Vec::with_capacity(wide * n3),
            commands: Vec::with_capacity(wide * n3),
            measurements: Vec::with_capacity(wide * n3),
            tips_true: Vec::with_capacity(wide * n3),
            tips_est: Vec::with_capacity(wide * n3),
            goals: Vec::with_capacity(wide * 3),
            spheres: Vec::with_capacity(wide * 4 * k),
            clearance: Vec::with_capacity(capacity),
            tip_error: Vec::with_capacity(wide),
            ready: Vec::with_capacity(wide),
            active_segments: Vec::with_capacity(wide),
            mode: Vec::with_capacity(wide),
            healthy: Vec::with_capacity(wide),
            margin: Vec::with_capacity(wide),
        }
    }

    /// Number of recorded ticks.
    pub fn len(&self) -> usize {
        self.clearance.len()
    }

    pub fn is_empty(&self) -> bool {
        self.clearance.is_empty()
    }

    /// Records one tick: the sample, the command `u` (3N) \[m/s\], the readings `y` (3N) \[m\],
    /// the goal and the true spheres. Without an estimate (the controller ran elsewhere) the
    /// estimated arrays are NaN, `ready` false and `mode` navigate.
    pub fn record(&mut self, s: &TickSample<'_>, u: &[f64], y: &[f64], goal: &Vector3<f64>, spheres: &[Sphere]) {
        self.clearance.push(s.clearance);
        if !self.full {
            return;
        }
        self.t.push(s.t);
        self.q_true.extend_from_slice(s.q);
        self.commands.extend_from_slice(u);
        self.measurements.extend_from_slice(y);
        for p in s.tips {
            self.tips_true.extend_from_slice(p.as_slice());
        }
        match &s.estimate {
            Some(e) => {
                self.q_est.extend_from_slice(e.q);
                for p in e.tips {
                    self.tips_est.extend_from_slice(p.as_slice());
                }
                self.ready.push(e.ready);
                self.active_segments.push(e.active_segments as u32);
                self.mode.push(e.mode as u8);
                self.healthy.push(e.healthy);
                self.margin.push(e.margin);
            }
            None => {
                self.q_est.extend(std::iter::repeat_n(f64::NAN, s.q.len()));
                self.tips_est.extend(std::iter::repeat_n(f64::NAN, 3 * s.tips.len()));
                self.ready.push(false);
                self.active_segments.push(0);
                self.mode.push(0);
                self.healthy.push(true);
                self.margin.push(f64::NAN);
            }
        }
        self.goals.extend_from_slice(goal.as_slice());
        for sp in spheres {
            self.spheres.extend_from_slice(&[sp.center.x, sp.center.y, sp.center.z, sp.radius]);
        }
        self.tip_error.push(s.tip_error);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heap_bytes(r: &Recorder) -> usize {
        8 * (r.t.len()
            + r.q_true.len()
            + r.q_est.len()
            + r.commands.len()
            + r.measurements.len()
            + r.tips_true.len()
            + r.tips_est.len()
            + r.goals.len()
            + r.spheres.len()
            + r.clearance.len()
            + r.tip_error.len()
            + r.margin.len())
            + r.ready.len()
            + 4 * r.active_segments.len()
            + r.mode.len()
            + r.healthy.len()
    }

    #[test]
    fn bytes_per_tick_is_what_a_tick_records() {
        let sc = crate::Scenario::from_toml(
            "duration = 0.2\n[robot]\nsegments = 2\n[[goals]]\nposition = [0.0, 0.0, 0.19]\n\
             [[obstacles]]\ncenter = [0.1, 0.0, 0.1]\nradius = 0.01\n[[obstacles]]\ncenter = [-0.1, 0.0, 0.1]\nradius = 0.01\n",
        )
        .unwrap();
        let r = crate::run(&sc, crate::RunOptions { method: None, seed: None, record: true }).unwrap().arrays;
        assert_eq!(r.len(), sc.n_ticks());
        assert_eq!(heap_bytes(&r), sc.n_ticks() * bytes_per_tick(2, 2));
    }

    #[test]
    fn reservation_is_capped() {
        // 1e6 ticks, 1000 spheres: a full reservation would be 32 GB.
        let r = Recorder::new(3, 1000, 1_000_000, true);
        let reserved = 8 * (r.t.capacity() + r.q_true.capacity() * 6 + r.goals.capacity() + r.spheres.capacity() + 2 * r.clearance.capacity());
        assert!(reserved <= MAX_RESERVE_BYTES, "{reserved}");
        assert!(r.clearance.capacity() > 0);
        let r = Recorder::new(3, 1000, 1_000_000, false);
        assert_eq!(r.spheres.capacity(), 0);
        assert!(8 * r.clearance.capacity() <= MAX_RESERVE_BYTES);
    }

    #[test]
    fn oversized_record_is_refused_naming_duration() {
        let e = check_record_size(3, 1000, 1_000_001, 1e4).unwrap_err().to_string();
        assert!(e.contains("duration: expected a run whose record fits in 2 GiB") && e.contains("dt"), "{e}");
        assert!(check_record_size(3, 10, 1_000_001, 1e4).is_ok());
        assert!(check_record_size(100, 0, 1_000_001, 1e4).is_err());
    }
}

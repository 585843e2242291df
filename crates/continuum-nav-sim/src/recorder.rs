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
}

impl Recorder {
    pub fn new(n_segments: usize, n_spheres: usize, capacity: usize, full: bool) -> Self {
        let n3 = 3 * n_segments;
        Recorder {
            n_segments,
            n_spheres,
            full,
            t: Vec::with_capacity(capacity),
            q_true: Vec::with_capacity(capacity * n3),
            q_est: Vec::with_capacity(capacity * n3),
            commands: Vec::with_capacity(capacity * n3),
            measurements: Vec::with_capacity(capacity * n3),
            tips_true: Vec::with_capacity(capacity * n3),
            tips_est: Vec::with_capacity(capacity * n3),
            goals: Vec::with_capacity(capacity * 3),
            spheres: Vec::with_capacity(capacity * 4 * n_spheres),
            clearance: Vec::with_capacity(capacity),
            tip_error: Vec::with_capacity(capacity),
            ready: Vec::with_capacity(capacity),
            active_segments: Vec::with_capacity(capacity),
            mode: Vec::with_capacity(capacity),
            healthy: Vec::with_capacity(capacity),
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
            }
            None => {
                self.q_est.extend(std::iter::repeat_n(f64::NAN, s.q.len()));
                self.tips_est.extend(std::iter::repeat_n(f64::NAN, 3 * s.tips.len()));
                self.ready.push(false);
                self.active_segments.push(0);
                self.mode.push(0);
                self.healthy.push(true);
            }
        }
        self.goals.extend_from_slice(goal.as_slice());
        for sp in spheres {
            self.spheres.extend_from_slice(&[sp.center.x, sp.center.y, sp.center.z, sp.radius]);
        }
        self.tip_error.push(s.tip_error);
    }
}

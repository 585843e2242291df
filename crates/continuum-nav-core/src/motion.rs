//! Velocity of a noisy point track by exponentially weighted least squares: the slope of the
//! line fitted to the track's positions, each weighted `lambda^j` for the sample `j` updates old.
//!
//! Differencing two noisy positions reads the noise as motion (sigma sqrt(2) / dt per axis, 0.14
//! m/s for 1 mm at 10 ms); the fitted slope over an effective window of N samples has the
//! standard error sigma / sqrt(sum w (t - t_mean)^2) (for uniform weights sigma sqrt(12 / N^3) /
//! dt), which [`VelocityFit::standard_error`] computes exactly for the weights and times used.
//! Everything is kept as running sums (O(1) per update, `Copy`), times relative to the newest
//! sample so that the sums do not lose precision as the track ages.

use nalgebra::Vector3;

/// Running sums of a weighted line fit `x(t) = x0 + v t` (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityFit {
    s0: f64,
    st: f64,
    stt: f64,
    sx: Vector3<f64>,
    stx: Vector3<f64>,
    // The same sums with squared weights (for the slope's variance).
    q0: f64,
    qt: f64,
    qtt: f64,
}

impl VelocityFit {
    /// Adds the position `x` \[m\] taken `span` \[s\] after the previous one, the older samples'
    /// weights multiplied by `lambda` in (0, 1].
    pub fn push(&mut self, x: Vector3<f64>, span: f64, lambda: f64) {
        // Move the time origin to the new sample: t -> t - span.
        let (s, l2) = (span, lambda * lambda);
        self.stt = (self.stt - 2.0 * s * self.st + s * s * self.s0) * lambda;
        self.st = (self.st - s * self.s0) * lambda;
        self.stx = (self.stx - self.sx * s) * lambda;
        self.sx *= lambda;
        self.s0 *= lambda;
        self.qtt = (self.qtt - 2.0 * s * self.qt + s * s * self.q0) * l2;
        self.qt = (self.qt - s * self.q0) * l2;
        self.q0 *= l2;
        self.s0 += 1.0;
        self.sx += x;
        self.q0 += 1.0;
    }

    /// Weighted spread of the sample times, sum w (t - t_mean)^2 \[s^2\].
    fn spread(&self) -> f64 {
        if self.s0 <= 0.0 {
            return 0.0;
        }
        self.stt - self.st * self.st / self.s0
    }

    /// The fitted slope \[m/s\]; None until two samples at distinct times are in.
    pub fn velocity(&self) -> Option<Vector3<f64>> {
        let d = self.spread();
        if !(d > 1e-18) {
            return None;
        }
        Some((self.stx - self.sx * (self.st / self.s0)) / d)
    }

    /// Standard error per axis \[m/s\] of [`VelocityFit::velocity`] for white position noise of
    /// standard deviation `sigma` \[m\] per axis (infinite before two samples).
    pub fn standard_error(&self, sigma: f64) -> f64 {
        let d = self.spread();
        if !(d > 1e-18) {
            return f64::INFINITY;
        }
        let mean = self.st / self.s0;
        let q = (self.qtt - 2.0 * mean * self.qt + mean * mean * self.q0).max(0.0);
        sigma * q.sqrt() / d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The weighted fit solved directly from the samples (times absolute).
    fn brute(samples: &[(f64, Vector3<f64>)], lambda: f64) -> (Vector3<f64>, f64) {
        let n = samples.len();
        let w: Vec<f64> = (0..n).map(|i| lambda.powi((n - 1 - i) as i32)).collect();
        let sw: f64 = w.iter().sum();
        let tm: f64 = samples.iter().zip(&w).map(|((t, _), w)| w * t).sum::<f64>() / sw;
        let xm: Vector3<f64> = samples.iter().zip(&w).map(|((_, x), w)| x * *w).sum::<Vector3<f64>>() / sw;
        let d: f64 = samples.iter().zip(&w).map(|((t, _), w)| w * (t - tm).powi(2)).sum();
        let v = samples.iter().zip(&w).map(|((t, x), w)| (x - xm) * (w * (t - tm))).sum::<Vector3<f64>>() / d;
        let q: f64 = samples.iter().zip(&w).map(|((t, _), w)| w * w * (t - tm).powi(2)).sum();
        (v, q.sqrt() / d)
    }

    #[test]
    fn running_sums_equal_the_direct_weighted_fit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for lambda in [1.0, 0.95, 0.7] {
            let mut fit = VelocityFit::default();
            let mut samples = Vec::new();
            let mut t = 3.0;
            for _ in 0..80 {
                t += 0.005 + 0.01 * rng.random::<f64>();
                let x = Vector3::new(rng.random(), rng.random(), rng.random());
                let span = samples.last().map_or(0.0, |(t0, _): &(f64, Vector3<f64>)| t - t0);
                fit.push(x, span, lambda);
                samples.push((t, x));
                if samples.len() >= 2 {
                    let (v, se) = brute(&samples, lambda);
                    let got = fit.velocity().unwrap();
                    assert!((got - v).norm() <= 1e-8 * (1.0 + v.norm()), "{got} vs {v}");
                    assert!((fit.standard_error(1.0) / se - 1.0).abs() < 1e-8);
                }
            }
        }
    }

    #[test]
    fn constant_velocity_is_exact_and_the_standard_error_matches_a_monte_carlo() {
        let v = Vector3::new(0.03, -0.01, 0.02);
        let mut fit = VelocityFit::default();
        for k in 0..40 {
            fit.push(v * (k as f64 * 0.01), if k == 0 { 0.0 } else { 0.01 }, 0.95);
        }
        assert!((fit.velocity().unwrap() - v).norm() < 1e-12);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let sigma = 1e-3;
        let (mut ss, mut n) = (0.0, 0.0);
        let mut se = 0.0;
        for _ in 0..4000 {
            let mut f = VelocityFit::default();
            for k in 0..60 {
                let e: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut rng);
                f.push(Vector3::new(e * sigma, 0.0, 0.0), if k == 0 { 0.0 } else { 0.01 }, 0.95);
            }
            ss += f.velocity().unwrap().x.powi(2);
            n += 1.0;
            se = f.standard_error(sigma);
        }
        let mc = (ss / n).sqrt();
        assert!((mc / se - 1.0).abs() < 0.05, "{mc} vs {se}");
    }

    #[test]
    fn one_sample_has_no_velocity() {
        let mut fit = VelocityFit::default();
        assert!(fit.velocity().is_none());
        fit.push(Vector3::zeros(), 0.0, 0.9);
        assert!(fit.velocity().is_none() && fit.standard_error(1.0).is_infinite());
    }
}

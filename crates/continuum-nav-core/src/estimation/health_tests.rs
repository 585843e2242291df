//! Unit tests of the health monitor (estimation/health.rs).

use super::*;

#[test]
fn bad_values_are_named() {
    HealthConfig::default().validate().unwrap();
    let e = HealthConfig { window: 0, ..Default::default() }.validate().unwrap_err().to_string();
    assert!(e.starts_with("health.window: expected"), "{e}");
    let e = HealthConfig { consistency: 0.0, ..Default::default() }.validate().unwrap_err().to_string();
    assert!(e.starts_with("health.consistency: expected"), "{e}");
    let e = HealthConfig { nis_limit: f64::NAN, ..Default::default() }.validate().unwrap_err().to_string();
    assert!(e.starts_with("health.nis_limit: expected"), "{e}");
}

#[test]
fn a_frozen_reading_is_stuck_and_a_full_rejection_streak_is_a_lockout() {
    let cfg = HealthConfig::default();
    let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
    let z = [0.0; 3];
    // Still: a repeated reading is no evidence.
    for _ in 0..2 * cfg.stuck_ticks {
        h.update(&[0.1, 0.2, 0.3], &[Reading::Missing], &z, &z, &[], None, false);
    }
    assert!(!h.flags().stuck_sensor);
    let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
    let z = [1e-4, 0.0, 0.0];
    for k in 0..cfg.stuck_ticks - 1 {
        assert!(!h.update(&[0.1, 0.2, 0.3], &[Reading::Rejected], &z, &z, &[], None, false) || k + 1 >= cfg.lockout_ticks);
        assert_eq!(h.flags().stuck_sensor, k + 2 > cfg.stuck_ticks, "tick {k}");
    }
    h.update(&[0.1, 0.2, 0.3], &[Reading::Rejected], &z, &z, &[], None, false);
    assert!(h.flags().stuck_sensor);
    let mut reinit = false;
    for _ in 0..cfg.lockout_ticks {
        reinit |= h.update(&[0.1, 0.2, 0.3], &[Reading::Rejected], &z, &z, &[], None, false);
    }
    assert!(reinit && h.reinits() == 1);
}

#[test]
fn a_persistent_mean_innovation_is_a_bias_and_white_noise_is_not() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let cfg = HealthConfig::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let z = [0.0; 3];
    let mut run = |offset: f64| {
        let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
        let mut raised = false;
        for k in 0..5 * cfg.window {
            let w: [f64; 3] = std::array::from_fn(|j| { let e: f64 = StandardNormal.sample(&mut rng); e } + if j == 0 { offset } else { 0.0 });
            h.update(&[k as f64, 0.0, 0.0], &[Reading::Accepted { nis: w.iter().map(|v| v * v).sum(), white: w }], &z, &z, &[], None, true);
            raised |= h.flags().biased_sensor;
        }
        raised
    };
    // White, unit-variance innovations: the statistic is chi-square(3), P(> 25) ~ 2e-5.
    assert!(!run(0.0));
    // A mean of one standard deviation: the statistic is ~ window = 200.
    assert!(run(1.0));
}

#[test]
fn a_bias_flag_drops_once_the_statistic_has_been_back_below_its_limit_for_the_hold_time() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let cfg = HealthConfig::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let z = [0.0; 3];
    let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
    let mut tick = |h: &mut HealthMonitor, k: usize, offset: f64| {
        let w: [f64; 3] = std::array::from_fn(|j| { let e: f64 = StandardNormal.sample(&mut rng); e } + if j == 0 { offset } else { 0.0 });
        h.update(&[k as f64, 0.0, 0.0], &[Reading::Accepted { nis: w.iter().map(|v| v * v).sum(), white: w }], &z, &z, &[], None, true);
        h.flags().biased_sensor
    };
    // Biased for two windows: raised.
    let raised = (0..2 * cfg.window).fold(false, |r, k| tick(&mut h, k, 1.0) | r);
    assert!(raised);
    // The bias gone: the window forgets it and, after the hold time, the flag drops and stays
    // down (no latch).
    let flags: Vec<bool> = (0..4 * cfg.window).map(|k| tick(&mut h, 2 * cfg.window + k, 0.0)).collect();
    assert!(flags[0], "dropped at once");
    let first_clear = flags.iter().position(|f| !f).expect("biased_sensor never dropped (latched)");
    assert!(flags[first_clear..].iter().all(|f| !f), "raised again on white innovations");
    assert!(first_clear <= 2 * cfg.window, "dropped only after {first_clear} ticks");
}

#[test]
fn a_small_persistent_mean_under_consistent_innovations_scales_the_process_noise_not_the_flag() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let z = [0.0; 3];
    // 0.45 standard deviations of mean on one axis: the bias statistic ~ 200 * 0.2 = 40
    // (> 25), the mean NIS ~ 3.2 (< 3.5): what a rod the filter lags leaves behind; a filter
    // that follows with the scaled noise leaves a mean shrunk by the scale.
    let run = |cfg: HealthConfig, offset: f64, ticks: usize, h: Option<HealthMonitor>| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let mut h = h.unwrap_or_else(|| HealthMonitor::new(cfg.clone(), 1).unwrap());
        let (mut raised, mut top) = (false, 1.0f64);
        for k in 0..ticks {
            // Settled first (two windows of white innovations after readiness).
            let m = if k < 2 * cfg.window { 0.0 } else { offset / h.noise_scale() };
            let w: [f64; 3] = std::array::from_fn(|j| { let e: f64 = StandardNormal.sample(&mut rng); e } + if j == 0 { m } else { 0.0 });
            h.update(&[k as f64, 0.0, 0.0], &[Reading::Accepted { nis: w.iter().map(|v| v * v).sum(), white: w }], &z, &z, &[], None, true);
            raised |= h.flags().biased_sensor;
            top = top.max(h.noise_scale());
        }
        (raised, top, h)
    };
    let cfg = HealthConfig::default();
    let (raised, top, h) = run(cfg.clone(), 0.45, 7 * cfg.window, None);
    assert!(!raised, "model error raised biased_sensor");
    assert_eq!(top, cfg.noise_scale_max);
    assert!(h.adapted_ticks() > 0);
    // The mean gone: the scale decays back to exactly 1 (the filter's numbers as without).
    let (raised, _, h) = run(cfg.clone(), 0.0, 5 * cfg.window, Some(h));
    assert!(!raised);
    assert_eq!(h.noise_scale(), 1.0);
    // White innovations never scale it.
    let (_, top, h) = run(cfg.clone(), 0.0, 5 * cfg.window, None);
    assert_eq!((top, h.adapted_ticks()), (1.0, 0));
    // Adaptation off: the same mean is a biased sensor, as before.
    let (raised, top, _) = run(HealthConfig { noise_scale_max: 1.0, ..cfg.clone() }, 0.45, 5 * cfg.window, None);
    assert!(raised && top == 1.0);
    // A large mean (NIS well above 4) stays a sensor fault.
    let (raised, top, _) = run(cfg.clone(), 2.0, 5 * cfg.window, None);
    assert!(raised && top == 1.0);
    let e = HealthConfig { noise_scale_max: 0.5, ..Default::default() }.validate().unwrap_err().to_string();
    assert!(e.starts_with("health.noise_scale_max: expected"), "{e}");
}

#[test]
fn a_mean_from_readiness_on_is_model_error_with_ready_and_a_biased_sensor_with_settled() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let z = [0.0; 3];
    // The same 0.45-sigma mean as above, but from the first ready tick on (a rod the filter
    // lags from the start): within the first two windows.
    let run = |from: ModelErrorFrom| {
        let cfg = HealthConfig { model_error_from: from, ..Default::default() };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
        let (mut raised, mut first_adapted) = (false, None);
        // Short of two windows of readiness (the settled test's first tick).
        for k in 0..2 * cfg.window - 2 {
            let m = 0.45 / h.noise_scale();
            let w: [f64; 3] = std::array::from_fn(|j| { let e: f64 = StandardNormal.sample(&mut rng); e } + if j == 0 { m } else { 0.0 });
            h.update(&[k as f64, 0.0, 0.0], &[Reading::Accepted { nis: w.iter().map(|v| v * v).sum(), white: w }], &z, &z, &[], None, true);
            raised |= h.flags().biased_sensor;
            if first_adapted.is_none() && h.noise_scale() > 1.0 {
                first_adapted = Some(k);
            }
        }
        (raised, first_adapted)
    };
    let (raised, adapted) = run(ModelErrorFrom::Ready);
    assert!(!raised, "ready: model error raised biased_sensor");
    assert!(adapted.is_some_and(|k| k < 2 * HealthConfig::default().window), "{adapted:?}");
    // Settled (and auto, unresolved: no plant named) keep the old rule: flagged, not adapted.
    for from in [ModelErrorFrom::Settled, ModelErrorFrom::Auto] {
        assert_eq!(run(from), (true, None), "{from:?}");
    }
    assert_eq!(ModelErrorFrom::Auto.resolved(true), ModelErrorFrom::Settled);
    assert_eq!(ModelErrorFrom::Auto.resolved(false), ModelErrorFrom::Ready);
    assert_eq!(ModelErrorFrom::Settled.resolved(false), ModelErrorFrom::Settled);
}

#[test]
fn a_stuck_flag_drops_once_the_reading_lives_again() {
    let cfg = HealthConfig::default();
    let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
    let cmd = [1e-4, 0.0, 0.0];
    for _ in 0..2 * cfg.stuck_ticks {
        h.update(&[0.1, 0.2, 0.3], &[Reading::Missing], &cmd, &cmd, &[], None, false);
    }
    assert!(h.flags().stuck_sensor);
    let flags: Vec<bool> = (0..2 * cfg.window)
        .map(|k| {
            h.update(&[0.1 + 1e-4 * k as f64, 0.2, 0.3], &[Reading::Missing], &cmd, &cmd, &[], None, false);
            h.flags().stuck_sensor
        })
        .collect();
    assert!(flags[0], "dropped at once");
    assert!(!flags.last().unwrap(), "stuck_sensor never dropped (latched)");
}

#[test]
fn a_tendon_that_does_not_follow_its_command_is_flagged() {
    let cfg = HealthConfig::default();
    let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
    // Zero-mean innovations: no bias.
    let acc = |k: usize| [Reading::Accepted { nis: 3.0, white: if k.is_multiple_of(2) { [1.0, -1.0, 0.5] } else { [-1.0, 1.0, -0.5] } }];
    let cmd = [1e-4, 0.0, -1e-4];
    for k in 0..cfg.window {
        // A different reading every tick: not stuck.
        h.update(&[k as f64, 0.0, 0.0], &acc(k), &cmd, &cmd, &[], None, true);
    }
    assert!(h.flags().healthy(), "{:?}", h.flags());
    for k in 0..cfg.window {
        h.update(&[k as f64 + 0.5, 0.0, 0.0], &acc(k), &cmd, &[1e-4, 0.0, 0.0], &[], None, true);
    }
    assert!(h.flags().actuator && !h.flags().biased_sensor, "{:?}", h.flags());
}

#[test]
fn ticks_with_rejected_readings_and_uncertain_estimates_are_no_actuator_evidence() {
    let cfg = HealthConfig::default();
    let acc = |k: usize| Reading::Accepted { nis: 3.0, white: if k.is_multiple_of(2) { [1.0, -1.0, 0.5] } else { [-1.0, 1.0, -0.5] } };
    let cmd = [1e-4, 0.0, -1e-4];
    let still = [1e-4, 0.0, 0.0];
    // Two sensors; the estimate misses tendon 2's motion on 3 ticks in 4, the ticks where
    // sensor 1's reading was rejected: not flagged (the same ticks with both accepted are).
    for rejected in [true, false] {
        let mut h = HealthMonitor::new(cfg.clone(), 2).unwrap();
        for k in 0..5 * cfg.window {
            let second = if rejected && k % 4 != 0 { Reading::Rejected } else { acc(k) };
            let moved = if k % 4 != 0 { &still } else { &cmd };
            h.update(&[k as f64, 0.0, 0.0, 0.0, k as f64, 0.0], &[acc(k), second], &[cmd, [0.0; 3]].concat(), &[*moved, [0.0; 3]].concat(), &[], None, true);
        }
        assert_eq!(h.flags().actuator, !rejected, "{:?}", h.flags());
    }
    // All of tendon 2's commanded 2e-2 m over the window missing: within 3 posterior standard
    // deviations of its estimate (8 mm: 2.4e-2 m) not flagged, beyond them (5 mm) flagged.
    for (sd, flagged) in [(8e-3, false), (5e-3, true)] {
        let mut h = HealthMonitor::new(cfg.clone(), 1).unwrap();
        for k in 0..2 * cfg.window {
            let moved = if k < cfg.window { cmd } else { still };
            h.update(&[k as f64, 0.0, 0.0], &[acc(k)], &cmd, &moved, &[1e-3, 1e-3, sd], None, true);
        }
        assert_eq!(h.flags().actuator, flagged, "sd {sd}: {:?}", h.flags());
    }
}

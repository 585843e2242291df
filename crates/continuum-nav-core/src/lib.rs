//! # continuum-nav-core
//!
//! Pure-Rust numerics of continuum-nav: constant-curvature kinematics of multi-segment
//! tendon-driven continuum robots, the multistage extended Kalman filter that estimates their
//! tendon state from tip position sensors, and electromagnetism-inspired reactive navigation
//! (electric-field and magnetic-field methods) after the chapter "Reactive Navigation for
//! Continuum Manipulator in Unknown Environments". Scenario files, simulated sensors and the
//! closed loop live one layer up, in `continuum-nav-sim`.
//!
//! Units are SI (m, rad, s); frames follow REP-103. Every convention is in the repository's
//! `docs/design.md`. Each algorithm owns its settings ([`NavigatorConfig`], [`EstimatorConfig`]),
//! validated on construction.
//!
//! One control tick on a robot's computer (tip readings in, tendon rates out), allocation-light
//! and free of panics on bad input:
//!
//! ```
//! use continuum_nav_core::estimation::{EkfSettings, MultistageEkf};
//! use continuum_nav_core::obstacles::{Obstacles, Sphere};
//! use continuum_nav_core::{Navigator, NavigatorConfig, Robot};
//! use nalgebra::Vector3;
//!
//! let robot = Robot::uniform(3, 0.1, 0.01, 0.012)?;
//! let settings = EkfSettings::new(robot.n_tendons(), 0.01, 1e-10, 1e-6, 2e-3);
//! let mut ekf = MultistageEkf::new(robot.clone(), settings, &[0.0; 9])?;
//! let mut nav = Navigator::new(robot.clone(), NavigatorConfig::default(), Vector3::new(0.05, 0.0, 0.26), 0.01)?;
//! let seen = Obstacles { spheres: vec![Sphere::new(Vector3::new(0.05, 0.0, 0.15), 0.02)], points: Default::default() };
//!
//! let truth = [-0.004, 0.002, 0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
//! let mut u = vec![0.0; 9];
//! for _ in 0..200 {
//!     // y: the tip sensors (here noise-free readings of a static robot); NaN rows are missing.
//!     let y: Vec<f64> = robot.tips(&truth)?.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
//!     let q_hat = ekf.step(&[0.0; 9], &y)?.to_vec();
//!     if ekf.ready() {
//!         nav.command(&q_hat, &seen, &mut u)?; // tendon rates [m/s], within the limits
//!     }
//! }
//! assert!(ekf.ready() && u.iter().any(|v| *v != 0.0));
//! # Ok::<(), continuum_nav_core::Error>(())
//! ```

pub mod cloud;
pub mod cloud_motion;
pub mod control;
pub mod error;
pub mod estimation;
pub mod fields;
pub mod kinematics;
pub mod map;
pub mod motion;
pub mod navigation;
pub mod obstacles;
pub mod tracking;

pub use error::{Error, Result};
pub use estimation::{Acquisition, EkfSettings, EstimatorConfig, HealthConfig, HealthFlags, InitState, MultistageEkf};
pub use kinematics::{Config, Pose, Robot, Segment};
pub use navigation::{CommandInfo, Method, Mode, Navigator, NavigatorConfig, Priority, Supervisor};
pub use obstacles::{Obstacles, Sphere};
pub use tracking::{SphereTracker, TrackerConfig};

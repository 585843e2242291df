//! # continuum-nav-core
//!
//! Pure-Rust numerics of continuum-nav: constant-curvature kinematics of multi-segment
//! tendon-driven continuum robots, the multistage extended Kalman filter that estimates their
//! tendon state from tip position sensors, electromagnetism-inspired reactive navigation
//! (electric-field and magnetic-field methods) and the closed loop of the chapter
//! "Reactive Navigation for Continuum Manipulator in Unknown Environments".
//!
//! Units are SI (m, rad, s); frames follow REP-103. See DESIGN.md for every convention.

pub mod error;
pub mod control;
pub mod estimation;
pub mod fields;
pub mod kinematics;
pub mod navigation;
pub mod obstacles;
pub mod scenario;
pub mod sensor;
pub mod simulation;

pub use error::{Error, Result};
pub use estimation::{EkfSettings, MultistageEkf};
pub use kinematics::{Config, Pose, Robot, Segment};
pub use navigation::Navigator;
pub use obstacles::{Obstacles, Sphere};
pub use scenario::{Method, Scenario};
pub use simulation::{simulate, Metrics, SimResult};

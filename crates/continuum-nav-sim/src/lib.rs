//! # continuum-nav-sim
//!
//! The simulation layer of continuum-nav, above the numerics of `continuum-nav-core`: scenario
//! files composed from the algorithms' own configs and validated once ([`scenario`]), simulated
//! sensors ([`sensor`]), the world of moving spheres and goal sequences ([`world`]), the metrics
//! ([`metrics`]), the recorded arrays ([`recorder`]) and the closed loop of Fig. 11.6 as a
//! steppable [`Session`] (controller half [`Controller`], world half [`SimWorld`], the
//! [`Plant`] as the seam), run to the end by [`simulate()`].
//!
//! Data flows one way: scenario file -> [`Scenario`] -> [`run`] -> [`SimResult`] -> outputs.
//!
//! ```
//! use continuum_nav_sim::{simulate, Scenario};
//!
//! let sc = Scenario::from_toml("duration = 0.5\n[[goals]]\nposition = [0.05, 0.0, 0.26]\n")?;
//! let r = simulate(&sc, None, Some(1))?;
//! assert_eq!(r.metrics.ticks, 51);
//! assert_eq!(r.scenario.seed, 1);
//! # Ok::<(), continuum_nav_core::Error>(())
//! ```

pub mod acquisition;
pub mod body;
pub mod camera;
pub mod camera_map;
pub mod controller;
pub mod faults;
pub mod metrics;
pub mod plant;
pub mod recorder;
pub mod rod;
pub mod scenario;
pub mod sensor;
pub mod session;
pub mod shapes;
pub mod simulate;
pub mod tiles;
pub mod world;
pub mod world_loop;

pub use body::{Backbone, SampledBody, TrueBody};
pub use camera::{CameraSpec, DepthCamera};
pub use controller::{ControlTick, Controller};
pub use faults::{FaultSpec, Faults};
pub use metrics::{body_clearance, Metrics};
pub use plant::{ConstantCurvaturePlant, Plant, PlantModel, PlantSpec};
pub use recorder::Recorder;
pub use scenario::Scenario;
pub use session::{RunOptions, Session, SimResult};
pub use simulate::{build_estimator, run, simulate};
pub use world::GoalSequence;
pub use world_loop::{Observation, SimWorld};

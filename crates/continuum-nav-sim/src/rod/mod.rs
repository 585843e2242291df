//! A quasi-static Cosserat-rod model of the tendon robot (D. C. Rucker and R. J. Webster III,
//! "Statics and dynamics of continuum robots with general tendon routing and external loading",
//! IEEE T-RO 27(6), 2011), solved by shooting: the `cosserat-static` plant, a physical plant in
//! Rust that costs tens of microseconds per tick (docs/physics.md).
//!
//! [`model`]: the rod, its tendons and the RK4 integration along arc length; [`solve`]: the
//! shooting on the base wrench and the tensions; [`plant`]: the [`crate::Plant`] on top.

pub mod model;
pub mod plant;
pub mod solve;

pub use model::{Integration, Material, Node, RodModel, RodState, GRAVITY};
pub use plant::{commanded_lengths, CosseratStaticPlant, RodSettings};
pub use solve::{Equilibrium, Shooting, SolveStats, TendonUnknowns, TensionLaw, KINK_BAND};

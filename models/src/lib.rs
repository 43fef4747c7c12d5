//! # models — everything settle simulates
//!
//! The lowest crate of the workspace: the interfaces a co-simulation is made
//! of and their implementations. It knows nothing of files, MCAP or Python;
//! the `harness` crate runs these models and judges them.
//!
//! - [`plant`]: the [`Plant`] interface and the plants (analytic
//!   flexible joint, …). A plant is stepped by the master and never reads a
//!   clock.
//! - [`control`]: the [`ControlLaw`] interface (a law with explicit
//!   state) and the controllers (motor-side PD, …).
//! - [`reference`]: the [`Reference`] interface and rest-to-rest
//!   references (step, trapezoid, S-curve, quintic), each with its end time.
//! - [`port`]: named, unit-carrying vector signals shared by all three.
//! - [`ode`]: the fixed-step integrator the analytic plants use.
//! - [`robot`]: the description of a serial arm with flexible joints.
//! - [`dynamics`]: scalar-generic rigid-body kinematics and dynamics of
//!   that arm (FK, Jacobian, Newton–Euler, mass matrix), dual numbers welcome.
//! - [`shaping`]: input shapers and how they shape a reference (seed ch. 3–4).
//! - [`planning`]: time-optimal motion planning by Chebyshev pseudospectral
//!   trajectory optimization on clarabel (seed ch. 5).
//!
//! Units are SI throughout.
#![warn(missing_docs)]

pub mod control;
pub mod dynamics;
pub mod nlp;
pub mod ode;
pub mod planning;
pub mod plant;
pub mod port;
pub mod reference;
pub mod robot;
pub mod shaping;

pub use control::{ControlInput, ControlLaw, Controller};
pub use plant::Plant;
pub use port::{Layout, Port, Signals};
pub use reference::{Reference, ReferenceSample};

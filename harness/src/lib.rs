//! # harness — what runs settle's models and judges them
//!
//! - [`scenario`]: the scenario file — schema, loading, validation, errors;
//! - [`build`]: from a checked scenario to a run, once (the one fallible build);
//! - [`cosim`]: the co-simulation master (time, multi-rate, zero-order
//!   hold, sensors, actuators);
//! - [`record`]: MCAP writer and reader, message schemas;
//! - [`metrics`]: the scores, from traces; [`scoring`]: which traces;
//! - [`runner`]: one scenario end to end;
//! - [`gate`]: baselines, the regression gate, run comparison, sweeps;
//! - [`report`]: SVG plots and an HTML page of a run or a sweep;
//! - [`fmu`]: FMI 2.0 and 3.0 FMUs as plants (fmpy or native), and plants as FMUs;
//! - [`pyenv`]: the project-local Python environment for Python tools;
//! - [`table`]: the plain-text tables and numbers the reports print.
//!
//! Arrows go one way: `harness → models`; the `scenario` command line
//! (the root package) is built on this library.
#![warn(missing_docs)]

pub mod build;
pub mod cosim;
pub mod fmu;
pub mod gate;
pub mod metrics;
pub mod pyenv;
pub mod record;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod scoring;
pub mod similar;
pub mod table;
mod xml;

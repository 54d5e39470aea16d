//! swarmlight: a headless simulator of formation drone light shows under a port-Hamiltonian
//! (IDA-PBC) formation controller, with a CPU reference backend, metrics and telemetry.
//!
//! Data flows one way: scenario file → [`sim::Scenario`] → a [`sim::Backend`] → step records
//! → [`sim::Metrics`] and telemetry.

pub mod bench;
pub mod compare;
pub mod config;
pub mod control;
pub mod error;
pub mod gpu;
pub mod graph;
pub mod io;
pub mod lock;
pub mod look;
pub mod model;
pub mod par;
pub mod plot;
pub mod reference;
pub mod render;
pub mod report;
pub mod rng;
pub mod show;
pub mod sim;
pub mod site;
pub mod spatial;
pub mod sweep;
pub mod world;

pub use error::{Error, Result};

//! Simulation: the integrator, station crossings and synthetic shots.

pub mod integrator;
pub mod spec;
pub mod synth;

pub use integrator::{
    crossings, propagate, replay, IntegratorSettings, Propagation, SimError, StepRecord,
};

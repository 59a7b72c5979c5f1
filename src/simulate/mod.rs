//! Simulation: the integrator, station crossings and synthetic shots.
//!
//! - [`integrator`]: Dormand–Prince propagation, replay with dual numbers, station crossings;
//! - synthetic shots (`rangefit simulate`): [`spec`] (the spec file format), [`validate`] (its
//!   checks and facility lookup), [`scatter`] (the shot-to-shot scatter of the true aerodynamics),
//!   [`synth`] (simulation with seeded noise; re-exports the rest),
//!   [`write`](mod@write) (the shot, table and truth files), [`error`].

pub mod error;
pub mod integrator;
pub mod scatter;
pub mod spec;
pub mod synth;
pub mod validate;
pub mod write;

pub use integrator::{
    crossings, propagate, replay, FormulationChoice, IntegratorSettings, Propagation, SimError,
    StepRecord,
};

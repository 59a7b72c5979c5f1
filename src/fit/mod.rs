//! Identification: the problem, the automatic start, the solver, the uncertainty, multiple fits.

pub mod assemble;
pub mod at_solution;
pub mod config;
pub mod group_start;
pub mod identify;
pub mod mach_trend;
pub mod monte_carlo;
pub mod multi;
pub mod problem;
pub mod result;
pub mod schur;
pub mod select;
pub mod solver;
pub mod stability;
pub mod start;
pub mod summary;
pub mod uncertainty;
pub mod whiteness;

pub use config::{FitConfig, FitSettings, StateParam};
pub use identify::{check_inputs, fit_shot, FitError};
pub use multi::{fit_group, GroupFitResult};
pub use result::{FitResult, FitStatus, Flag, FlagKind};

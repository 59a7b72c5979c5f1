//! Identification: fitting the 6-DoF model to a shot's stations, alone or with other shots.
//!
//! The rooms of `fit/`, each importing only those listed before it (`tests/architecture.rs` keeps
//! it so):
//!
//! | layer | room | holds |
//! |---|---|---|
//! | schema | [`config`], [`result`] | what a fit is asked (the fit configuration) and what it answers (the result files: a fit, a group, and the blocks the studies add) |
//! | numerics | [`core`], [`start`] | the problem (residuals and their exact Jacobian), normal equations and the bounded step, the solver, the covariance; the automatic start from the data alone |
//! | problem builder | [`build`] | a shot, a configuration and a stage turned into a [`core::problem::FitProblem`], and rebuilt at a fit's solution |
//! | assessment | [`assess`] | a solved problem turned into a result: covariance, flags, status in words, the linear-theory stability block |
//! | single fit | [`single`] | [`fit_shot`]: check, start, race the start candidates, solve in stages, reject outliers, assess |
//! | group fit | [`group`] | [`fit_group`]: shots sharing coefficients, their joint start, consistency, the Mach-trend test and the shot-to-shot scatter (`group::repeatability`) |
//! | studies | [`studies`] | repeated fits on top: model selection, Monte Carlo σ, the whiteness test and coloured-residual σ |

pub mod assess;
pub mod build;
pub mod config;
pub mod core;
pub mod group;
pub mod result;
pub mod single;
pub mod start;
pub mod studies;

pub use config::{FitConfig, FitSettings, StateParam};
pub use group::fit_group;
pub use result::group::GroupFitResult;
pub use result::{FitResult, FitStatus, Flag, FlagKind};
pub use single::{check_inputs, fit_shot, FitError};

//! The numerical core of a fit, knowing nothing of shots or files: the problem (named, bounded
//! parameters → weighted residuals and their exact Jacobian), the normal equations with the Schur
//! complement of a multiple fit and the bounded QP step, the Levenberg–Marquardt solver, and the
//! covariance.

pub mod lanczos;
pub mod normal;
pub mod problem;
pub mod qp;
pub mod schur;
pub mod solver;
pub mod uncertainty;

//! The scalar type the equations of motion are written over.
//!
//! The same code runs with `f64` (simulation) and with num-dual dual vectors (exact forward-mode
//! derivatives of the discretised model for the fit Jacobian).

use num_dual::DualNum;

/// A real scalar: `f64` or a dual number over `f64`.
pub trait Scalar: DualNum<f64> + Copy + Send + Sync {}

impl<T: DualNum<f64> + Copy + Send + Sync> Scalar for T {}

/// Lift a constant into the scalar type.
#[inline(always)]
pub fn c<T: Scalar>(v: f64) -> T {
    T::from(v)
}

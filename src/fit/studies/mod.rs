//! Studies built on repeated fits of a shot or a group: model-structure selection, Monte Carlo σ,
//! and the whiteness test with its coloured-residual σ. Each fills its block of the result
//! ([`crate::fit::result::studies`]).

pub mod monte_carlo;
pub mod select;
pub mod whiteness;

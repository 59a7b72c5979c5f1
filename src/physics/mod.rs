//! Physics: the atmosphere, the aerodynamic model and the 6-DoF equations of motion.

pub mod aero;
pub mod atmosphere;
pub mod body;
pub mod coefficient;
pub mod effective;
pub mod eom;
pub mod frames;
pub mod linear_theory;
pub mod scalar;
pub mod table;
pub mod trim;

pub use aero::{AeroModel, AlphaForm, Coefficient, Term};
pub use atmosphere::{AirProperties, Atmosphere, Gas};
pub use body::BodyProperties;
pub use eom::{FlightContext, Formulation, StateVector, STATE_LEN};
pub use scalar::Scalar;

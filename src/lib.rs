//! # rangefit — ballistic-range trajectory reconstruction
//!
//! A model flies freely through a hall of shadowgraph stations; each station gives its time, position
//! and attitude. rangefit fits a 6-DoF rigid-body model to those measurements and identifies the
//! aerodynamic coefficients and the initial state, with uncertainties.
//!
//! The pipeline is the module list: [`input`] (files → domain types) → [`physics`] (atmosphere,
//! aerodynamic model, equations of motion) → [`simulate`] (integrator, station crossings, synthetic
//! shots) → [`fit`] (problem, start, solver, uncertainty, multiple fit, selection, Monte Carlo,
//! whiteness) → [`plan`] (test planning) → [`analysis`] (envelopes, the coefficient evaluator,
//! dynamic stability) → [`report`] (the presentation kit [`report::kit`] and the shot report on
//! it) → [`campaign`] (batch runs, the aerodynamic database, the campaign report on the same kit).
//! [`numeric`] and [`output`] (the one atomic file writer) serve every stage.
//!
//! ## Conventions (in full: `docs/conventions.md`)
//!
//! - **Range frame R**: X downrange, Y right looking downrange, Z down; gravity `(0, 0, +g)`.
//! - **Body frame B**: x toward the nose along the axis of symmetry, y right, z down; origin at the CG.
//! - **Attitude**: Z-Y-X Euler angles — yaw ψ about Z, pitch θ about the new Y, roll φ about body x;
//!   ψ > 0 nose right, θ > 0 nose up. The quaternion is body-to-range, scalar first `(w, x, y, z)`.
//! - **Flow**: body air-relative velocity `(u, v, w)`; `α_t = atan2(√(v²+w²), u)`; cross-flow unit
//!   vector `e_c = (0, v, w)/√(v²+w²)`; `α = atan2(w, u)`, `β = asin(v/V)`; rates `p̂ = pD/(2V)` etc.
//! - **Force** `F = q∞S[−C_A e_x − C_N e_c]`; **moment**
//!   `M = q∞SD[(C_l0 + C_lp p̂)e_x + C_m(0, c_z, −c_y) + C_np p̂ e_c + C_mqs(0, q̂, r̂)]`;
//!   a statically stable body has `C_m < 0` for `α_t > 0`, damping means `C_mqs < 0`.
//! - **Coefficients** are sums of terms `c·α_t^a·(M − M_ref)^b` (α_t in radians).
//! - **Units**: SI and radians inside; file fields carry their unit in their name.
#![warn(missing_docs)]

pub mod analysis;
pub mod app;
pub mod campaign;
pub mod cli;
pub mod fit;
pub mod flight;
pub mod input;
pub mod numeric;
pub mod output;
pub mod physics;
pub mod plan;
pub mod report;
pub mod simulate;

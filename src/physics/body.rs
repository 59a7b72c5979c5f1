//! Mass properties of the flight model.

use serde::{Deserialize, Serialize};

/// Mass, size and inertia of a rigid, constant-mass model (conventions.md §4), SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyProperties {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Reference diameter D, m.
    pub diameter_m: f64,
    /// Axial moment of inertia, kg m².
    pub ixx_kg_m2: f64,
    /// Transverse moment of inertia about y, kg m².
    pub iyy_kg_m2: f64,
    /// Transverse moment of inertia about z, kg m² (defaults to `iyy`).
    pub izz_kg_m2: f64,
    /// Products of inertia `[Ixy, Ixz, Iyz]`, kg m² (default zero).
    pub products_kg_m2: [f64; 3],
    /// CG position aft of the nose, m, if known (for moment transfer in reports).
    pub xcg_m: Option<f64>,
}

impl BodyProperties {
    /// Reference area `S = πD²/4`, m².
    pub fn reference_area_m2(&self) -> f64 {
        std::f64::consts::PI * self.diameter_m * self.diameter_m / 4.0
    }

    /// Inertia tensor (body axes) as a row-major 3×3 array.
    pub fn inertia(&self) -> [[f64; 3]; 3] {
        let [ixy, ixz, iyz] = self.products_kg_m2;
        [
            [self.ixx_kg_m2, -ixy, -ixz],
            [-ixy, self.iyy_kg_m2, -iyz],
            [-ixz, -iyz, self.izz_kg_m2],
        ]
    }
}

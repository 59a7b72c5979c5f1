//! The reference truths (`tests/data/reference/<id>.truth.json`, written by the independent SciPy
//! implementation): the case that was simulated and its noise-free station rows.

use rangefit::physics::BodyProperties;
use rangefit::simulate::spec::{AeroTermsFile, InitialStateFile};
use serde::Deserialize;

/// The body of a case.
#[derive(Deserialize)]
pub struct Model {
    pub mass_kg: f64,
    pub diameter_m: f64,
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
    pub izz_kg_m2: Option<f64>,
}

/// The atmosphere of a case.
#[derive(Deserialize)]
pub struct Atm {
    pub pressure_pa: f64,
    pub temperature_k: f64,
}

/// A station of a case.
#[derive(Deserialize)]
pub struct Station {
    pub x_m: f64,
}

/// What was simulated.
#[derive(Deserialize)]
pub struct Case {
    pub model: Model,
    pub atmosphere: Atm,
    pub aero: AeroTermsFile,
    pub mach_ref: f64,
    pub initial: InitialStateFile,
    pub stations: Vec<Station>,
    pub t_max_s: f64,
}

/// One noise-free station row.
#[derive(Deserialize)]
pub struct Row {
    pub t_s: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
    pub pitch_deg: f64,
    pub yaw_deg: f64,
    pub roll_deg: f64,
    pub mach: f64,
}

/// A truth file.
#[derive(Deserialize)]
pub struct Truth {
    pub case: Case,
    pub rows: Vec<Row>,
    pub rho: f64,
    pub speed_of_sound: f64,
}

/// The truth of reference shot `id` and its body (no products of inertia; `izz` = `iyy` unless
/// given).
pub fn load_truth(id: &str) -> (BodyProperties, Truth) {
    let path = super::reference_dir().join(format!("{id}.truth.json"));
    let truth: Truth = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let m = &truth.case.model;
    let body = BodyProperties {
        mass_kg: m.mass_kg,
        diameter_m: m.diameter_m,
        ixx_kg_m2: m.ixx_kg_m2,
        iyy_kg_m2: m.iyy_kg_m2,
        izz_kg_m2: m.izz_kg_m2.unwrap_or(m.iyy_kg_m2),
        products_kg_m2: [0.0; 3],
        xcg_m: None,
    };
    (body, truth)
}

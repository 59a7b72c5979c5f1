//! The plan file (`rangefit plan PLAN.toml`), field for field, and its resolution into a
//! [`Plan`](super::Plan). Every error names the file and the field.
//!
//! ```toml
//! facility = "arf-207m"          # a facility name or a path ending in .toml (relative to this file)
//! mach_ref = 2.5
//! [model]                        # as in a shot file
//! mass_kg = 0.62
//! diameter_m = 0.05
//! ixx_kg_m2 = 1.6e-4
//! iyy_kg_m2 = 1.1e-4
//! [atmosphere]
//! pressure_pa = 101325.0
//! temperature_k = 293.15
//! [sigma]                        # optional: the facility's by default
//! angle_deg = 0.15
//! [aero]                         # expected coefficients: [value, alpha_power, mach_power]
//! CA = [[1.55, 0, 0], [-1.2, 2, 0]]
//! [terms]                        # the terms to be fitted (as a fit configuration's)
//! CA = ["a0", "a2"]
//! [fixed]                        # held terms (as a fit configuration's)
//! [tables.Cmqs]                  # optional expected tables, fitted knot by knot
//! alpha_deg = [0, 6, 12, 18, 30]
//! values = [0.72, 0.28, -0.22, -0.07, -0.07]
//! [[shot]]
//! mach = 2.8
//! alpha0_deg = 6.0
//! p_rad_s = 0.0                  # optional (or twist_calibres = n: 2πV/(nD) at launch, fitted)
//! count = 2                      # optional, default 1
//! [sweep]                        # optional
//! alpha0_deg = [2, 4, 6, 8, 10, 12, 14]
//! max_shots = 6
//! ```

use super::Plan;
use crate::fit::config::{FitConfig, FitConfigFile, PointPriorFile, PriorTableFile, TermPriorFile};
use crate::input::error::read_text;
use crate::input::facility::is_facility_path;
use crate::input::{find_facility, load_facility_at, FacilityLocation, InputError};
use crate::physics::table::{tables_from_file, TableFile};
use crate::physics::{Atmosphere, BodyProperties};
use crate::simulate::spec::{aero_from_file, AeroTermsFile, InitialStateFile};
use crate::simulate::synth::{AtmosphereSpec, ModelSpec, SigmaSpec, SimulationSpec};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A planned shot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannedShot {
    /// Mach number at launch.
    #[serde(default)]
    pub mach: f64,
    /// Initial total angle of attack, deg.
    #[serde(default)]
    pub alpha0_deg: f64,
    /// Spin, rad/s (default 0).
    #[serde(default)]
    pub p_rad_s: f64,
    /// Rifling twist, calibres per turn, instead of `p_rad_s`: the launch spin `2πV/(nD)`; the
    /// planned fit estimates the spin (fit.md, the three ways a spin is known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twist_calibres: Option<f64>,
    /// Number of such shots (default 1).
    #[serde(default = "one")]
    pub count: usize,
    /// Full initial state instead of `mach`/`alpha0_deg` (as a simulation spec's `[initial]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialStateFile>,
}

fn one() -> usize {
    1
}

/// The `[sweep]` table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Initial amplitudes, deg (default 2, 4, …, 14).
    #[serde(default)]
    pub alpha0_deg: Option<Vec<f64>>,
    /// Largest number of shots (default 6).
    #[serde(default)]
    pub max_shots: Option<usize>,
}

/// The plan file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    /// Facility name or path.
    pub facility: String,
    /// M_ref of the terms.
    pub mach_ref: f64,
    /// Body.
    pub model: ModelSpec,
    /// Air.
    pub atmosphere: AtmosphereSpec,
    /// Measurement σ's (default the facility's).
    #[serde(default)]
    pub sigma: Option<SigmaSpec>,
    /// Expected coefficients.
    pub aero: AeroTermsFile,
    /// Expected coefficient tables, fitted knot by knot (`[tables.Cmqs]` with its `values`).
    #[serde(default)]
    pub tables: BTreeMap<String, TableFile>,
    /// Terms to be fitted.
    pub terms: BTreeMap<String, Vec<String>>,
    /// Held terms.
    #[serde(default)]
    pub fixed: BTreeMap<String, f64>,
    /// Planned shots.
    pub shot: Vec<PlannedShot>,
    /// Sweeps.
    #[serde(default)]
    pub sweep: SweepFile,
    /// Simulation time limit, s (default 5).
    #[serde(default)]
    pub t_max_s: Option<f64>,
    /// Priors on terms, as in a fit configuration (`[priors]`).
    #[serde(default)]
    pub priors: BTreeMap<String, TermPriorFile>,
    /// Priors at a point (`[[prior]]`).
    #[serde(default)]
    pub prior: Vec<PointPriorFile>,
    /// Priors from a table (`[[prior_table]]`, relative to the plan file).
    #[serde(default)]
    pub prior_table: Vec<PriorTableFile>,
}

/// Read and resolve a plan file.
pub fn load_plan(path: &Path) -> Result<Plan, InputError> {
    let text = read_text(path)?;
    let f: PlanFile = toml::from_str(&text).map_err(|e| InputError::toml(path, &text, &e))?;
    let field = |name: &str, m: String| InputError::field(path, name, m);
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // As a shot file's facility (`input::shot`): a name not found, or a path with no file, is an
    // error of the plan file's field.
    let location = find_facility(&f.facility, dir).map_err(|e| e.named_by(path.to_path_buf()))?;
    if let FacilityLocation::File(p) = &location {
        if is_facility_path(&f.facility) && !p.is_file() {
            return Err(field(
                "facility",
                format!(
                    "expected an existing facility file, found no file at '{}' (from \"{}\", relative to the plan file)",
                    p.display(),
                    f.facility
                ),
            ));
        }
    }
    let facility = load_facility_at(&location)?;
    if f.shot.is_empty() {
        return Err(field("shot", "expected at least one [[shot]]".into()));
    }
    for (i, s) in f.shot.iter().enumerate() {
        check_shot(s, i + 1, &field)?;
    }
    let mut aero = aero_from_file(&f.aero, f.mach_ref).map_err(|e| field("aero", e))?;
    // The expected tables need their values (`tables.Cmqs.values: missing …`).
    aero.tables = tables_from_file(&f.tables).map_err(|e| match e.split_once(": ") {
        Some((name, m)) => field(name, m.into()),
        None => field("tables", e),
    })?;
    let cfg_file = FitConfigFile {
        mach_ref: Some(f.mach_ref),
        terms: Some(f.terms.clone()),
        fixed: f.fixed.clone(),
        tables: f.tables.clone(),
        priors: f.priors.clone(),
        prior: f.prior.clone(),
        prior_table: f.prior_table.clone(),
        ..FitConfigFile::default()
    };
    // The configuration's messages start with their field (`terms.Cm: …`, `fixed."Clp.a0": …`,
    // `mach_ref: …`): that field of the plan file.
    let config =
        FitConfig::from_file(cfg_file, path).map_err(|e| match e.message.split_once(": ") {
            Some((name, m)) if !name.is_empty() && !name.contains(' ') => field(name, m.into()),
            _ => field("terms", e.message),
        })?;
    let body = BodyProperties {
        mass_kg: f.model.mass_kg,
        diameter_m: f.model.diameter_m,
        ixx_kg_m2: f.model.ixx_kg_m2,
        iyy_kg_m2: f.model.iyy_kg_m2,
        izz_kg_m2: f.model.izz_kg_m2.unwrap_or(f.model.iyy_kg_m2),
        products_kg_m2: [0.0; 3],
        xcg_m: f.model.xcg_m,
    };
    let atmosphere = Atmosphere {
        pressure_pa: f.atmosphere.pressure_pa,
        temperature_k: f.atmosphere.temperature_k,
        relative_humidity: f.atmosphere.relative_humidity,
        gas: facility.gas,
    };
    let template = template_of(&f, path);
    let sweep_alpha0_deg = f
        .sweep
        .alpha0_deg
        .clone()
        .unwrap_or_else(|| (1..=7).map(|k| 2.0 * k as f64).collect());
    Ok(Plan {
        path: path.to_path_buf(),
        facility,
        body,
        atmosphere,
        aero,
        config,
        template,
        shots: f.shot,
        sweep_alpha0_deg,
        max_shots: f.sweep.max_shots.unwrap_or(6).max(1),
    })
}

/// Planned shot `n` (from 1): a Mach number unless its initial state is given, a twist or a spin
/// (not both), `0 ≤ alpha0_deg < 90`, a count ≥ 1.
fn check_shot(
    s: &PlannedShot,
    n: usize,
    field: &dyn Fn(&str, String) -> InputError,
) -> Result<(), InputError> {
    if s.initial.is_none() && !(s.mach.is_finite() && s.mach > 0.0) {
        return Err(field(
            &format!("shot[{}].mach", n),
            format!("expected a Mach number > 0, found {}", s.mach),
        ));
    }
    if let Some(n) = s.twist_calibres {
        let at = format!("shot[{}].twist_calibres", n);
        crate::physics::linear_theory::check_twist(n).map_err(|m| field(&at, m))?;
        let p_given = s.p_rad_s != 0.0 || s.initial.is_some_and(|i| i.p_rad_s != 0.0);
        if p_given {
            return Err(field(&at, "give the twist or p_rad_s, not both".into()));
        }
    }
    if !(s.alpha0_deg.is_finite() && (0.0..90.0).contains(&s.alpha0_deg)) {
        return Err(field(
            &format!("shot[{}].alpha0_deg", n),
            format!("expected 0 ≤ alpha0_deg < 90, found {}", s.alpha0_deg),
        ));
    }
    if s.count == 0 {
        return Err(field(&format!("shot[{}].count", n), "expected ≥ 1".into()));
    }
    Ok(())
}

/// The simulation spec every planned shot is flown from (its initial state replaced by each
/// shot's).
fn template_of(f: &PlanFile, path: &Path) -> SimulationSpec {
    SimulationSpec {
        id: "plan".into(),
        facility: f.facility.clone(),
        seed: 0,
        model: f.model,
        atmosphere: f.atmosphere,
        mach_ref: f.mach_ref,
        aero: f.aero.clone(),
        tables: f.tables.clone(),
        scatter: None,
        sigma: f.sigma,
        // Replaced by each planned shot's initial state.
        initial: InitialStateFile::from_state(
            0.0,
            &[
                0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            ],
        ),
        t_max_s: f.t_max_s.unwrap_or(5.0),
        measure_roll: false,
        stations: None,
        missing: vec![],
        missing_fraction: None,
        outlier: vec![],
        path: path.to_path_buf(),
    }
}

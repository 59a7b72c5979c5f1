//! Fit configuration (`--config FIT.toml`). The form of the fit issue is the contract:
//!
//! ```toml
//! mach_ref = 2.5                 # optional; default: the shot's mean Mach, stated in the result
//! [terms]                        # free terms by exponent: aK = α_t^K, mJ = (M − M_ref)^J, aKmJ = both;
//!                                # over the whole circle sK = sin Kα_t (CN, Cm, Cnp), cK = cos Kα_t (CA, Cmqs, Clp, Cl0)
//! CA   = ["a0", "a2", "m1"]
//! Cm   = ["a1", "a3"]
//! [fixed]                        # terms held at a value, not fitted
//! "Clp.a0" = -0.02
//! [bounds]                       # optional bounds on free terms
//! "Cm.a1" = [-5.0, 0.0]
//! [[constraint]]                 # optional linear inequality: Σ weight · term ≤ le
//! terms = { "Cmqs.a0" = 1.0, "Cmqs.a2" = 0.0305 }
//! le = 0.0
//! [tables.Cmqs]                  # a coefficient as knot values over α_t (deg), optionally × Mach
//! alpha_deg = [0, 4, 8, 12, 16]  # every knot is a free term, key `Cmqs@a8` (`Cmqs@a8m2.5`)
//! mach = [2.0, 3.0]              # optional
//! interpolation = "cubic"        # (default) or "linear"; a CN, Cm or Cnp table is 0 at 0°
//! values = [0.5, 0.4, 0.0, -0.2, -0.2, 0.5, 0.4, 0.0, -0.2, -0.2]  # optional starts, α-fastest
//! [initial]                      # values for held initial-state parameters (or starts)
//! p_rad_s = 1423.0               # or twist_calibres = 20.0: the start spin 2πV₀/(nD), fitted
//! [settings]                     # extension: solver settings, see FitSettings
//! max_iterations = 200
//! ```

pub mod prior;

pub use prior::{PointPriorFile, Prior, PriorAt, PriorTableFile, TermPriorFile};

use crate::physics::aero::{form_key, parse_form_key};
pub use crate::physics::table::TableFile;
use crate::physics::table::{milli, milli_text, TableGrid};
use crate::physics::AlphaForm;
use crate::physics::Coefficient;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An initial-state parameter, in parameter order. Files and results name it with its unit
/// (`pitch_deg`); inside the fit angles are radians (conventions: SI and radians inside).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StateParam {
    /// CG X, m.
    X,
    /// CG Y, m.
    Y,
    /// CG Z, m.
    Z,
    /// Velocity X, m/s.
    Vx,
    /// Velocity Y, m/s.
    Vy,
    /// Velocity Z, m/s.
    Vz,
    /// Roll φ (file: deg).
    Roll,
    /// Pitch θ (file: deg).
    Pitch,
    /// Yaw ψ (file: deg).
    Yaw,
    /// Body rate p, rad/s.
    P,
    /// Body rate q, rad/s.
    Q,
    /// Body rate r, rad/s.
    R,
}

impl StateParam {
    /// All parameters, in parameter order.
    pub const ALL: [StateParam; 12] = [
        StateParam::X,
        StateParam::Y,
        StateParam::Z,
        StateParam::Vx,
        StateParam::Vy,
        StateParam::Vz,
        StateParam::Roll,
        StateParam::Pitch,
        StateParam::Yaw,
        StateParam::P,
        StateParam::Q,
        StateParam::R,
    ];

    /// The name with its file unit, as in fit configurations and results.
    pub const fn name(self) -> &'static str {
        match self {
            StateParam::X => "x_m",
            StateParam::Y => "y_m",
            StateParam::Z => "z_m",
            StateParam::Vx => "vx_m_s",
            StateParam::Vy => "vy_m_s",
            StateParam::Vz => "vz_m_s",
            StateParam::Roll => "roll_deg",
            StateParam::Pitch => "pitch_deg",
            StateParam::Yaw => "yaw_deg",
            StateParam::P => "p_rad_s",
            StateParam::Q => "q_rad_s",
            StateParam::R => "r_rad_s",
        }
    }

    /// The parameter of index `i` in parameter order.
    pub fn from_index(i: usize) -> Option<StateParam> {
        StateParam::ALL.get(i).copied()
    }

    /// The parameter named `name` (with its unit), if any.
    pub fn from_name(name: &str) -> Option<StateParam> {
        StateParam::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether the file value is in degrees (the Euler angles).
    pub fn in_degrees(self) -> bool {
        matches!(self, StateParam::Roll | StateParam::Pitch | StateParam::Yaw)
    }

    /// A file value (m, m/s, deg, rad/s) in SI and radians.
    pub fn to_si(self, file_value: f64) -> f64 {
        if self.in_degrees() {
            file_value.to_radians()
        } else {
            file_value
        }
    }

    /// An SI value in the file unit.
    pub fn from_si(self, si_value: f64) -> f64 {
        if self.in_degrees() {
            si_value.to_degrees()
        } else {
            si_value
        }
    }
}

/// Names of the initial-state parameters, in parameter order, with their units
/// ([`StateParam::name`]).
pub const STATE_NAMES: [&str; 12] = {
    let mut names = [""; 12];
    let mut i = 0;
    while i < 12 {
        names[i] = StateParam::ALL[i].name();
        i += 1;
    }
    names
};

/// A linear inequality on terms: `Σ weight · term ≤ le`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintFile {
    /// Weights by term key.
    pub terms: BTreeMap<String, f64>,
    /// Right-hand side.
    pub le: f64,
}

/// Solver and diagnostics settings (the `[settings]` table). Every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitSettings {
    /// Most LM iterations of the final stage. Default 100.
    pub max_iterations: usize,
    /// Integrator local error tolerance. Default 1e-8: trajectory errors 2e-7 m and 4e-6° on the
    /// reference capsule (measured against a 1e-12 run), ~1e-4 of shadowgraph noise.
    pub integrator_tolerance: f64,
    /// A residual beyond this many σ flags its station. Default 4.
    pub outlier_sigma: f64,
    /// Refit without the flagged measurements (repeatedly, worst first). Default false.
    pub reject_outliers: bool,
    /// Most measurements `reject_outliers` may drop, as a fraction of all. Default 0.1.
    pub max_rejected_fraction: f64,
    /// Number of pitch-frequency candidates the automatic start tries. Default 4.
    pub start_candidates: usize,
    /// Iterations of the staged (linear-terms) fit from each candidate before they are ranked;
    /// the winner then continues. Default 8.
    pub stage1_iterations: usize,
    /// Race the start candidates: a later candidate gives up when it is far behind the best
    /// one and its progress cannot catch up, and its trajectories get a step budget set by the
    /// best one's (`fit::single::RACE_RATIO`, `CANDIDATE_STEP_FACTOR`). Default true; false
    /// runs every candidate's staged fit to its full budget (same winner, slower tail).
    pub race_starts: bool,
    /// Fit the spin rate even when roll is not measured (it is then seen only through the
    /// gyroscopic coupling of pitch and yaw; the roll angle stays held because it is degenerate
    /// with the body rates q, r). Default false.
    pub fit_roll: bool,
    /// |ρ| above which a pair of parameters is flagged as highly correlated. Default 0.98.
    pub correlation_threshold: f64,
    /// Convergence: stop when an accepted step lowers χ² by less than this. Default 1e-6
    /// (a millionth of the Δχ² = 1 that separates 1σ).
    pub chi2_tolerance: f64,
    /// Wall-clock budget of one shot's fit (all stages), s: the solver stops with status
    /// `time_limit` when it runs out. Default 60: a backstop only (a typical shot takes 0.1–3 s;
    /// a fit that cannot converge stops earlier at the no-progress test, `fit::core::solver`).
    pub time_limit_s: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            max_iterations: 100,
            integrator_tolerance: 1e-8,
            outlier_sigma: 4.0,
            reject_outliers: false,
            max_rejected_fraction: 0.1,
            start_candidates: 4,
            stage1_iterations: 8,
            race_starts: true,
            fit_roll: false,
            correlation_threshold: 0.98,
            chi2_tolerance: 1e-6,
            time_limit_s: 60.0,
        }
    }
}

impl FitSettings {
    /// Check ranges; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if self.max_iterations == 0 {
            return Err("settings.max_iterations: must be ≥ 1".into());
        }
        if !pos(self.integrator_tolerance) || self.integrator_tolerance > 1e-4 {
            return Err(format!(
                "settings.integrator_tolerance: must be in (0, 1e-4], found {}",
                self.integrator_tolerance
            ));
        }
        if !pos(self.outlier_sigma) {
            return Err(format!(
                "settings.outlier_sigma: must be > 0, found {}",
                self.outlier_sigma
            ));
        }
        if !(0.0..=0.5).contains(&self.max_rejected_fraction) {
            return Err(format!(
                "settings.max_rejected_fraction: must be in [0, 0.5], found {}",
                self.max_rejected_fraction
            ));
        }
        if self.start_candidates == 0 {
            return Err("settings.start_candidates: must be ≥ 1".into());
        }
        if !(self.correlation_threshold > 0.0 && self.correlation_threshold < 1.0) {
            return Err(format!(
                "settings.correlation_threshold: must be in (0, 1), found {}",
                self.correlation_threshold
            ));
        }
        if !pos(self.time_limit_s) {
            return Err(format!(
                "settings.time_limit_s: must be > 0, found {}",
                self.time_limit_s
            ));
        }
        if !pos(self.chi2_tolerance) {
            return Err(format!(
                "settings.chi2_tolerance: must be > 0, found {}",
                self.chi2_tolerance
            ));
        }
        Ok(())
    }
}

/// The fit configuration file, field for field.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitConfigFile {
    /// Reference Mach number.
    pub mach_ref: Option<f64>,
    /// Free terms per coefficient.
    #[serde(default)]
    pub terms: Option<BTreeMap<String, Vec<String>>>,
    /// Held terms.
    #[serde(default)]
    pub fixed: BTreeMap<String, f64>,
    /// Bounds of free terms.
    #[serde(default)]
    pub bounds: BTreeMap<String, [f64; 2]>,
    /// Linear inequality constraints.
    #[serde(default)]
    pub constraint: Vec<ConstraintFile>,
    /// Values of held state parameters, or starts of free ones.
    #[serde(default)]
    pub initial: BTreeMap<String, f64>,
    /// Coefficient tables by coefficient key.
    #[serde(default)]
    pub tables: BTreeMap<String, TableFile>,
    /// Solver settings.
    #[serde(default)]
    pub settings: FitSettings,
    /// Priors on terms (`[priors]`).
    #[serde(default)]
    pub priors: BTreeMap<String, TermPriorFile>,
    /// Priors on a coefficient at a point (`[[prior]]`).
    #[serde(default)]
    pub prior: Vec<PointPriorFile>,
    /// Priors from a table's rows (`[[prior_table]]`).
    #[serde(default)]
    pub prior_table: Vec<PriorTableFile>,
}

/// A resolved table of a fit configuration: its grid and optional starts.
#[derive(Debug, Clone, PartialEq)]
pub struct TableSpec {
    /// The grid.
    pub grid: Arc<TableGrid>,
    /// Starts of the knot values, α-fastest.
    pub starts: Option<Vec<f64>>,
}

impl TableSpec {
    /// Resolve `[tables.<coef>]`; errors name the field.
    pub fn from_file(coef: &str, f: &TableFile) -> Result<TableSpec, String> {
        let grid = f.grid(coef)?;
        if let Some(v) = &f.values {
            f.check_values(coef, &grid, v)?;
        }
        Ok(TableSpec {
            grid: Arc::new(grid),
            starts: f.values.clone(),
        })
    }

    /// The term keys of the knots, in value order.
    pub fn keys(&self) -> Vec<TermKey> {
        (0..self.grid.n_knots())
            .map(|k| TermKey::knot_of(&self.grid, k))
            .collect()
    }
}

/// A table knot's position, to 1e-3 deg and 1e-3 in Mach ([`crate::physics::table::milli`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Knot {
    /// α_t of the knot, 1e-3 deg.
    pub alpha_milli: i64,
    /// Mach of the knot, 1e-3 (absent for a table in α_t alone).
    pub mach_milli: Option<i64>,
}

impl Knot {
    /// α_t of the knot, deg.
    pub fn alpha_deg(&self) -> f64 {
        self.alpha_milli as f64 / 1000.0
    }

    /// Mach of the knot.
    pub fn mach(&self) -> Option<f64> {
        self.mach_milli.map(|m| m as f64 / 1000.0)
    }
}

/// A term reference: coefficient and exponents (a power or harmonic term), or a coefficient's
/// table knot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct TermKey {
    /// The coefficient.
    pub coefficient: Coefficient,
    /// How the term varies with α_t: a power (the default) or a harmonic `cos Kα_t`, `sin Kα_t`.
    #[serde(default, skip_serializing_if = "AlphaForm::is_power")]
    pub alpha_form: AlphaForm,
    /// α_t exponent, or the harmonic order K (0 for a knot).
    pub alpha_power: u32,
    /// (M − M_ref) exponent (0 for a knot).
    pub mach_power: u32,
    /// The knot of the coefficient's table, for a table term (`Cmqs@a10`); `None` for a power
    /// term.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knot: Option<Knot>,
}

impl TermKey {
    /// The power term `coefficient · α_t^alpha_power · (M − M_ref)^mach_power`.
    pub fn power(coefficient: Coefficient, alpha_power: u32, mach_power: u32) -> TermKey {
        TermKey {
            coefficient,
            alpha_form: AlphaForm::Power,
            alpha_power,
            mach_power,
            knot: None,
        }
    }

    /// The term `coefficient · f(α_t) · (M − M_ref)^mach_power` of any form: `α_t^K`, `cos Kα_t`
    /// or `sin Kα_t`.
    pub fn of_form(
        coefficient: Coefficient,
        alpha_form: AlphaForm,
        alpha_power: u32,
        mach_power: u32,
    ) -> TermKey {
        TermKey {
            coefficient,
            alpha_form,
            alpha_power,
            mach_power,
            knot: None,
        }
    }

    /// Whether the key is a harmonic term (`cK`, `sK`).
    pub fn is_harmonic(&self) -> bool {
        self.knot.is_none() && !self.alpha_form.is_power()
    }

    /// `f(α_t)` of the term (not a knot) at `alpha_t_rad`.
    pub fn alpha_factor(&self, alpha_t_rad: f64) -> f64 {
        self.alpha_form.value(self.alpha_power, alpha_t_rad)
    }

    /// Why a harmonic key does not suit its coefficient, if it does not: a directional
    /// coefficient (`CN`, `Cm`, `Cnp`) takes sines, a scalar one cosines.
    pub fn form_error(&self) -> Option<String> {
        if !self.is_harmonic() {
            return None;
        }
        let want = AlphaForm::harmonic_of(self.coefficient);
        if self.alpha_form == want {
            return (want == AlphaForm::Sin && self.alpha_power == 0).then(|| {
                format!(
                    "sin 0·α_t is 0: a sine term needs K ≥ 1 ({}.s1, {}.s2, …)",
                    self.coefficient, self.coefficient
                )
            });
        }
        let c = self.coefficient;
        Some(match want {
            AlphaForm::Sin => format!(
                "{c} acts along the cross-flow and vanishes at 0° and 180°: its harmonics are sine terms sK (e.g. '{c}.s{}'), not cosines",
                self.alpha_power.max(1)
            ),
            _ => format!(
                "{c} is a scalar coefficient, even in α_t: its harmonics are cosine terms cK (e.g. '{c}.c{}', c0 the constant), not sines",
                self.alpha_power
            ),
        })
    }

    /// The knot of value index `k` of `grid`.
    pub fn knot_of(grid: &TableGrid, k: usize) -> TermKey {
        let (a, m) = grid.knot(k);
        TermKey {
            coefficient: grid.coefficient,
            alpha_form: AlphaForm::Power,
            alpha_power: 0,
            mach_power: 0,
            knot: Some(Knot {
                alpha_milli: milli(a),
                mach_milli: m.map(milli),
            }),
        }
    }

    /// Whether the key is a power term (not a harmonic one, not a table knot).
    pub fn is_power(&self) -> bool {
        self.knot.is_none() && self.alpha_form.is_power()
    }

    /// Parse `Cm.a3`, a harmonic key `Cm.s2`, `CA.c1m1`, or a knot key `Cmqs@a10`,
    /// `Cmqs@a10m2.5` (a harmonic of the wrong kind parses: [`TermKey::form_error`] says why it
    /// is refused).
    pub fn parse(s: &str) -> Option<TermKey> {
        if let Some((c, k)) = s.split_once('@') {
            let coefficient = Coefficient::from_key(c)?;
            let k = k.strip_prefix('a')?;
            let (a, m) = match k.split_once('m') {
                Some((a, m)) => (a, Some(m)),
                None => (k, None),
            };
            let number = |t: &str| t.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0);
            let alpha_milli = milli(number(a)?);
            let mach_milli = match m {
                Some(m) => Some(milli(number(m)?)),
                None => None,
            };
            return Some(TermKey {
                coefficient,
                alpha_form: AlphaForm::Power,
                alpha_power: 0,
                mach_power: 0,
                knot: Some(Knot {
                    alpha_milli,
                    mach_milli,
                }),
            });
        }
        let (c, e) = s.split_once('.')?;
        let coefficient = Coefficient::from_key(c)?;
        let (form, alpha_power, mach_power) = parse_form_key(e)?;
        Some(TermKey::of_form(coefficient, form, alpha_power, mach_power))
    }

    /// `Cm.a3`, `Cm.s2`, or `Cmqs@a10` / `Cmqs@a10m2.5` for a knot.
    pub fn key(&self) -> String {
        match self.knot {
            None => format!(
                "{}.{}",
                self.coefficient,
                form_key(self.alpha_form, self.alpha_power, self.mach_power)
            ),
            Some(k) => format!("{}@{}", self.coefficient, knot_text(&k)),
        }
    }

    /// Short name: `Cma3`, `Cms2`, or the key for a knot (`Cmqs@a10`).
    pub fn name(&self) -> String {
        match self.knot {
            None => format!(
                "{}{}",
                self.coefficient,
                form_key(self.alpha_form, self.alpha_power, self.mach_power)
            ),
            Some(_) => self.key(),
        }
    }
}

/// `a10` or `a10m2.5`.
fn knot_text(k: &Knot) -> String {
    match k.mach_milli {
        None => format!("a{}", milli_text(k.alpha_milli)),
        Some(m) => format!("a{}m{}", milli_text(k.alpha_milli), milli_text(m)),
    }
}

/// The `[initial]` key of the rifling twist, calibres per turn.
pub const TWIST_KEY: &str = "twist_calibres";
pub use crate::physics::linear_theory::{check_twist, twist_spin_rad_s, MIN_TWIST_CALIBRES};

/// A resolved fit configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct FitConfig {
    /// Reference Mach (None: the shot's mean Mach).
    pub mach_ref: Option<f64>,
    /// Free terms.
    pub free: Vec<TermKey>,
    /// Held terms and values.
    pub fixed: Vec<(TermKey, f64)>,
    /// Bounds of free terms.
    pub bounds: Vec<(TermKey, f64, f64)>,
    /// Linear constraints `Σ w·term ≤ le`.
    pub constraints: Vec<(Vec<(TermKey, f64)>, f64)>,
    /// Initial-state values (file units: m, m/s, deg, rad/s).
    pub initial: BTreeMap<StateParam, f64>,
    /// The rifling twist, calibres per turn (`[initial] twist_calibres`; negative for a
    /// left-hand twist): the start spin of each shot is `2πV₀/(nD)` at its own first-station
    /// speed, and the spin is fitted when the roll is not measured.
    pub twist_calibres: Option<f64>,
    /// Coefficient tables (their knots are in `free`, or in `fixed` when held).
    pub tables: Vec<TableSpec>,
    /// Settings.
    pub settings: FitSettings,
    /// Priors ([`prior`]): `[priors]` in key order, then `[[prior]]`, then each
    /// `[[prior_table]]`'s rows in file order.
    pub priors: Vec<Prior>,
}

/// Error in a fit configuration; names the file and field.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ConfigError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

impl FitConfig {
    /// The default model of a body that flies about a trim far from nose-first (the automatic
    /// start's [`crate::fit::start::TRIM_START_MIN_DEG`]): `CA.c0, CN.s1, Cm.s1, Cm.s2, Cmqs.c0`,
    /// the two-harmonic moment that places one movable trim between 0° and 180° (Aslanov &
    /// Timbai 1997) with constant axial force and damping and the normal force's first harmonic.
    pub fn full_circle_terms() -> Vec<TermKey> {
        let k = |c, f, a| TermKey::of_form(c, f, a, 0);
        vec![
            k(Coefficient::CA, AlphaForm::Cos, 0),
            k(Coefficient::CN, AlphaForm::Sin, 1),
            k(Coefficient::Cm, AlphaForm::Sin, 1),
            k(Coefficient::Cm, AlphaForm::Sin, 2),
            k(Coefficient::Cmqs, AlphaForm::Cos, 0),
        ]
    }

    /// The configuration with the spin fitted (`settings.fit_roll`): for a spin the start
    /// estimated (the yaw motion's arms, the twist) and for a result whose spin was fitted.
    pub fn with_spin_fitted(&self) -> FitConfig {
        let mut c = self.clone();
        c.settings.fit_roll = true;
        c
    }

    /// Whether the free terms are the default linear set and nothing else is configured of the
    /// model (no held terms, tables, bounds or constraints): the model a shot gets without
    /// `[terms]`.
    pub fn is_default_model(&self) -> bool {
        self.free == FitConfig::default().free
            && self.fixed.is_empty()
            && self.tables.is_empty()
            && self.bounds.is_empty()
            && self.constraints.is_empty()
    }
}

impl Default for FitConfig {
    /// The default model: the classical linear set `CA.a0, CN.a1, Cm.a1, Cmqs.a0`.
    fn default() -> Self {
        let k = |c, a| TermKey::power(c, a, 0);
        FitConfig {
            mach_ref: None,
            free: vec![
                k(Coefficient::CA, 0),
                k(Coefficient::CN, 1),
                k(Coefficient::Cm, 1),
                k(Coefficient::Cmqs, 0),
            ],
            fixed: vec![],
            bounds: vec![],
            constraints: vec![],
            initial: BTreeMap::new(),
            twist_calibres: None,
            tables: vec![],
            settings: FitSettings::default(),
            priors: vec![],
        }
    }
}

impl FitConfig {
    /// Resolve a parsed file; `path` names the file in errors.
    pub fn from_file(f: FitConfigFile, path: &Path) -> Result<FitConfig, ConfigError> {
        let err = |m: String| ConfigError {
            path: path.to_path_buf(),
            message: m,
        };
        let parse = |field: &str, k: &str| {
            let key = TermKey::parse(k).ok_or_else(|| {
                err(format!(
                    "{field}: '{k}' is not a term key (expected e.g. 'Cm.a1', 'CA.m1', 'Cmqs.a2m1', a harmonic 'Cm.s2', 'CA.c1', 'Cm.s1m1', or a table knot 'Cmqs@a10', 'Cmqs@a10m2.5'; coefficients CA, CN, Cm, Cmqs, Clp, Cl0, Cnp)"
                ))
            })?;
            match key.form_error() {
                Some(why) => Err(err(format!("{field}: '{k}': {why}"))),
                None => Ok(key),
            }
        };
        let mut cfg = FitConfig {
            free: vec![],
            ..FitConfig::default()
        };
        if let Some(m) = f.mach_ref {
            if !m.is_finite() || m < 0.0 {
                return Err(err(format!(
                    "mach_ref: must be a finite number ≥ 0, found {m}"
                )));
            }
            cfg.mach_ref = Some(m);
        }
        let default_terms = f.terms.is_none();
        cfg.free = match &f.terms {
            None => FitConfig::default().free,
            Some(t) => parse_free_terms(t).map_err(err)?,
        };
        cfg.add_tables(&f.tables, default_terms).map_err(err)?;
        for (k, v) in &f.fixed {
            let key = parse(&format!("fixed.\"{k}\""), k)?;
            if key.knot.is_some() {
                cfg.hold_knot(key, k, *v).map_err(err)?;
                continue;
            }
            if !v.is_finite() {
                return Err(err(format!("fixed.\"{k}\": must be finite")));
            }
            if cfg.free.contains(&key) {
                return Err(err(format!(
                    "fixed.\"{k}\": the term is also listed as free in [terms]"
                )));
            }
            cfg.fixed.push((key, *v));
        }
        for (k, [lo, hi]) in &f.bounds {
            let key = parse(&format!("bounds.\"{k}\""), k)?;
            if !cfg.free.contains(&key) {
                return Err(err(format!(
                    "bounds.\"{k}\": bounds apply to free terms; '{k}' is not in [terms]{}",
                    cfg.knot_hint(&key)
                )));
            }
            if lo.is_nan() || hi.is_nan() || lo >= hi {
                return Err(err(format!(
                    "bounds.\"{k}\": need lower < upper, found [{lo}, {hi}]"
                )));
            }
            cfg.bounds.push((key, *lo, *hi));
        }
        for (i, c) in f.constraint.iter().enumerate() {
            let mut row = vec![];
            for (k, w) in &c.terms {
                let key = parse(&format!("constraint[{i}].terms"), k)?;
                if !cfg.free.contains(&key) {
                    return Err(err(format!(
                        "constraint[{i}].terms: '{k}' is not a free term{}",
                        cfg.knot_hint(&key)
                    )));
                }
                if !w.is_finite() {
                    return Err(err(format!(
                        "constraint[{i}].terms.\"{k}\": weight must be finite"
                    )));
                }
                row.push((key, *w));
            }
            if row.is_empty() || !c.le.is_finite() {
                return Err(err(format!(
                    "constraint[{i}]: needs at least one term and a finite 'le'"
                )));
            }
            cfg.constraints.push((row, c.le));
        }
        cfg.resolve_initial(&f.initial).map_err(err)?;
        cfg.priors = cfg.resolve_priors(&f, path).map_err(err)?;
        f.settings.validate().map_err(err)?;
        cfg.settings = f.settings;
        if let Some(why) = cfg.duplicate_constant() {
            return Err(err(why));
        }
        if cfg.free.is_empty() {
            return Err(err("terms: no free term; a fit needs at least one".into()));
        }
        Ok(cfg)
    }

    /// Resolve `[tables]`: each table's knots become free terms after `[terms]`' (in value
    /// order). A free power term of a tabled coefficient must vary with what its table does not
    /// (a Mach power beside a table in α_t alone), else the two are degenerate; without `[terms]`
    /// the default linear set leaves out the tabled coefficients.
    fn add_tables(
        &mut self,
        tables: &BTreeMap<String, TableFile>,
        default_terms: bool,
    ) -> Result<(), String> {
        for (coef, t) in tables {
            let spec = TableSpec::from_file(coef, t)?;
            let c = spec.grid.coefficient;
            let alpha_only = spec.grid.mach.is_empty();
            if default_terms {
                self.free.retain(|k| k.coefficient != c);
            }
            if let Some(k) = self.free.iter().find(|k| {
                k.coefficient == c && k.knot.is_none() && !(alpha_only && k.mach_power > 0)
            }) {
                return Err(format!(
                    "terms.{coef}: '{}' is free beside [tables.{coef}], which already spans it{}; hold it in [fixed] or drop it",
                    form_key(k.alpha_form, k.alpha_power, k.mach_power),
                    if alpha_only { " (only Mach terms, mJ or aKmJ with J ≥ 1, can go with a table in α_t alone)" } else { "" }
                ));
            }
            // A directional coefficient vanishes at α_t = 0 and 180°, where the cross-flow
            // direction is undefined (physics::table): its 0° and 180° knots are held at 0.
            let directional = c.is_directional();
            for key in spec.keys() {
                if directional
                    && key
                        .knot
                        .is_some_and(|k| k.alpha_milli == 0 || k.alpha_milli == 180_000)
                {
                    self.fixed.push((key, 0.0));
                } else {
                    self.free.push(key);
                }
            }
            self.tables.push(spec);
        }
        Ok(())
    }

    /// This configuration with `[tables.<coef>]` = `file` added in place of the free power terms
    /// of `coef` that the table spans (every one but a Mach power beside a table in α_t alone):
    /// the table alternative of model selection ([`crate::fit::studies::select`]). An error
    /// names the field (`tables.Cmqs.alpha_deg[2]: …`) or says the coefficient has a table.
    pub fn with_table(&self, coef: &str, file: &TableFile) -> Result<FitConfig, String> {
        let spec = TableSpec::from_file(coef, file)?;
        let c = spec.grid.coefficient;
        if self.table(c).is_some() {
            return Err(format!(
                "tables.{coef}: the configuration already has a {c} table"
            ));
        }
        let alpha_only = spec.grid.mach.is_empty();
        let mut out = self.clone();
        out.free.retain(|k| {
            !(k.coefficient == c && k.knot.is_none() && !(alpha_only && k.mach_power > 0))
        });
        out.add_tables(&BTreeMap::from([(coef.to_string(), file.clone())]), false)?;
        Ok(out)
    }

    /// `[fixed]` of a knot (`name` as written): moved from the free terms to the held ones.
    fn hold_knot(&mut self, key: TermKey, name: &str, v: f64) -> Result<(), String> {
        if self.fixed.iter().any(|f| f.0 == key) {
            return Err(format!(
                "fixed.\"{name}\": a {} table is 0 at α_t = 0 and 180° (it acts along the cross-flow direction, undefined there) and its 0° and 180° knots are held at 0",
                key.coefficient
            ));
        }
        let Some(i) = self.free.iter().position(|f| *f == key) else {
            return Err(format!(
                "fixed.\"{name}\": not a knot of [tables.{}] (its knots: {})",
                key.coefficient,
                self.knot_list(key.coefficient)
            ));
        };
        if !v.is_finite() {
            return Err(format!("fixed.\"{name}\": must be finite"));
        }
        self.free.remove(i);
        self.fixed.push((key, v));
        Ok(())
    }

    /// A harmonic constant `c0` beside the power constant `a0` of the same coefficient and Mach
    /// power (free or held): `cos 0·α_t = α_t⁰ = 1`, the same term twice, which no fit can split.
    fn duplicate_constant(&self) -> Option<String> {
        let keys: Vec<TermKey> = self
            .free
            .iter()
            .copied()
            .chain(self.fixed.iter().map(|f| f.0))
            .collect();
        keys.iter()
            .filter(|k| k.is_harmonic() && k.alpha_power == 0)
            .find_map(|c0| {
                let a0 = TermKey::power(c0.coefficient, 0, c0.mach_power);
                keys.contains(&a0).then(|| {
                    format!(
                        "terms: '{}' and '{}' are the same term (cos 0·α_t = α_t⁰ = 1); keep one",
                        c0.key(),
                        a0.key()
                    )
                })
            })
    }

    /// The table of a coefficient, if it has one.
    pub fn table(&self, c: Coefficient) -> Option<&TableSpec> {
        self.tables.iter().find(|t| t.grid.coefficient == c)
    }

    /// The start of a knot from `values` of its table, if given.
    pub fn knot_start(&self, key: &TermKey) -> Option<f64> {
        let k = key.knot?;
        let t = self.table(key.coefficient)?;
        let i = t.grid.knot_index(k.alpha_milli, k.mach_milli)?;
        t.starts.as_ref().map(|v| v[i])
    }

    /// The knots of a coefficient's table, as keys, for messages.
    fn knot_list(&self, c: Coefficient) -> String {
        match self.table(c) {
            None => format!("{c} has no table"),
            Some(t) => t
                .keys()
                .iter()
                .map(|k| k.key())
                .collect::<Vec<_>>()
                .join(", "),
        }
    }

    /// For a knot key that is not free: which knots there are.
    fn knot_hint(&self, key: &TermKey) -> String {
        if key.knot.is_none() {
            return String::new();
        }
        format!(
            " (the knots of [tables.{}]: {})",
            key.coefficient,
            self.knot_list(key.coefficient)
        )
    }

    /// Resolve `[initial]`: state values (file units) and the twist, not beside `p_rad_s`.
    fn resolve_initial(&mut self, initial: &BTreeMap<String, f64>) -> Result<(), String> {
        for (k, v) in initial {
            if k == TWIST_KEY {
                self.twist_calibres = Some(check_twist(*v)?);
                continue;
            }
            let Some(param) = StateParam::from_name(k) else {
                return Err(format!(
                    "initial.{k}: unknown state parameter (expected one of {})",
                    STATE_NAMES.join(", ")
                ));
            };
            if !v.is_finite() {
                return Err(format!("initial.{k}: must be finite"));
            }
            self.initial.insert(param, *v);
        }
        if self.twist_calibres.is_some() && self.initial.contains_key(&StateParam::P) {
            return Err(format!(
                "initial.{TWIST_KEY}: give the twist or p_rad_s, not both"
            ));
        }
        Ok(())
    }

    /// The priors of `f` (module [`prior`]), each on a term the model fits or on a coefficient
    /// with a free term; table files are found relative to `path`'s folder.
    fn resolve_priors(&self, f: &FitConfigFile, path: &Path) -> Result<Vec<Prior>, String> {
        let mut out = vec![];
        for (k, v) in &f.priors {
            let field = format!("priors.\"{k}\"");
            let key = TermKey::parse(k)
                .filter(|key| key.form_error().is_none())
                .ok_or_else(|| {
                    format!(
                        "{field}: '{k}' is not a term key (e.g. 'Cm.a1', 'Cmqs.a2', 'Cmqs@a10')"
                    )
                })?;
            if !self.free.contains(&key) {
                let held = self.fixed.iter().any(|(f, _)| *f == key);
                return Err(format!(
                    "{field}: '{k}' is {} the model's free terms; a prior bears on a fitted term{}",
                    if held {
                        "held in [fixed], not among"
                    } else {
                        "not among"
                    },
                    self.knot_hint(&key)
                ));
            }
            out.push(prior::term_prior(k, key, v)?);
        }
        for (i, p) in f.prior.iter().enumerate() {
            out.push(prior::point_prior(i, p)?);
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        for (i, t) in f.prior_table.iter().enumerate() {
            out.extend(prior::table_priors(i, t, dir)?);
        }
        for p in &out {
            let c = p.coefficient();
            if !self.free.iter().any(|k| k.coefficient == c) {
                return Err(format!(
                    "{}: the model fits no term of {c}; a prior on it would change nothing",
                    p.source
                ));
            }
        }
        Ok(out)
    }

    /// Read and resolve a configuration file.
    pub fn load(path: &Path) -> Result<FitConfig, ConfigError> {
        let text = read_config(path)?;
        let f: FitConfigFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
        FitConfig::from_file(f, path)
    }
}

/// The text of a configuration file, read as every input file is
/// ([`crate::input::error::read_text`]: not UTF-8 → the line and byte offset; a byte-order mark
/// dropped).
pub fn read_config(path: &Path) -> Result<String, ConfigError> {
    crate::input::error::read_text(path).map_err(|e| config_error(path, e))
}

/// A TOML error of a configuration file at its line and column, in plain words (as
/// [`crate::input::InputError::toml`] gives it for the other files).
pub fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> ConfigError {
    config_error(path, crate::input::InputError::toml(path, text, e))
}

/// An input error of the configuration file as a [`ConfigError`] (its message without the path,
/// which the `ConfigError` prints).
fn config_error(path: &Path, e: crate::input::InputError) -> ConfigError {
    let full = e.to_string();
    let prefix = format!("{}: ", path.display());
    ConfigError {
        path: path.to_path_buf(),
        message: full.strip_prefix(&prefix).unwrap_or(&full).to_string(),
    }
}

/// The free terms of `[terms]`: coefficient → exponent or harmonic keys, in file order; an
/// unknown coefficient, a malformed key, a harmonic of the wrong kind or a key listed twice is
/// refused with the field it is in.
fn parse_free_terms(t: &BTreeMap<String, Vec<String>>) -> Result<Vec<TermKey>, String> {
    let mut free = vec![];
    for (coef, list) in t {
        let c = Coefficient::from_key(coef).ok_or_else(|| {
            format!(
                "terms: unknown coefficient '{coef}' (expected CA, CN, Cm, Cmqs, Clp, Cl0, Cnp)"
            )
        })?;
        for e in list {
            let (form, a, m) = parse_form_key(e).ok_or_else(|| {
                format!("terms.{coef}: '{e}' is not an exponent key (aK, mJ or aKmJ, e.g. a0, a2, m1, a2m1; or a harmonic over the whole circle, sK for CN, Cm, Cnp and cK for CA, Cmqs, Clp, Cl0, K ≤ {}, e.g. s1, s2m1, c0, c2)", crate::physics::aero::MAX_HARMONIC)
            })?;
            let k = TermKey::of_form(c, form, a, m);
            if let Some(why) = k.form_error() {
                return Err(format!("terms.{coef}: '{e}': {why}"));
            }
            if free.contains(&k) {
                return Err(format!("terms.{coef}: '{e}' listed twice"));
            }
            free.push(k);
        }
    }
    Ok(free)
}

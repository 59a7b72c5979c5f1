//! The result of a fit, as written to `<id>.fit.json` (schema: `docs/fit-result.md`).

pub mod group;
pub mod prior;
pub mod studies;
pub mod summary;

use crate::fit::config::TermKey;
use crate::physics::table::{Table, TableGrid};
use crate::physics::{AeroModel, AlphaForm, Atmosphere, BodyProperties, Coefficient, Term};
use serde::{Deserialize, Serialize};

/// How a fit ended. A fit that runs but fails is a status, not an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// The χ² change and the step fell below their thresholds.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// No step could reduce χ² (damping exhausted) before convergence.
    Stalled,
    /// Converged, but the information matrix is (near-)singular: some parameters are not determined.
    Singular,
    /// The model could not be simulated at the start or during the fit.
    SimulationFailed,
    /// Stopped early: χ² made no relative progress over several iterations while far above the
    /// noise (a wrong basin, usually a wrong start).
    NoProgress,
    /// Stopped at the wall-clock budget (`settings.time_limit_s`).
    TimeLimit,
    /// Converged, but far above the noise (χ²_ν beyond the solver's hopeless level) on a body fitted
    /// about a trim: a wrong basin or a model that lacks terms, not a result (the flag `chi2` says
    /// which is the likelier).
    Misfit,
}

impl FitStatus {
    /// Whether the estimates are usable (converged, possibly with flags).
    pub fn is_success(self) -> bool {
        matches!(self, FitStatus::Converged)
    }

    /// The status in words, as messages and reports print it.
    pub fn as_str(self) -> &'static str {
        match self {
            FitStatus::Converged => "converged",
            FitStatus::MaxIterations => "iteration limit",
            FitStatus::Stalled => "stalled",
            FitStatus::Singular => "singular",
            FitStatus::SimulationFailed => "simulation failed",
            FitStatus::NoProgress => "no progress",
            FitStatus::TimeLimit => "time limit",
            FitStatus::Misfit => "misfit",
        }
    }
}

impl std::fmt::Display for FitStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One aerodynamic term of the result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoefficientEstimate {
    /// Short name, e.g. `Cma3`.
    pub name: String,
    /// Config key, e.g. `Cm.a3`.
    pub key: String,
    /// Coefficient (`CA` … `Cnp`).
    pub coefficient: Coefficient,
    /// How the term varies with α_t: absent for a power `α_t^K`, `"cos"` / `"sin"` for a
    /// harmonic `cos Kα_t` / `sin Kα_t` (K = `alpha_power`).
    #[serde(default, skip_serializing_if = "AlphaForm::is_power")]
    pub alpha_form: AlphaForm,
    /// Exponent of α_t, or the harmonic order K.
    pub alpha_power: u32,
    /// Exponent of (M − M_ref).
    pub mach_power: u32,
    /// α_t of a table knot, deg (absent for a power term).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_deg: Option<f64>,
    /// Mach of a table knot (absent for a power term and a table in α_t alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mach: Option<f64>,
    /// Estimate (or the held value).
    pub value: f64,
    /// 1-σ, covariance scaled by the reduced χ²; `None` when fixed or at a bound.
    pub sigma: Option<f64>,
    /// 1-σ Cramér–Rao bound at the stated measurement σ's.
    pub sigma_crb: Option<f64>,
    /// 95 % interval `[lo, hi]` (Student t on the residual degrees of freedom).
    pub ci95: Option<[f64; 2]>,
    /// Held at a value, not fitted.
    pub fixed: bool,
    /// Estimate on a bound (left out of the covariance).
    pub at_bound: bool,
    /// 1-σ corrected for coloured (autocorrelated) residuals (Morelli & Klein, AIAA 95-3499;
    /// [`crate::fit::studies::whiteness`]); absent in results written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_colored: Option<f64>,
    /// 1-σ from the data alone, in a fit with priors ([`crate::fit::assess::priors`]); absent
    /// without priors or when the data alone do not determine the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_data: Option<f64>,
}

impl CoefficientEstimate {
    /// The term's key (a power term, or a table knot when `alpha_deg` is given).
    pub fn term_key(&self) -> TermKey {
        match self.alpha_deg {
            None => TermKey::of_form(
                self.coefficient,
                self.alpha_form,
                self.alpha_power,
                self.mach_power,
            ),
            Some(a) => TermKey {
                coefficient: self.coefficient,
                alpha_form: AlphaForm::Power,
                alpha_power: 0,
                mach_power: 0,
                knot: Some(crate::fit::config::Knot {
                    alpha_milli: crate::physics::table::milli(a),
                    mach_milli: self.mach.map(crate::physics::table::milli),
                }),
            },
        }
    }

    /// Whether the term is a table knot.
    pub fn is_knot(&self) -> bool {
        self.alpha_deg.is_some()
    }
}

/// One initial-state parameter of the result (at `InitialStateEstimate::t_s`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateEstimate {
    /// Name with unit, e.g. `vx_m_s`, `pitch_deg`.
    pub name: String,
    /// Value in the unit of the name.
    pub value: f64,
    /// 1-σ (scaled), same unit; `None` when held.
    pub sigma: Option<f64>,
    /// Held, not fitted.
    pub fixed: bool,
}

/// The fitted initial state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InitialStateEstimate {
    /// Epoch of the state (the first station time), s.
    pub t_s: f64,
    /// Parameters: x_m, y_m, z_m, vx_m_s, vy_m_s, vz_m_s, roll_deg, pitch_deg, yaw_deg, p_rad_s,
    /// q_rad_s, r_rad_s.
    pub values: Vec<StateEstimate>,
}

impl InitialStateEstimate {
    /// Value of a named parameter.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values.iter().find(|v| v.name == name).map(|v| v.value)
    }

    /// State vector at `t_s`.
    pub fn state_vector(&self) -> crate::physics::StateVector<f64> {
        let g = |n: &str| self.get(n).unwrap_or(0.0);
        crate::simulate::spec::InitialStateFile {
            t_s: self.t_s,
            x_m: g("x_m"),
            y_m: g("y_m"),
            z_m: g("z_m"),
            vx_m_s: g("vx_m_s"),
            vy_m_s: g("vy_m_s"),
            vz_m_s: g("vz_m_s"),
            pitch_deg: g("pitch_deg"),
            yaw_deg: g("yaw_deg"),
            roll_deg: g("roll_deg"),
            p_rad_s: g("p_rad_s"),
            q_rad_s: g("q_rad_s"),
            r_rad_s: g("r_rad_s"),
            twist_calibres: None,
        }
        .state_vector()
    }
}

/// RMS of the residuals (measured − model) per channel; `None` for a channel not measured.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ResidualRms {
    /// X, mm.
    pub x_mm: Option<f64>,
    /// Y, mm.
    pub y_mm: Option<f64>,
    /// Z, mm.
    pub z_mm: Option<f64>,
    /// Pitch, deg.
    pub pitch_deg: Option<f64>,
    /// Yaw, deg.
    pub yaw_deg: Option<f64>,
    /// Roll, deg.
    pub roll_deg: Option<f64>,
}

impl ResidualRms {
    /// From the sums of squared residuals and their counts per channel (x, y, z in mm; pitch, yaw,
    /// roll in deg; the order of [`crate::input::Channel::ALL`]).
    pub fn from_sums(sum_sq: &[f64; 6], counts: &[usize; 6]) -> Self {
        let rms = |k: usize| (counts[k] > 0).then(|| (sum_sq[k] / counts[k] as f64).sqrt());
        ResidualRms {
            x_mm: rms(0),
            y_mm: rms(1),
            z_mm: rms(2),
            pitch_deg: rms(3),
            yaw_deg: rms(4),
            roll_deg: rms(5),
        }
    }
}

/// Residuals of one station.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StationResidual {
    /// Station id.
    pub station: String,
    /// Station time, s.
    pub t_s: f64,
    /// Model downrange position, m.
    pub x_model_m: f64,
    /// Residual per channel (x, y, z in mm; pitch, yaw, roll in deg); `None` when not measured.
    pub residual: [Option<f64>; 6],
    /// Residual divided by its σ.
    pub normalized: [Option<f64>; 6],
    /// The σ used per channel (mm, deg).
    pub sigma: [f64; 6],
    /// Channels beyond the outlier threshold.
    pub flagged: Vec<String>,
    /// Channels left out of the fit (rejected outliers).
    pub rejected: Vec<String>,
    /// Model α_t at the station, deg.
    pub alpha_t_deg: f64,
    /// Model Mach number at the station.
    pub mach: f64,
}

/// The correlation matrix of the free, non-bound parameters.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Correlation {
    /// Parameter names (aero term names and state names).
    pub names: Vec<String>,
    /// Row-major matrix.
    pub matrix: Vec<Vec<f64>>,
}

/// What a [`Flag`] is about; written in result files in snake case (`high_correlation`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlagKind {
    /// Two free parameters correlated beyond the threshold.
    HighCorrelation,
    /// The normal matrix is near singular.
    NearSingular,
    /// A parameter ended at a bound.
    AtBound,
    /// A residual beyond the outlier threshold (kept in the fit).
    Outlier,
    /// A measurement left out of the fit as an outlier.
    Rejected,
    /// The fit did not converge.
    NotConverged,
    /// An initial-state parameter was held.
    HeldState,
    /// The reduced χ² is far from 1.
    Chi2,
    /// The residuals are not white (correlated along the stations): σ's are optimistic.
    ColoredResiduals,
    /// A multiple fit whose members disagree with the shared model in a trend with Mach: the model
    /// needs Mach terms, or the group a narrower Mach bin ([`crate::fit::group::mach_trend`]).
    MachTrend,
    /// Table knots the data do not reach, held at their starts ([`crate::fit::build::tables`]).
    NotIdentified,
    /// The body flies about a trim far from nose-first: the start was made about it
    /// ([`crate::fit::start::trim`]), and the default terms are the full-circle set.
    Trimmed,
    /// Priors that the data contradict ([`crate::fit::assess::priors`]).
    PriorConflict,
    /// A kind this version does not know (read from a newer file).
    #[serde(other)]
    Other,
}

impl FlagKind {
    /// The kind as written in result files.
    pub fn as_str(self) -> &'static str {
        match self {
            FlagKind::HighCorrelation => "high_correlation",
            FlagKind::NearSingular => "near_singular",
            FlagKind::AtBound => "at_bound",
            FlagKind::Outlier => "outlier",
            FlagKind::Rejected => "rejected",
            FlagKind::NotConverged => "not_converged",
            FlagKind::HeldState => "held_state",
            FlagKind::Chi2 => "chi2",
            FlagKind::ColoredResiduals => "colored_residuals",
            FlagKind::MachTrend => "mach_trend",
            FlagKind::NotIdentified => "not_identified",
            FlagKind::Trimmed => "trimmed",
            FlagKind::PriorConflict => "prior_conflict",
            FlagKind::Other => "other",
        }
    }
}

impl std::fmt::Display for FlagKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A diagnostic finding about the fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Flag {
    /// What the flag is about.
    pub kind: FlagKind,
    /// What was found and what to do.
    pub message: String,
}

/// A start candidate tried by the automatic start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartCandidate {
    /// What the candidate was, e.g. the pitch frequency it assumed.
    pub label: String,
    /// Pitch wavelength of the candidate, m.
    pub wavelength_m: f64,
    /// χ² after the staged (linear-terms) fit from this candidate.
    pub chi2_stage1: Option<f64>,
    /// Solver iterations of that staged fit (absent for a candidate screened out, and in files
    /// of older versions): the cost of the candidates that lose, which the fit's `iterations`
    /// and `history` (the winner's path) leave out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
}

/// How the fit was started.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StartInfo {
    /// The method, in words.
    pub method: String,
    /// Candidates tried.
    pub candidates: Vec<StartCandidate>,
    /// Index of the winning candidate.
    pub winner: usize,
    /// Where the spin came from when the fit estimated it (roll not measured, no `p_rad_s`
    /// given): the yaw motion's arms or the rifling twist. Absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spin: Option<SpinStart>,
}

/// How a spin the shot does not measure was estimated for the start (issue 39); the fit then
/// frees it (the initial state's `p_rad_s` carries the fitted value and its σ).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpinStart {
    /// Its source.
    pub source: SpinSource,
    /// Start spin at the first station, rad/s.
    pub p_rad_s: f64,
    /// 1-σ of the start spin, rad/s, from the scatter of the arms about linear theory's
    /// constant-coefficient motion: a lower bound (on the bundled EX-SHL-01 the start is 2 % off,
    /// 13 of these σ; the fitted spin's σ is the initial state's). Absent for a twist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_rad_s: Option<f64>,
    /// The rifling twist, calibres per turn (a twist start only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twist_calibres: Option<f64>,
}

/// Source of an estimated spin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpinSource {
    /// The tricyclic arms of the yaw motion: `p = P I_yy V/I_xx`, `P = φ'_F + φ'_S`.
    Motion,
    /// The rifling twist: `p = 2πV₀/(nD)`.
    Twist,
}

impl SpinStart {
    /// The sentence of the start: "spin from the tricyclic arms: p = … rad/s".
    pub fn text(&self) -> String {
        match (self.source, self.sigma_rad_s, self.twist_calibres) {
            (SpinSource::Twist, _, Some(n)) => format!(
                "spin from the rifling twist ({n} calibres per turn): p = 2πV₀/(nD) = {:.1} rad/s, fitted",
                self.p_rad_s
            ),
            (_, Some(s), _) => format!(
                "spin from the tricyclic arms: p = {:.1} rad/s (±{s:.1} from the arms' scatter, a lower bound: linear theory holds the speed and coefficients constant), fitted",
                self.p_rad_s
            ),
            _ => format!("spin from the tricyclic arms: p = {:.1} rad/s, fitted", self.p_rad_s),
        }
    }
}

/// One solver iteration, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Iteration number.
    pub iteration: usize,
    /// χ² after the iteration.
    pub chi2: f64,
    /// LM damping λ.
    pub lambda: f64,
}

/// A derived quantity with its delta-method 1-σ (from the scaled covariance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValueSigma {
    /// Value.
    pub value: f64,
    /// 1-σ; `None` when the covariance does not cover the terms it depends on.
    pub sigma: Option<f64>,
}

/// Linear-theory stability of the fitted shot at its mean Mach number (McCoy, *Modern Exterior
/// Ballistics*, ch. 10; formulas in `physics::linear_theory`). Frequencies and dampings are those
/// of the cross-flow angle `ξ_b` (McCoy's sign: both arms turn with the spin). For a non-spinning
/// body only the planar fields are set.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stability {
    /// Mean Mach number over the stations (the condition of every value below).
    pub mach: f64,
    /// Mean speed, m/s.
    pub speed_m_s: f64,
    /// Mean spin rate, rad/s.
    pub spin_rad_s: f64,
    /// Whether the spin splits the arms (tricyclic motion; see `fit::start::GYROSCOPIC_PHASE_MIN_RAD`).
    pub spinning: bool,
    /// Gyroscopic stability factor `S_g = P²/(4M)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyroscopic_sg: Option<ValueSigma>,
    /// Dynamic stability factor `S_d = 2T/H`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_sd: Option<ValueSigma>,
    /// Fast (nutation) arm turning rate, rad/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fast_frequency_rad_m: Option<ValueSigma>,
    /// Slow (precession) arm turning rate, rad/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slow_frequency_rad_m: Option<ValueSigma>,
    /// Fast arm damping exponent, 1/m (< 0 damped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fast_damping_per_m: Option<ValueSigma>,
    /// Slow arm damping exponent, 1/m (< 0 damped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slow_damping_per_m: Option<ValueSigma>,
    /// Fast arm damping exponent per calibre of travel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fast_damping_per_calibre: Option<ValueSigma>,
    /// Slow arm damping exponent per calibre of travel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slow_damping_per_calibre: Option<ValueSigma>,
    /// Whether `1/S_g < S_d(2 − S_d)` holds at the estimates (spinning bodies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub condition_met: Option<bool>,
    /// Planar pitch-oscillation damping exponent `−H/2`, 1/m (non-spinning bodies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planar_damping_per_m: Option<ValueSigma>,
    /// Planar damping exponent per calibre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planar_damping_per_calibre: Option<ValueSigma>,
    /// Planar pitch frequency `√(−M)`, rad/m (statically stable non-spinning bodies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planar_frequency_rad_m: Option<ValueSigma>,
    /// The block in words.
    pub message: String,
}

/// The result of fitting one shot (or a group of shots, see `fit::group`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitResult {
    /// Tool name and version.
    pub tool: String,
    /// Shot id.
    pub shot: String,
    /// Shot file as given.
    pub shot_file: String,
    /// Facility name.
    pub facility: String,
    /// How the fit ended.
    pub status: FitStatus,
    /// Status in words.
    pub message: String,
    /// Solver iterations (all stages).
    pub iterations: usize,
    /// Reference Mach number of the `(M − M_ref)` terms.
    pub mach_ref: f64,
    /// χ² = Σ ((measured − model)/σ)².
    pub chi2: f64,
    /// Number of residuals.
    pub n_residuals: usize,
    /// Number of free parameters.
    pub n_free: usize,
    /// Degrees of freedom N − n.
    pub dof: usize,
    /// χ² / dof.
    pub reduced_chi2: f64,
    /// Aerodynamic terms (power terms, then table knots).
    pub coefficients: Vec<CoefficientEstimate>,
    /// The grids of the coefficient tables whose knots are among `coefficients`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tables: Vec<TableGrid>,
    /// Initial state with σ's.
    pub initial_state: InitialStateEstimate,
    /// Residual RMS per channel.
    pub residual_rms: ResidualRms,
    /// Correlation matrix of the free parameters.
    pub correlation: Correlation,
    /// Diagnostics.
    pub flags: Vec<Flag>,
    /// Mach range over the stations `[min, max]`.
    pub mach_range: [f64; 2],
    /// Reynolds number (diameter) range `[min, max]`.
    pub reynolds_range: [f64; 2],
    /// Model α_t range over the stations, deg.
    pub alpha_t_range_deg: [f64; 2],
    /// Per-station residuals.
    pub stations: Vec<StationResidual>,
    /// Rejected outliers as `station:channel`.
    pub rejected: Vec<String>,
    /// The start.
    pub start: StartInfo,
    /// Solver history.
    pub history: Vec<IterationRecord>,
    /// Body properties used.
    pub body: BodyProperties,
    /// Atmosphere used.
    pub atmosphere: Atmosphere,
    /// Gravity used, m/s².
    pub gravity_m_s2: f64,
    /// Wall time of the fit, s.
    pub elapsed_s: f64,
    /// Linear-theory stability at the mean Mach number (absent in files of older versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability: Option<Stability>,
    /// Residual whiteness test per channel ([`crate::fit::studies::whiteness`]); optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub whiteness: Option<studies::Whiteness>,
    /// Model-structure selection that chose this fit's terms ([`crate::fit::studies::select`]); optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection: Option<studies::Selection>,
    /// Monte Carlo (parametric bootstrap) σ's ([`crate::fit::studies::monte_carlo`]); optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monte_carlo: Option<studies::MonteCarlo>,
    /// The trims of the fitted C_m(α_t) in (0°, 180°) at the mean Mach number
    /// ([`crate::fit::assess::trim`]); absent for a body whose only trim is α_t = 0.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trim: Vec<Trim>,
    /// The priors and what the fit made of them ([`crate::fit::assess::priors`]); absent without
    /// priors.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub priors: Vec<prior::PriorEstimate>,
    /// The prior–data conflict test; absent without priors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_test: Option<prior::PriorTest>,
}

/// A trim of the fitted model: a zero of `C_m(α_t)` at the shot's mean Mach number, with its
/// slope, the damping there and the reduced frequency of the small oscillation about it; σ's by
/// the delta method from the fit's scaled covariance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trim {
    /// Mach number of the evaluation (the stations' mean).
    pub mach: f64,
    /// Trim angle α_eq, deg.
    pub alpha_eq_deg: f64,
    /// Its 1σ, deg.
    pub sigma_deg: Option<f64>,
    /// `C_mα = dC_m/dα_t` at the trim, per rad (< 0: statically stable about it).
    pub cm_alpha: f64,
    /// Its 1σ, per rad.
    pub cm_alpha_sigma: Option<f64>,
    /// Pitch-damping sum `C_mqs` at the trim.
    pub cmqs: f64,
    /// Its 1σ.
    pub cmqs_sigma: Option<f64>,
    /// Reduced frequency `k = ωD/(2V)` of the small oscillation about the trim,
    /// `ω² = −q∞ S D C_mα / I_yy`; `None` about an unstable trim (no oscillation).
    pub reduced_frequency: Option<f64>,
    /// Whether the trim is statically stable (`C_mα < 0`).
    pub stable: bool,
    /// Whether the trim lies outside the α_t range the fitted motion covers at the stations.
    pub extrapolated: bool,
}

impl FitResult {
    /// The fitted aerodynamic model.
    pub fn aero_model(&self) -> AeroModel {
        AeroModel {
            mach_ref: self.mach_ref,
            terms: self
                .coefficients
                .iter()
                .filter(|c| !c.is_knot())
                .map(|c| Term {
                    coefficient: c.coefficient,
                    alpha_form: c.alpha_form,
                    alpha_power: c.alpha_power,
                    mach_power: c.mach_power,
                    value: c.value,
                })
                .collect(),
            tables: self
                .tables
                .iter()
                .map(|g| {
                    let values = (0..g.n_knots())
                        .map(|k| {
                            let key = TermKey::knot_of(g, k);
                            self.coefficients
                                .iter()
                                .find(|c| c.term_key() == key)
                                .map_or(0.0, |c| c.value)
                        })
                        .collect();
                    Table::new(std::sync::Arc::new(g.clone()), values)
                })
                .collect(),
            mach_limits: None,
        }
    }

    /// The flight context (air, body, gravity) of the fit.
    pub fn flight_context(&self) -> crate::physics::FlightContext {
        crate::physics::FlightContext::new(&self.body, &self.atmosphere, self.gravity_m_s2)
    }

    /// Whether the model is one over the whole circle — harmonic terms, or a trim of `C_m` away
    /// from 0° — rather than a series about α_t = 0: the analyses about α_t = 0 (the energy
    /// method's ξ, its predicted envelope) do not apply to it.
    pub fn is_whole_circle(&self) -> bool {
        self.coefficients.iter().any(|c| !c.alpha_form.is_power()) || !self.trim.is_empty()
    }

    /// The estimate of a term by config key (`Cm.a1`).
    pub fn term(&self, key: &str) -> Option<&CoefficientEstimate> {
        self.coefficients.iter().find(|c| c.key == key)
    }
}

impl FitResult {
    /// One line per start candidate, for summaries.
    pub fn candidates_summary(&self) -> Vec<String> {
        self.start
            .candidates
            .iter()
            .enumerate()
            .map(|(i, c)| {
                format!(
                    "{} start {}: {}, χ² after staged fit {}",
                    if i == self.start.winner { "*" } else { " " },
                    i + 1,
                    c.label,
                    c.chi2_stage1
                        .map(|v| format!("{v:.1}"))
                        .unwrap_or_else(|| "not run".into())
                )
            })
            .collect()
    }
}

//! Test planning: which shots to fire. Before any shot, predict every term's σ from the
//! Cramér–Rao bound at the stated measurement σ's, `Cov = (JᵀWJ)⁻¹`, with the model's exact
//! sensitivities `J` along the simulated (noise-free) planned flight (Bard, *Nonlinear Parameter
//! Estimation*, 1974, §7-5; for ballistic ranges: Chapman & Kirk, *AIAA J.* 8(4), 1970 — the same
//! information matrix the fit inverts, [`crate::fit::core::uncertainty`]).
//!
//! A plan file names a facility, a body, the expected coefficients and the terms to be fitted,
//! and the planned shots; for each shot and for the multiple fit of all of them (shared terms, own
//! initial states: [`crate::fit::group`]) every term gets a predicted σ, and a term is flagged as
//! not identified when its predicted σ exceeds |expected value| or the information matrix is
//! near-singular (condition > [`CONDITION_LIMIT`]). Sweeps give the predicted σ of each damping
//! and nonlinear term vs the initial amplitude and vs the number of shots.
//!
//! Sits after `fit` (it builds fit problems) and before `analysis`/`report` in the pipeline.

pub mod file;

pub use file::load_plan;

use crate::analysis::coefficients::{FittedCoefficients, TermValue};
use crate::analysis::stability::answer::{answer_all, question, UP_TO_MAX_DEG};
use crate::analysis::stability::result::{FitKind, StabilitySource};
use crate::analysis::stability::{
    LimitCycleAnswer, QuestionSettings, StabilityBody, StabilityModel,
};
use crate::fit::build::{ProblemSpec, Stage};
use crate::fit::config::{FitConfig, TermKey};
use crate::fit::core::problem::FitProblem;
use crate::fit::core::problem::ParamKind;
use crate::fit::core::uncertainty::{covariance, Covariance};
use crate::input::{Facility, Observation, Shot};
use crate::physics::frames::euler_from_quat;
use crate::physics::{AeroModel, Atmosphere, BodyProperties, FlightContext};
use crate::simulate::spec::InitialStateFile;
use crate::simulate::synth::{simulate_shot, SimulationSpec};
use crate::simulate::{propagate, IntegratorSettings};
pub use file::{PlanFile, PlannedShot};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// The plan flags a near-singular direction at the fit's threshold
/// ([`crate::fit::assess::report_singular`]).
pub use crate::fit::core::uncertainty::CONDITION_LIMIT;

/// Why a plan cannot be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// Bad plan file (names the file and field).
    #[error("{0}")]
    Input(#[from] crate::input::InputError),
    /// A planned shot could not be simulated.
    #[error("{file}: shot[{index}]: {message}")]
    Shot {
        /// Plan file.
        file: String,
        /// 1-based shot entry.
        index: usize,
        /// What went wrong.
        message: String,
    },
}

/// A predicted term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictedTerm {
    /// Term key.
    pub key: String,
    /// Expected value.
    pub value: f64,
    /// Predicted 1-σ (Cramér–Rao at the stated σ's); `None` when undetermined. With priors, the
    /// σ of the planned shots and the priors together.
    pub sigma_predicted: Option<f64>,
    /// With priors: the predicted σ of the planned shots alone (what the shots add to the prior
    /// database is the step from the prior's σ to `sigma_predicted`); absent without priors or
    /// when the shots alone do not determine the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_shots_alone: Option<f64>,
    /// Whether the term is expected to be identified.
    pub identified: bool,
}

/// The prediction for one planned shot or one combination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// `shot N` (1-based entry, copy) or `combined`.
    pub label: String,
    /// Mach number at the first station, α_t range over the stations (deg).
    pub mach: f64,
    /// α_t over the stations, deg `[min, max]`.
    pub alpha_t_range_deg: [f64; 2],
    /// Condition number of the scaled information matrix.
    pub condition: f64,
    /// Per term.
    pub terms: Vec<PredictedTerm>,
    /// Findings in words.
    pub flags: Vec<String>,
    /// The limit-cycle question as these shots would answer it if the coefficients came out at
    /// their expected values with the predicted covariance ([`crate::analysis::stability::answer`]):
    /// asked up to 90°, `decided_up_to_deg` is the amplitude up to which the data will decide it.
    /// Only for a model with a free `Cmqs` term.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_cycles: Option<LimitCycleAnswer>,
    /// The statically stable trims of the expected `C_m` away from 0° inside the planned α_t
    /// range, with the σ these shots would give them (empty for a body about 0°).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trims: Vec<PlannedTrim>,
}

/// A trim as the planned shots would determine it: the expected `α_eq`, `C_mα` and `C_mqs` there,
/// with their predicted σ by the delta method over the predicted covariance, the trim's movement
/// with the terms included ([`crate::analysis::coefficients::FittedCoefficients::trim_quantities`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedTrim {
    /// Mach number (the middle of the planned shots' launch Mach numbers).
    pub mach: f64,
    /// The trim, deg.
    pub alpha_eq_deg: f64,
    /// Its predicted σ, deg.
    pub sigma_deg: Option<f64>,
    /// `C_mα` at the trim, 1/rad.
    pub cm_alpha: f64,
    /// Its predicted σ.
    pub cm_alpha_sigma: Option<f64>,
    /// `C_mqs` at the trim.
    pub cmqs: f64,
    /// Its predicted σ.
    pub cmqs_sigma: Option<f64>,
}

/// One planned flight, simulated.
#[derive(Debug, Clone)]
pub struct PlannedFlight {
    /// A shot holding the noise-free values at the stated σ's.
    pub shot: Shot,
    /// The true initial state at the first station (12 parameters, SI).
    pub state: [f64; 12],
    /// α_t range, deg.
    pub alpha_t_range_deg: [f64; 2],
    /// Mach at the first station.
    pub mach: f64,
    /// Its spin is estimated by the fit (from the twist, roll not measured): the plan frees it.
    pub spin_fitted: bool,
}

/// The resolved plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Plan file path (for messages).
    pub path: std::path::PathBuf,
    /// Facility.
    pub facility: Facility,
    /// Body.
    pub body: BodyProperties,
    /// Air.
    pub atmosphere: Atmosphere,
    /// Expected coefficients.
    pub aero: AeroModel,
    /// Terms fitted, held terms.
    pub config: FitConfig,
    /// A spec template (model, air, aero, σ) the flights are simulated from.
    pub template: SimulationSpec,
    /// Planned shots.
    pub shots: Vec<PlannedShot>,
    /// Initial amplitudes of the sweep, deg.
    pub sweep_alpha0_deg: Vec<f64>,
    /// Largest number of shots of the shots sweep.
    pub max_shots: usize,
}

/// Simulate a planned shot: the initial state `initial` if given, else upstream of the first
/// station at `x = first − 1 m` at the planned Mach, horizontal, nose up by `alpha0_deg` and
/// yawed by half of it (a non-planar start, so both planes are excited), no body rates except the
/// spin `p_rad_s`.
pub fn flight(plan: &Plan, s: &PlannedShot, label: &str) -> Result<PlannedFlight, String> {
    let ctx = FlightContext::new(&plan.body, &plan.atmosphere, plan.facility.gravity_m_s2);
    let first_x = plan.facility.stations.first().map(|s| s.x_m).unwrap_or(1.0);
    let initial = match &s.initial {
        Some(i) => *i,
        None => InitialStateFile {
            t_s: 0.0,
            x_m: first_x - 1.0,
            y_m: 0.0,
            z_m: 0.0,
            vx_m_s: s.mach * ctx.speed_of_sound_m_s,
            vy_m_s: 0.0,
            vz_m_s: 0.0,
            pitch_deg: s.alpha0_deg,
            yaw_deg: 0.5 * s.alpha0_deg,
            roll_deg: 0.0,
            p_rad_s: s.p_rad_s,
            q_rad_s: 0.0,
            r_rad_s: 0.0,
            twist_calibres: None,
        },
    };
    let mut spec = plan.template.clone();
    spec.id = label.to_string();
    spec.initial = initial;
    let twist = s.twist_calibres.or(initial.twist_calibres);
    spec.initial.twist_calibres = twist;
    spec.resolve_twist().map_err(|e| e.to_string())?;
    let syn = simulate_shot(&spec, &plan.facility).map_err(|e| e.to_string())?;
    let sig = syn.sigma;
    let observations: Vec<Observation> = syn
        .truth
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let mut values = [None; 6];
            let mut sigma = [0.0; 6];
            for c in crate::input::Channel::ALL {
                if c == crate::input::Channel::Roll && !spec.measure_roll {
                    sigma[c.index()] = sig.angle_rad;
                    continue;
                }
                let v = row.get(c);
                values[c.index()] = Some(if c.is_angle() { v.to_radians() } else { v });
                sigma[c.index()] = if c.is_angle() {
                    sig.angle_rad
                } else {
                    sig.position_m
                };
            }
            Observation {
                station: row.station.clone(),
                t_s: row.t_s,
                values,
                sigma,
                line: i + 2,
                alternate_branch: false,
            }
        })
        .collect();
    let t1 = observations[0].t_s;
    let y = propagate(
        &ctx,
        &plan.aero,
        initial.t_s,
        initial.state_vector(),
        &[t1],
        IntegratorSettings::default(),
    )
    .map_err(|e| e.to_string())?
    .states[0];
    let (roll, pitch, yaw) = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
    let state = [
        y[0], y[1], y[2], y[3], y[4], y[5], roll, pitch, yaw, y[10], y[11], y[12],
    ];
    let al: Vec<f64> = syn.truth.iter().map(|r| r.alpha_t_deg).collect();
    Ok(PlannedFlight {
        shot: Shot {
            id: label.to_string(),
            path: plan.path.clone(),
            table_path: plan.path.clone(),
            facility: plan.facility.clone(),
            body: plan.body,
            atmosphere: plan.atmosphere,
            observations,
            warnings: vec![],
        },
        state,
        alpha_t_range_deg: [
            al.iter().copied().fold(f64::INFINITY, f64::min),
            al.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ],
        mach: syn.truth.first().map(|r| r.mach).unwrap_or(f64::NAN),
        spin_fitted: twist.is_some(),
    })
}

/// Predict the σ of every fitted term for the fit of `flights` together (one flight: a single
/// fit), at the true values.
pub fn predict(plan: &Plan, flights: &[&PlannedFlight], label: &str) -> Prediction {
    let shots: Vec<&Shot> = flights.iter().map(|f| &f.shot).collect();
    let ctxs: Vec<FlightContext> = shots.iter().map(|s| s.flight_context()).collect();
    let free = plan.config.free.clone();
    let truth = |k: &TermKey| crate::fit::build::tables::value_of(&plan.aero, k);
    let states: Vec<[f64; 12]> = flights.iter().map(|f| f.state).collect();
    let rejected = vec![BTreeSet::new(); flights.len()];
    // A spin from the twist is fitted (fit::single), so the plan frees it too.
    let config = match flights.iter().any(|f| f.spin_fitted) {
        true => plan.config.with_spin_fitted(),
        false => plan.config.clone(),
    };
    let lay = ProblemSpec {
        shots: &shots,
        ctxs: &ctxs,
        config: &config,
        mach_ref: plan.aero.mach_ref,
    }
    .build(&Stage {
        free_terms: &free,
        zero_terms: &[],
        aero_start: &truth,
        states: &states,
        rejected: &rejected,
    });
    let problem = lay.problem.exact();
    let mut flags = vec![];
    let mut terms: Vec<PredictedTerm> = free
        .iter()
        .map(|k| PredictedTerm {
            key: k.key(),
            value: truth(k),
            sigma_predicted: None,
            sigma_shots_alone: None,
            identified: false,
        })
        .collect();
    let mut condition = f64::INFINITY;
    let mut aero_cov: Option<(Vec<TermKey>, DMatrix<f64>)> = None;
    match problem.linearise(&lay.p0) {
        Err(e) => flags.push(format!("the planned flight could not be linearised: {e}")),
        Ok(lin) => {
            let n = problem.n_params();
            let (h, _) = lin.normal_equations(n);
            let cov = covariance(&h, &(0..n).collect::<Vec<_>>(), 1.0);
            let alone = (lin.n_prior > 0)
                .then(|| {
                    let h = lin.data_only().normal_equations(n).0;
                    covariance(&h, &(0..n).collect::<Vec<_>>(), 1.0)
                })
                .filter(|c| !c.near_singular());
            condition = cov.condition;
            aero_cov = Some(aero_block(&problem, &cov));
            let singular = cov.near_singular();
            if singular {
                flags.push(format!(
                    "near-singular information matrix (condition {:.2e}): weakest direction {}",
                    cov.condition,
                    cov.weakest_direction(|i| problem.params[i].name.clone())
                ));
            }
            assess_terms(
                &problem,
                &cov,
                alone.as_ref(),
                singular,
                &mut terms,
                &mut flags,
            );
        }
    }
    let (lo, hi) = flights
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, f| {
            (
                a.0.min(f.alpha_t_range_deg[0]),
                a.1.max(f.alpha_t_range_deg[1]),
            )
        });
    let mach = flights.first().map(|f| f.mach).unwrap_or(f64::NAN);
    let with_cmqs = aero_cov.as_ref().is_some_and(|(keys, _)| {
        keys.iter()
            .any(|k| k.coefficient == crate::physics::Coefficient::Cmqs)
    });
    let src =
        aero_cov.map(|(keys, cov)| planned_source(plan, flights, &keys, &cov, [lo, hi], label));
    let limit_cycles = src
        .as_ref()
        .filter(|_| with_cmqs)
        .and_then(|s| planned_answer(s, mach));
    let trims = src.as_ref().map_or_else(Vec::new, planned_trims);
    Prediction {
        label: label.to_string(),
        mach,
        alpha_t_range_deg: [lo, hi],
        condition,
        terms,
        flags,
        limit_cycles,
        trims,
    }
}

/// The covariance of the aerodynamic terms alone, with their keys in parameter order.
fn aero_block(problem: &FitProblem, cov: &Covariance) -> (Vec<TermKey>, DMatrix<f64>) {
    let aero: Vec<(usize, TermKey)> = problem
        .params
        .iter()
        .enumerate()
        .filter_map(|(i, p)| match p.kind {
            ParamKind::Aero(k) => Some((i, k)),
            _ => None,
        })
        .collect();
    (
        aero.iter().map(|a| a.1).collect(),
        DMatrix::from_fn(aero.len(), aero.len(), |r, c| {
            cov.crb[(aero[r].0, aero[c].0)]
        }),
    )
}

/// Each free term's predicted σ (and the shots' alone, with priors) and whether the plan
/// identifies it: σ > 0, at most the expected |value|, and not a weak direction of a
/// near-singular information matrix; a term that is not identified is flagged.
fn assess_terms(
    problem: &FitProblem,
    cov: &Covariance,
    alone: Option<&Covariance>,
    singular: bool,
    terms: &mut [PredictedTerm],
    flags: &mut Vec<String>,
) {
    for (i, p) in problem.params.iter().enumerate() {
        if let ParamKind::Aero(k) = p.kind {
            let t = terms.iter_mut().find(|t| t.key == k.key()).expect("term");
            let s = cov.crb[(i, i)].max(0.0).sqrt();
            let weak = cov
                .weakest
                .iter()
                .take(3)
                .any(|w| w.0 == i && w.1.abs() > 0.2);
            t.sigma_predicted = (s > 0.0).then_some(s);
            t.sigma_shots_alone = alone.map(|c| c.crb[(i, i)].max(0.0).sqrt());
            t.identified = s > 0.0 && s <= t.value.abs() && !(singular && weak);
            if !t.identified {
                flags.push(format!(
                    "{}: predicted σ {:.3e} vs expected |value| {:.3e}: not identified by this plan",
                    t.key,
                    s,
                    t.value.abs()
                ));
            }
        }
    }
}

/// The stable trims of the expected model inside the planned α_t range, at the middle of the
/// planned Mach numbers, with their predicted σ's.
fn planned_trims(src: &StabilitySource) -> Vec<PlannedTrim> {
    let fc = &src.model.coefficients;
    let mach = src.mid_mach();
    let [lo, hi] = src.alpha_t_range_deg;
    fc.stable_trims_rad(mach)
        .into_iter()
        .filter(|t| (lo..=hi).contains(&t.to_degrees()))
        .map(|t| {
            let q = fc.trim_quantities(t, mach);
            PlannedTrim {
                mach,
                alpha_eq_deg: q.alpha_eq.value.to_degrees(),
                sigma_deg: q.alpha_eq.sigma.map(f64::to_degrees),
                cm_alpha: q.cm_alpha.value,
                cm_alpha_sigma: q.cm_alpha.sigma,
                cmqs: q.cmqs.value,
                cmqs_sigma: q.cmqs.sigma,
            }
        })
        .collect()
}

/// The stability source of the planned shots: the expected terms `keys` with their predicted
/// covariance `cov` (and the held terms at their values), about the trim the planned α_t holds.
fn planned_source(
    plan: &Plan,
    flights: &[&PlannedFlight],
    keys: &[TermKey],
    cov: &DMatrix<f64>,
    alpha_t_range_deg: [f64; 2],
    label: &str,
) -> StabilitySource {
    let truth = |k: &TermKey| crate::fit::build::tables::value_of(&plan.aero, k);
    let n_free = keys.len();
    let mut terms: Vec<TermValue> = keys
        .iter()
        .enumerate()
        .map(|(i, k)| TermValue {
            key: *k,
            value: truth(k),
            sigma: Some(cov[(i, i)].max(0.0).sqrt()).filter(|s| *s > 0.0 && s.is_finite()),
        })
        .collect();
    terms.extend(plan.config.fixed.iter().map(|(k, v)| TermValue {
        key: *k,
        value: *v,
        sigma: None,
    }));
    let n = terms.len();
    let covariance = DMatrix::from_fn(n, n, |r, c| {
        if r < n_free && c < n_free && cov[(r, c)].is_finite() {
            cov[(r, c)]
        } else {
            0.0
        }
    });
    let ctx = FlightContext::new(&plan.body, &plan.atmosphere, plan.facility.gravity_m_s2);
    let machs = flights.iter().map(|f| f.mach);
    StabilitySource {
        name: label.to_string(),
        kind: if flights.len() > 1 {
            FitKind::Group
        } else {
            FitKind::Shot
        },
        model: StabilityModel {
            coefficients: FittedCoefficients {
                mach_ref: plan.aero.mach_ref,
                terms,
                covariance,
                tables: plan.config.tables.iter().map(|t| t.grid.clone()).collect(),
            },
            body: StabilityBody {
                mass_kg: plan.body.mass_kg,
                diameter_m: plan.body.diameter_m,
                iyy_kg_m2: plan.body.iyy_kg_m2,
            },
            density_kg_m3: ctx.density_kg_m3,
            about_rad: None,
        },
        mach_range: [
            machs.clone().fold(f64::INFINITY, f64::min),
            machs.fold(f64::NEG_INFINITY, f64::max),
        ],
        alpha_t_range_deg,
        notes: vec![],
        uncertainty: None,
        about: None,
    }
    .about_the_data()
}

/// The limit-cycle answer the planned shots would give at `mach` ([`planned_source`]), the
/// question asked up to 90° (its `decided_up_to_deg` is the answer the plan wants); only for a
/// model with a free `Cmqs` term (the caller's test).
fn planned_answer(src: &StabilitySource, mach: f64) -> Option<LimitCycleAnswer> {
    if !mach.is_finite() {
        return None;
    }
    // The whole range: the plan asks how far up the planned shots will decide the question.
    let q = question(
        src,
        &QuestionSettings {
            up_to_deg: Some(UP_TO_MAX_DEG),
            ..QuestionSettings::default()
        },
    );
    let cycles = src.model.limit_cycles(mach);
    answer_all(src, &q, &[(mach, cycles)]).pop()
}

/// A point of a sweep: the abscissa and the predicted σ of each swept term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Initial amplitude (deg) or number of shots.
    pub x: f64,
    /// `(key, σ)` per swept term.
    pub sigma: Vec<(String, Option<f64>)>,
}

/// The plan's outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanResult {
    /// Tool and version.
    pub tool: String,
    /// Facility name.
    pub facility: String,
    /// Per planned shot (each copy of `count` once: copies are identical).
    pub shots: Vec<Prediction>,
    /// The multiple fit of all planned shots (every copy).
    pub combined: Prediction,
    /// Terms swept: damping (`Cmqs`, `Clp`) and nonlinear (α_t power ≥ 2) terms.
    pub swept_terms: Vec<String>,
    /// Predicted σ vs the initial amplitude (first planned shot's Mach and spin).
    pub sweep_alpha0: Vec<SweepPoint>,
    /// Predicted σ vs the number of shots (planned shots taken in order, cycling).
    pub sweep_shots: Vec<SweepPoint>,
}

/// Whether a term is swept: damping or nonlinear.
pub fn is_swept(k: &TermKey) -> bool {
    use crate::physics::Coefficient;
    matches!(k.coefficient, Coefficient::Cmqs | Coefficient::Clp) || k.alpha_power >= 2
}

/// Evaluate a plan: each shot, the combination, the two sweeps. `progress` is called per
/// prediction made.
pub fn evaluate(plan: &Plan, progress: &dyn Fn(&str)) -> Result<PlanResult, PlanError> {
    let file = plan.path.display().to_string();
    let mut flights = vec![];
    let mut shots = vec![];
    for (i, s) in plan.shots.iter().enumerate() {
        let label = format!("shot {}", i + 1);
        let f = flight(plan, s, &label).map_err(|message| PlanError::Shot {
            file: file.clone(),
            index: i + 1,
            message,
        })?;
        progress(&label);
        shots.push(predict(plan, &[&f], &label));
        flights.push((f, s.count));
    }
    let all: Vec<&PlannedFlight> = flights
        .iter()
        .flat_map(|(f, c)| std::iter::repeat_n(f, *c))
        .collect();
    progress("combined");
    let combined = predict(plan, &all, "combined");
    let swept: Vec<TermKey> = plan.config.free.iter().copied().filter(is_swept).collect();
    let pick = |p: &Prediction| -> Vec<(String, Option<f64>)> {
        swept
            .iter()
            .map(|k| {
                let key = k.key();
                let s = p
                    .terms
                    .iter()
                    .find(|t| t.key == key)
                    .and_then(|t| t.sigma_predicted);
                (key, s)
            })
            .collect()
    };
    let mut sweep_alpha0 = vec![];
    if let Some(first) = plan.shots.first() {
        // A shot given by its full initial state sweeps at that state's Mach and spin.
        let twist_calibres = first
            .twist_calibres
            .or(first.initial.and_then(|i| i.twist_calibres));
        let (mach, p_rad_s) = match &first.initial {
            Some(i) => {
                let ctx =
                    FlightContext::new(&plan.body, &plan.atmosphere, plan.facility.gravity_m_s2);
                let v = (i.vx_m_s.powi(2) + i.vy_m_s.powi(2) + i.vz_m_s.powi(2)).sqrt();
                (v / ctx.speed_of_sound_m_s, i.p_rad_s)
            }
            None => (first.mach, first.p_rad_s),
        };
        for &a in &plan.sweep_alpha0_deg {
            let s = PlannedShot {
                mach,
                p_rad_s,
                alpha0_deg: a,
                initial: None,
                twist_calibres,
                count: 1,
            };
            let label = format!("alpha0 {a} deg");
            progress(&label);
            if let Ok(f) = flight(plan, &s, &label) {
                sweep_alpha0.push(SweepPoint {
                    x: a,
                    sigma: pick(&predict(plan, &[&f], &label)),
                });
            }
        }
    }
    let mut sweep_shots = vec![];
    if !all.is_empty() {
        for k in 1..=plan.max_shots {
            let set: Vec<&PlannedFlight> = (0..k).map(|i| all[i % all.len()]).collect();
            progress(&format!("{k} shots"));
            sweep_shots.push(SweepPoint {
                x: k as f64,
                sigma: pick(&predict(plan, &set, &format!("{k} shots"))),
            });
        }
    }
    Ok(PlanResult {
        tool: format!("rangefit {}", env!("CARGO_PKG_VERSION")),
        facility: plan.facility.name.clone(),
        shots,
        combined,
        swept_terms: swept.iter().map(|k| k.key()).collect(),
        sweep_alpha0,
        sweep_shots,
    })
}

/// `plan.csv`: one row per prediction and term.
pub fn plan_csv(r: &PlanResult) -> String {
    let mut s = String::from(
        "prediction,mach,alpha_t_min_deg,alpha_t_max_deg,term,value,sigma_predicted,identified\n",
    );
    for p in r.shots.iter().chain(std::iter::once(&r.combined)) {
        for t in &p.terms {
            s.push_str(&format!(
                "{},{:.4},{:.3},{:.3},{},{},{},{}\n",
                p.label,
                p.mach,
                p.alpha_t_range_deg[0],
                p.alpha_t_range_deg[1],
                t.key,
                t.value,
                t.sigma_predicted
                    .map(|v| format!("{v:.6e}"))
                    .unwrap_or_default(),
                t.identified
            ));
        }
    }
    s
}

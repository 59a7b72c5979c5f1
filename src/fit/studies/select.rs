//! Model-structure selection: which candidate terms do the data support?
//!
//! Forward stepwise regression with backward checks (Klein & Morelli, *Aircraft System
//! Identification*, AIAA 2006, §5.4.2): starting from the configuration's `[terms]`, each step
//! fits every model with one more candidate term (warm-started from the current model's solution,
//! the new term at 0) and takes the one with the lowest criterion if it beats the current model;
//! then every candidate already in the model is tried out again, and one whose removal lowers the
//! criterion is dropped. Each distinct model is fitted once.
//!
//! Criteria (m weighted residuals, n free parameters, χ² at the stated σ's):
//! - **BIC** (default): `χ² + n ln m` — −2 ln L + n ln m for Gaussian errors of known σ
//!   (Schwarz, *Ann. Statist.* 6(2), 1978);
//! - **PSE**, Morelli's predicted squared error: `χ²/m + 2 s²_max n/m`, with `s²_max` the
//!   reduced χ² of the largest model (every candidate in) as the error variance
//!   (Morelli, "Global nonlinear parametric modeling with application to F-16 aerodynamics",
//!   AIAA 98-4155, 1998, eq. 10; Klein & Morelli 2006, eq. 5.87).
//!
//! **Hierarchy** (default on, `hierarchical = false` turns it off): a power of α_t or of
//! (M − M_ref) enters only after the lower powers of the same coefficient that are offered
//! (in `[terms]` or among the candidates) are in the model, and such a lower power is not removed
//! while a higher one depends on it — the hierarchy principle of polynomial model building
//! (Peixoto, "Hierarchical variable selection in polynomial regression models", *Am. Stat.*
//! 41(4), 1987). Without it the data often cannot tell `Cmqs.a2` from `Cmqs.a4` over a shot's α_t
//! range (on REF-CAP-01 their χ² differ by 0.3), and the pick between them is a coin toss.
//!
//! Beside each model the partial F statistic of the term that last entered (or left):
//! `F = (χ²_smaller − χ²_larger) / (χ²_larger/(m − n_larger))` (Klein & Morelli 2006, eq. 5.79;
//! Draper & Smith, *Applied Regression Analysis*, 3rd ed., §15.2); F > 4 is the usual
//! F-to-enter.
//!
//! The chosen model is then fitted from the automatic start like any other fit; its result carries
//! the `selection` block.

use crate::fit::build::at_solution::{rejected_cells, state_of};
use crate::fit::build::{tables, ProblemSpec, Stage};
use crate::fit::config::{
    read_config, toml_error, ConfigError, FitConfig, FitConfigFile, TableSpec, TermKey,
};
use crate::fit::core::solver::{solve, LmOutcome, SolveOptions};
pub use crate::fit::result::studies::Criterion;
use crate::fit::result::studies::{ModelRecord, Selection, Step};
use crate::fit::result::FitResult;
use crate::fit::single::{fit_shot, FitError};
use crate::input::Shot;
use crate::physics::aero::parse_form_key;
use crate::physics::table::TableFile;
use crate::physics::{Coefficient, FlightContext};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Partial-F threshold quoted as "F-to-enter" (F(1, ∞) at about 95 %: 3.84, rounded up as in
/// Klein & Morelli 2006, §5.4.2).
pub const F_TO_ENTER: f64 = 4.0;

/// The `[select]` table of a fit configuration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelectFile {
    /// Candidate terms per coefficient, e.g. `{ Cm = ["a3", "a5"], CA = ["a4"] }`.
    #[serde(default)]
    pub candidates: BTreeMap<String, Vec<String>>,
    /// `bic` (default) or `pse`.
    #[serde(default)]
    pub criterion: Option<Criterion>,
    /// Enforce the hierarchy of powers (default true).
    #[serde(default)]
    pub hierarchical: Option<bool>,
    /// Tables offered in place of a coefficient's polynomial terms (`[select.tables.Cmqs]`,
    /// written as `[tables]`).
    #[serde(default)]
    pub tables: BTreeMap<String, TableFile>,
}

/// Resolved selection settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SelectSettings {
    /// Candidate terms, in the order listed.
    pub candidates: Vec<TermKey>,
    /// The criterion.
    pub criterion: Criterion,
    /// Enforce the hierarchy of powers.
    pub hierarchical: bool,
    /// Tables offered in place of a coefficient's polynomial terms (coefficient key, table), in
    /// coefficient order.
    pub tables: Vec<(String, TableFile)>,
}

impl SelectSettings {
    /// Candidates with the given criterion, hierarchical.
    pub fn new(candidates: Vec<TermKey>, criterion: Criterion) -> Self {
        SelectSettings {
            candidates,
            criterion,
            hierarchical: true,
            tables: vec![],
        }
    }
}

/// Whether `lower` is a lower power that `k` needs under the hierarchy: same coefficient, and
/// either the same Mach power with a lower α_t power or the same α_t power with a lower Mach power.
fn requires(k: &TermKey, lower: &TermKey) -> bool {
    k.coefficient == lower.coefficient
        && k.alpha_form == lower.alpha_form
        && ((k.mach_power == lower.mach_power && lower.alpha_power < k.alpha_power)
            || (k.alpha_power == lower.alpha_power && lower.mach_power < k.mach_power))
}

/// Resolve a `[select]` table; `path` names the file in errors.
pub fn settings_from_file(
    f: &SelectFile,
    path: &Path,
    config: Option<&FitConfig>,
) -> Result<SelectSettings, ConfigError> {
    let err = |m: String| ConfigError {
        path: path.to_path_buf(),
        message: m,
    };
    let mut candidates = vec![];
    for (coef, list) in &f.candidates {
        let c = Coefficient::from_key(coef).ok_or_else(|| {
            err(format!(
                "select.candidates: unknown coefficient '{coef}' (expected CA, CN, Cm, Cmqs, Clp, Cl0, Cnp)"
            ))
        })?;
        for e in list {
            let (form, a, m) = parse_form_key(e).ok_or_else(|| {
                err(format!(
                    "select.candidates.{coef}: '{e}' is not an exponent key (aK, mJ or aKmJ; or a harmonic over the whole circle, sK for CN, Cm, Cnp and cK for CA, Cmqs, Clp, Cl0, e.g. s3, c2)"
                ))
            })?;
            let k = TermKey::of_form(c, form, a, m);
            if let Some(why) = k.form_error() {
                return Err(err(format!("select.candidates.{coef}: '{e}': {why}")));
            }
            if config.is_some_and(|c| c.free.contains(&k) || c.fixed.iter().any(|f| f.0 == k)) {
                return Err(err(format!(
                    "select.candidates.{coef}: '{e}' is already in [terms] or [fixed]; candidates are terms that may be added"
                )));
            }
            if candidates.contains(&k) {
                return Err(err(format!("select.candidates.{coef}: '{e}' listed twice")));
            }
            candidates.push(k);
        }
    }
    for (coef, t) in &f.tables {
        match config {
            Some(c) => c.with_table(coef, t).map(|_| ()),
            None => TableSpec::from_file(coef, t).map(|_| ()),
        }
        .map_err(|e| err(format!("select.{e}")))?;
    }
    if candidates.is_empty() && f.tables.is_empty() {
        return Err(err(
            "select: no candidate term and no table (select.candidates, select.tables)".into(),
        ));
    }
    Ok(SelectSettings {
        candidates,
        criterion: f.criterion.unwrap_or(Criterion::Bic),
        hierarchical: f.hierarchical.unwrap_or(true),
        tables: f.tables.clone().into_iter().collect(),
    })
}

/// Read a fit configuration that may hold a `[select]` table (the rest is read as by
/// [`FitConfig::load`]).
pub fn load_config(path: &Path) -> Result<(FitConfig, Option<SelectSettings>), ConfigError> {
    let err = |m: String| ConfigError {
        path: path.to_path_buf(),
        message: m,
    };
    let text = read_config(path)?;
    let mut value: toml::Table = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
    let select = value.remove("select");
    if select.is_none() {
        // Without `[select]` the file is parsed as `FitConfig::load` does, so that an error has
        // its line and column (the table's conversion below has no positions).
        let file: FitConfigFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
        return Ok((FitConfig::from_file(file, path)?, None));
    }
    let file: FitConfigFile =
        toml::Value::Table(value)
            .try_into()
            .map_err(|e: toml::de::Error| {
                err(crate::input::error::plain_words(e.to_string().trim_end()))
            })?;
    let config = FitConfig::from_file(file, path)?;
    let select = match select {
        None => None,
        Some(v) => {
            let f: SelectFile = v.try_into().map_err(|e: toml::de::Error| {
                err(format!(
                    "select: {}",
                    crate::input::error::plain_words(e.to_string().trim_end())
                ))
            })?;
            Some(settings_from_file(&f, path, Some(&config))?)
        }
    };
    Ok((config, select))
}

/// A fitted model: its terms' values and state, for warm starts.
#[derive(Debug, Clone)]
struct Fitted {
    values: BTreeMap<TermKey, f64>,
    states: Vec<[f64; 12]>,
    chi2: f64,
    n_free: usize,
    m: usize,
    converged: bool,
}

struct Stepper<'a> {
    shots: Vec<&'a Shot>,
    config: FitConfig,
    ctxs: Vec<FlightContext>,
    mach_ref: f64,
    rejected: Vec<BTreeSet<(usize, crate::input::Channel)>>,
    order: Vec<TermKey>,
    cache: BTreeMap<BTreeSet<TermKey>, Fitted>,
}

impl Stepper<'_> {
    /// Fit the model `terms` warm-started from `from` (terms missing there start at 0).
    fn fit(&mut self, terms: &BTreeSet<TermKey>, from: &Fitted) -> Fitted {
        if let Some(f) = self.cache.get(terms) {
            return f.clone();
        }
        let list: Vec<TermKey> = self
            .order
            .iter()
            .copied()
            .filter(|k| terms.contains(k))
            .collect();
        let lay = ProblemSpec {
            shots: &self.shots,
            ctxs: &self.ctxs,
            config: &self.config,
            mach_ref: self.mach_ref,
        }
        .build(&Stage {
            free_terms: &list,
            zero_terms: &[],
            aero_start: &|k| from.values.get(k).copied().unwrap_or(0.0),
            states: &from.states,
            rejected: &self.rejected,
        });
        let run = solve(
            &lay.problem,
            lay.p0.clone(),
            &SolveOptions::new(
                self.config.settings.max_iterations,
                self.config.settings.chi2_tolerance,
            ),
        );
        let chi2 = run.lin.as_ref().map(|l| l.chi2()).unwrap_or(f64::INFINITY);
        let fitted = Fitted {
            values: list
                .iter()
                .enumerate()
                .map(|(i, k)| (*k, run.p[i]))
                .collect(),
            states: (0..self.shots.len())
                .map(|b| lay.problem.state_params(b, &run.p))
                .collect(),
            chi2,
            n_free: lay.problem.n_params(),
            m: lay.problem.n_residuals(),
            converged: matches!(run.outcome, LmOutcome::Converged) && chi2.is_finite(),
        };
        self.cache.insert(terms.clone(), fitted.clone());
        fitted
    }
}

fn keys(order: &[TermKey], terms: &BTreeSet<TermKey>) -> Vec<String> {
    order
        .iter()
        .filter(|k| terms.contains(k))
        .map(|k| k.key())
        .collect()
}

fn partial_f(small: &Fitted, large: &Fitted) -> Option<f64> {
    let dn = large.n_free.checked_sub(small.n_free)?;
    let dof = large.m.checked_sub(large.n_free)?;
    (dn > 0 && dof > 0 && large.chi2 > 0.0)
        .then(|| (small.chi2 - large.chi2) / dn as f64 / (large.chi2 / dof as f64))
}

/// Run the stepwise search from `start` (the fitted base model). Returns the chosen terms (in
/// `order`) and every model evaluated.
fn stepwise(
    st: &mut Stepper,
    config: &FitConfig,
    settings: &SelectSettings,
    start: Fitted,
) -> (Vec<TermKey>, Vec<ModelRecord>, Scorer) {
    let order = st.order.clone();
    let base: BTreeSet<TermKey> = config.free.iter().copied().collect();
    let mut current = st.fit(&base, &start);
    // PSE needs the error variance of the largest model.
    let all: BTreeSet<TermKey> = order.iter().copied().collect();
    let largest = st.fit(&all, &current);
    let scorer = Scorer {
        criterion: settings.criterion,
        s2_max: largest.chi2 / (largest.m.saturating_sub(largest.n_free)).max(1) as f64,
    };
    let crit = |f: &Fitted| scorer.score(f);
    let mut models = vec![];
    let record =
        |terms: &BTreeSet<TermKey>, f: &Fitted, fstat: Option<f64>, step: Step| ModelRecord {
            terms: keys(&order, terms),
            chi2: f.chi2.is_finite().then_some(f.chi2),
            n_free: f.n_free,
            criterion_value: Some(crit(f)).filter(|v| v.is_finite()),
            f: fstat,
            step,
            converged: f.converged,
        };
    models.push(record(&base, &current, None, Step::Start));
    models.push(record(
        &all,
        &largest,
        partial_f(&current, &largest),
        Step::Largest,
    ));
    let mut model = base.clone();
    let mut seen: BTreeSet<BTreeSet<TermKey>> = [base.clone(), all.clone()].into();
    // Each step adds a term, or removes one that entered earlier; a model is never revisited, so
    // the loop ends (at most 2^candidates models).
    loop {
        let mut best: Option<(BTreeSet<TermKey>, Fitted)> = None;
        for c in &settings.candidates {
            if model.contains(c) {
                continue;
            }
            if settings.hierarchical && order.iter().any(|j| requires(c, j) && !model.contains(j)) {
                continue;
            }
            let mut t = model.clone();
            t.insert(*c);
            let f = st.fit(&t, &current);
            if seen.insert(t.clone()) {
                models.push(record(&t, &f, partial_f(&current, &f), Step::Add(c.key())));
            }
            if best.as_ref().map(|b| crit(&f) < crit(&b.1)).unwrap_or(true) {
                best = Some((t, f));
            }
        }
        let Some((t, f)) = best else { break };
        if crit(&f) >= crit(&current) {
            break;
        }
        model = t;
        current = f;
        // Backward checks: drop an earlier candidate whose removal lowers the criterion.
        loop {
            let mut drop: Option<(BTreeSet<TermKey>, Fitted)> = None;
            for c in &settings.candidates {
                if !model.contains(c) {
                    continue;
                }
                if settings.hierarchical && model.iter().any(|k| requires(k, c)) {
                    continue;
                }
                let mut t = model.clone();
                t.remove(c);
                let f = st.fit(&t, &current);
                if seen.insert(t.clone()) {
                    models.push(record(
                        &t,
                        &f,
                        partial_f(&f, &current),
                        Step::Remove(c.key()),
                    ));
                }
                if crit(&f) < crit(&current)
                    && drop.as_ref().map(|d| crit(&f) < crit(&d.1)).unwrap_or(true)
                {
                    drop = Some((t, f));
                }
            }
            match drop {
                Some((t, f)) => {
                    model = t;
                    current = f;
                }
                None => break,
            }
        }
    }
    (
        order
            .iter()
            .copied()
            .filter(|k| model.contains(k))
            .collect(),
        models,
        scorer,
    )
}

/// The selection criterion of a fitted model (module page; ∞ when it did not converge).
#[derive(Debug, Clone, Copy)]
struct Scorer {
    criterion: Criterion,
    /// PSE's error variance: the reduced χ² of the largest polynomial model.
    s2_max: f64,
}

impl Scorer {
    fn score(&self, f: &Fitted) -> f64 {
        if !f.converged {
            return f64::INFINITY;
        }
        let (m, n) = (f.m as f64, f.n_free as f64);
        match self.criterion {
            Criterion::Bic => f.chi2 + n * m.ln(),
            Criterion::Pse => f.chi2 / m + 2.0 * self.s2_max * n / m,
        }
    }
}

/// The offered tables against the model the stepwise search chose (module page): each replaces
/// the chosen polynomial terms of its coefficient that it spans; its knots start on their curve
/// (its `values` when given), those no station's (α_t, Mach) in `flows` reaches are held there
/// ([`tables::unreached_knots`]); the table is kept when its criterion is lower. Returns the
/// configuration of the winner (the chosen terms free, the table's knots among them when it won;
/// the unreached knots left to the final fit to hold and flag) and its free terms.
fn offer_tables(
    st: &mut Stepper,
    settings: &SelectSettings,
    scorer: Scorer,
    chosen: Vec<TermKey>,
    flows: &[(f64, f64)],
    models: &mut Vec<ModelRecord>,
) -> (FitConfig, Vec<TermKey>) {
    let mut best_cfg = st.config.clone();
    best_cfg.free = chosen.clone();
    let chosen_set: BTreeSet<TermKey> = chosen.iter().copied().collect();
    let Some(poly) = st.cache.get(&chosen_set).cloned() else {
        return (best_cfg, chosen);
    };
    let (mut best, mut best_terms) = (poly.clone(), chosen.clone());
    for (coef, file) in &settings.tables {
        let Ok(with) = best_cfg_of(st, &chosen).with_table(coef, file) else {
            continue;
        };
        let removed: Vec<(TermKey, f64)> = chosen
            .iter()
            .filter(|k| !with.free.contains(k))
            .map(|k| (*k, poly.values.get(k).copied().unwrap_or(0.0)))
            .collect();
        let start = |k: &TermKey| {
            with.knot_start(k)
                .unwrap_or_else(|| polynomial_at_knot(&removed, k, st.mach_ref))
        };
        let unreached = tables::unreached_knots(&with, flows);
        let held = tables::hold(&with, &unreached, start);
        let mut from = poly.clone();
        for k in &held.free {
            if k.knot.is_some() {
                from.values.insert(*k, start(k));
            }
            if !st.order.contains(k) {
                st.order.push(*k);
            }
        }
        let terms: BTreeSet<TermKey> = held.free.iter().copied().collect();
        let saved = std::mem::replace(&mut st.config, held.clone());
        let f = st.fit(&terms, &from);
        st.config = saved;
        models.push(ModelRecord {
            terms: keys(&st.order, &terms),
            chi2: f.chi2.is_finite().then_some(f.chi2),
            n_free: f.n_free,
            criterion_value: Some(scorer.score(&f)).filter(|v| v.is_finite()),
            f: partial_f(&poly, &f),
            step: Step::Table(coef.clone()),
            converged: f.converged,
        });
        if scorer.score(&f) < scorer.score(&best) {
            best = f;
            best_terms = with.free.clone();
            best_cfg = with;
        }
    }
    (best_cfg, best_terms)
}

/// The stepper's configuration with `chosen` free.
fn best_cfg_of(st: &Stepper, chosen: &[TermKey]) -> FitConfig {
    let mut c = st.config.clone();
    c.free = chosen.to_vec();
    c
}

/// The value of the polynomial terms `terms` (key, value) at knot `k`'s α_t and Mach (the reference
/// Mach for a table in α_t alone).
fn polynomial_at_knot(terms: &[(TermKey, f64)], k: &TermKey, mach_ref: f64) -> f64 {
    let Some(n) = k.knot else { return 0.0 };
    let a = n.alpha_deg().to_radians();
    let dm = n.mach_milli.map_or(0.0, |m| m as f64 / 1000.0 - mach_ref);
    terms
        .iter()
        .map(|(t, v)| v * t.alpha_factor(a) * dm.powi(t.mach_power as i32))
        .sum()
}

/// The search order: the configuration's free terms, then the candidates not among them.
fn search_order(config: &FitConfig, settings: &SelectSettings) -> Vec<TermKey> {
    let mut order = config.free.clone();
    for c in &settings.candidates {
        if !order.contains(c) {
            order.push(*c);
        }
    }
    order
}

fn selection_block(
    settings: &SelectSettings,
    chosen: &[TermKey],
    models: Vec<ModelRecord>,
) -> Selection {
    Selection {
        criterion: settings.criterion,
        hierarchical: settings.hierarchical,
        chosen: chosen.iter().map(|k| k.key()).collect(),
        candidates: settings.candidates.iter().map(|k| k.key()).collect(),
        models,
    }
}

/// Select the model structure of `shot` from `config`'s `[terms]` plus `settings.candidates`,
/// then fit the chosen model from the automatic start. The result carries the `selection` block.
pub fn select_and_fit(
    shot: &Shot,
    config: &FitConfig,
    settings: &SelectSettings,
) -> Result<FitResult, FitError> {
    let base_fit = fit_shot(shot, config)?;
    let ctx = shot.flight_context();
    let mut cfg = config.clone();
    cfg.mach_ref = Some(base_fit.mach_ref);
    let mut st = Stepper {
        shots: vec![shot],
        config: cfg.clone(),
        ctxs: vec![ctx],
        mach_ref: base_fit.mach_ref,
        rejected: vec![rejected_cells(&base_fit)],
        order: search_order(config, settings),
        cache: BTreeMap::new(),
    };
    let start = fitted_of(&base_fit.coefficients, vec![state_of(&base_fit)]);
    let (chosen, mut models, scorer) = stepwise(&mut st, config, settings, start);
    let flows = tables::member_flows(std::slice::from_ref(&base_fit));
    let (final_cfg, chosen) = offer_tables(&mut st, settings, scorer, chosen, &flows, &mut models);
    let mut fit = fit_shot(shot, &final_cfg)?;
    fit.selection = Some(selection_block(settings, &chosen, models));
    if !base_fit.status.is_success() {
        // Every step is warm-started from the starting model's solution: from a wrong basin the
        // steps compare misfits, and a spurious term can lower one of them.
        fit.flags.push(crate::fit::result::Flag {
            kind: crate::fit::result::FlagKind::NotConverged,
            message: format!(
                "model selection started from [terms] whose fit did not converge ({}, χ²_ν {:.4e}): the steps compare fits away from the minimum, so the chosen terms may hold spurious ones; put in [terms] what the motion needs (for a body about a trim: CN.s1, Cm.s1, Cm.s2) and select again",
                base_fit.status, base_fit.reduced_chi2
            ),
        });
    }
    Ok(fit)
}

fn fitted_of(
    coefficients: &[crate::fit::result::CoefficientEstimate],
    states: Vec<[f64; 12]>,
) -> Fitted {
    Fitted {
        values: coefficients
            .iter()
            .filter(|c| !c.fixed)
            .filter_map(|c| Some((TermKey::parse(&c.key)?, c.value)))
            .collect(),
        states,
        chi2: 0.0,
        n_free: 0,
        m: 0,
        converged: true,
    }
}

/// Model selection for a multiple fit (a campaign group): the same search over the joint problem
/// of `shots` (shared terms, own states), then the chosen model fitted with
/// [`fit_group`](crate::fit::group::fit_group). The `selection` block is put on every member's result.
pub fn select_group(
    name: &str,
    shots: &[&Shot],
    config: &FitConfig,
    singles: &[Option<FitResult>],
    settings: &SelectSettings,
) -> Result<crate::fit::result::group::GroupFitResult, FitError> {
    let base = crate::fit::group::fit_group(name, shots, config, singles)?;
    let mut cfg = config.clone();
    cfg.mach_ref = Some(base.mach_ref);
    let mut st = Stepper {
        shots: shots.to_vec(),
        config: cfg.clone(),
        ctxs: shots.iter().map(|s| s.flight_context()).collect(),
        mach_ref: base.mach_ref,
        rejected: vec![BTreeSet::new(); shots.len()],
        order: search_order(config, settings),
        cache: BTreeMap::new(),
    };
    let start = fitted_of(
        &base.coefficients,
        base.members.iter().map(state_of).collect(),
    );
    let (chosen, mut models, scorer) = stepwise(&mut st, config, settings, start);
    let flows = tables::member_flows(&base.members);
    let (final_cfg, chosen) = offer_tables(&mut st, settings, scorer, chosen, &flows, &mut models);
    // The members' single fits start a group fit of their own model; a table they lack is
    // started from fits with it.
    let fresh = vec![None; shots.len()];
    let singles = if final_cfg.tables.len() > config.tables.len() {
        &fresh[..]
    } else {
        singles
    };
    let mut group = crate::fit::group::fit_group(name, shots, &final_cfg, singles)?;
    let sel = selection_block(settings, &chosen, models);
    for m in &mut group.members {
        m.selection = Some(sel.clone());
    }
    Ok(group)
}

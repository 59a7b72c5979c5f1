//! Coefficient tables in the staged fit (`[tables]` of the fit configuration,
//! [`crate::physics::table`]): the stand-in term of a table in the linear stage, the knots' starts
//! after it, and the knots no station reaches, held at their starts.
//!
//! - **Stage 1** fits the linear terms. A tabled coefficient has no free power term there, so its
//!   linear term (`CA.a0`, `CN.a1`, `Cm.a1`, `Cmqs.a0`, and for a spinning start `Cnp.a1`,
//!   `Clp.a0`) stands in for the table, which is held at 0.
//! - **The knots then start** at the stand-in's curve: flat at its value for a constant
//!   (`CA`, `Cmqs`, `Clp`), `c_1 · α_k` for a slope (`CN`, `Cm`, `Cnp`) — or at the table's
//!   `values` when the configuration gives them.
//! - **A knot the data do not reach** is held at its start and flagged `not_identified`: one whose
//!   hat (linear-interpolation) weight stays below [`KNOT_REACH_WEIGHT`] at every station's α_t and
//!   Mach of the stage-1 trajectory.

use crate::fit::config::{FitConfig, TermKey};
use crate::fit::result::{FitResult, Flag, FlagKind};
use crate::physics::{AeroModel, Coefficient};

/// A knot is reached when at some station the model sees at least this share of a change of the
/// knot's value (its hat weight: 1 at the knot, 0 at the neighbours). Below a quarter the data see
/// the knot only through its neighbour's interval: its σ would be several times the neighbour's
/// and its value set by the few stations at the interval's far end (singular in the limit of
/// none), which the fit should not pretend to identify. A knot in Mach a single shot does not
/// span (a Mach 2 knot of a Mach 2.95–3.05 shot: weight ≤ 0.05) is held for the same reason.
pub const KNOT_REACH_WEIGHT: f64 = 0.25;

/// The stand-in power term of a tabled coefficient in stage 1, if it has one.
pub fn stand_in(c: Coefficient, gyroscopic: bool) -> Option<TermKey> {
    let power = match c {
        Coefficient::CA | Coefficient::Cmqs => 0,
        Coefficient::CN | Coefficient::Cm => 1,
        Coefficient::Cnp if gyroscopic => 1,
        Coefficient::Clp if gyroscopic => 0,
        _ => return None,
    };
    Some(TermKey::power(c, power, 0))
}

/// The stand-ins of every table of `config` (stage 1's extra free terms).
pub fn stand_ins(config: &FitConfig, gyroscopic: bool) -> Vec<TermKey> {
    config
        .tables
        .iter()
        .filter_map(|t| stand_in(t.grid.coefficient, gyroscopic))
        .collect()
}

/// The start of a knot after stage 1 (module page): the configured value, else the stand-in's
/// curve in `stage1` at the knot (0 without a stand-in).
pub fn knot_start(config: &FitConfig, key: &TermKey, stage1: &AeroModel, gyroscopic: bool) -> f64 {
    if let Some(v) = config.knot_start(key) {
        return v;
    }
    let (Some(k), Some(s)) = (key.knot, stand_in(key.coefficient, gyroscopic)) else {
        return 0.0;
    };
    let c1 = stage1.term_value(s.coefficient, s.alpha_power, 0);
    c1 * k.alpha_deg().to_radians().powi(s.alpha_power as i32)
}

/// The value of a term in a model: a power term's, or a knot's value in its table (0 when absent).
pub fn value_of(model: &AeroModel, k: &TermKey) -> f64 {
    match k.knot {
        None => model.form_term_value(k.coefficient, k.alpha_form, k.alpha_power, k.mach_power),
        Some(n) => model
            .table(k.coefficient)
            .and_then(|t| {
                let i = t.grid.knot_index(n.alpha_milli, n.mach_milli)?;
                Some(t.values[i])
            })
            .unwrap_or(0.0),
    }
}

/// The free knots of `config` that no station reaches ([`KNOT_REACH_WEIGHT`]), given each station's
/// (α_t deg, Mach) along the trajectory (of every shot of a multiple fit).
pub fn unreached_knots(config: &FitConfig, flows: &[(f64, f64)]) -> Vec<TermKey> {
    let mut out = vec![];
    for t in &config.tables {
        let mut reach = vec![0.0f64; t.grid.n_knots()];
        for (a, m) in flows {
            for (r, w) in reach.iter_mut().zip(t.grid.hat_weights(*a, *m)) {
                *r = r.max(w);
            }
        }
        for (k, key) in t.keys().into_iter().enumerate() {
            if reach[k] < KNOT_REACH_WEIGHT && config.free.contains(&key) {
                out.push(key);
            }
        }
    }
    out
}

/// Every station's (α_t deg, Mach) of a group's members' single fits.
pub fn member_flows(fits: &[FitResult]) -> Vec<(f64, f64)> {
    fits.iter()
        .flat_map(|f| f.stations.iter().map(|s| (s.alpha_t_deg, s.mach)))
        .collect()
}

/// A held knot's value in a group: its configured start, else the mean of the members' values.
pub fn members_mean(config: &FitConfig, key: &TermKey, fits: &[FitResult]) -> f64 {
    if let Some(v) = config.knot_start(key) {
        return v;
    }
    let k = key.key();
    let v: Vec<f64> = fits
        .iter()
        .filter_map(|f| f.term(&k))
        .map(|c| c.value)
        .collect();
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// A group's configuration with the knots no member's stations reach held at the members' mean,
/// those knots, and the stations' (α_t deg, Mach).
pub fn hold_unreached_in_group(
    config: &FitConfig,
    members: &[FitResult],
) -> (FitConfig, Vec<TermKey>, Vec<(f64, f64)>) {
    let flows = member_flows(members);
    let unreached = unreached_knots(config, &flows);
    let held = hold(config, &unreached, |k| members_mean(config, k, members));
    (held, unreached, flows)
}

/// `config` with `held` knots moved from the free terms to the held ones at `start`.
pub fn hold(config: &FitConfig, held: &[TermKey], start: impl Fn(&TermKey) -> f64) -> FitConfig {
    let mut c = config.clone();
    c.free.retain(|k| !held.contains(k));
    c.fixed.extend(held.iter().map(|k| (*k, start(k))));
    c.bounds.retain(|b| !held.contains(&b.0));
    c
}

/// The `not_identified` flag of the held knots (none when `held` is empty), with the range the
/// stations covered and the remedy.
pub fn not_identified_flag(held: &[TermKey], flows: &[(f64, f64)]) -> Option<Flag> {
    if held.is_empty() {
        return None;
    }
    let range = |f: fn(&(f64, f64)) -> f64| {
        flows
            .iter()
            .map(f)
            .fold([f64::INFINITY, f64::NEG_INFINITY], |r, v| {
                [r[0].min(v), r[1].max(v)]
            })
    };
    let (a, m) = (range(|x| x.0), range(|x| x.1));
    let keys: Vec<String> = held.iter().map(|k| k.key()).collect();
    Some(Flag {
        kind: FlagKind::NotIdentified,
        message: format!(
            "table knots {} not reached by the data (stations at α_t {:.1}–{:.1}°, Mach {:.2}–{:.2}): held at their starts; fire shots reaching them, fit them in a multiple fit with shots that do, or remove them from the table",
            keys.join(", "),
            a[0],
            a[1],
            m[0],
            m[1]
        ),
    })
}

//! The files of a campaign run, all written atomically ([`crate::output::write_atomic`]):
//!
//! | file | what |
//! |---|---|
//! | `summary.csv`, `summary.json` | a row per shot: status, Mach, Reynolds and α_t ranges, every term with σ, reduced χ², residual RMS, the groups it is in |
//! | `groups.csv`, `groups.json` | a row per group (same columns; `groups.json` holds the full group results) |
//! | `<group>.group.json` | one group's result, file name from [`group_slug`] (serde of [`crate::fit::GroupFitResult`]) |
//! | `<id>.fit.json`, `<id>.residuals.csv` | one shot's fit (serde of [`crate::fit::FitResult`]) and residuals |
//! | `database.csv` | the aerodynamic database ([`super::database`]) |
//! | `database-tables.csv` | the fits' coefficient tables on their own grids, when there are any ([`super::database::tables_csv`]) |
//! | `database-trims.csv` | each fit's stable trims away from 0° inside its data, with C_mα and C_mqs there, when there are any ([`super::database::trims_csv`]) |
//! | `timing.json` | wall times (the only file that depends on the machine and `--jobs`) |
//!
//! The summaries hold no wall times, so they are byte-identical whatever the number of jobs.

use super::database::{csv_field, sources, tables_csv, trims_csv, AeroDatabase};
use super::run::{CampaignRun, GroupOrigin, Outcome};
use crate::fit::result::summary::residual_csv;
use crate::fit::result::{CoefficientEstimate, ResidualRms};
use crate::output::write_atomic;
use crate::report::file_stem;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A file that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// The error.
    pub source: std::io::Error,
}

/// One term of a summary row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TermSummary {
    /// Config key, e.g. `Cmqs.a2`.
    pub key: String,
    /// Estimate (or held value).
    pub value: f64,
    /// 1σ (`None` when held or at a bound).
    pub sigma: Option<f64>,
    /// A group's: the shot-to-shot scatter of the term ([`crate::fit::result::group::Repeatability`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repeatability: Option<TermScatter>,
}

/// A group term's shot-to-shot scatter, as the group rows carry it (columns `<key>_re`,
/// `<key>_tau`, `<key>_sigma_total`, `<key>_sigma_prediction` of `groups.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TermScatter {
    /// Random-effects value.
    pub value: f64,
    /// Between-shot σ τ.
    pub tau: f64,
    /// Total σ of the value.
    pub sigma_total: f64,
    /// σ of a new shot's value.
    pub sigma_prediction: f64,
}

/// A row of `summary.csv` / `summary.json` (a shot) or of `groups.csv` (a group).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Shot id (the file stem when the shot did not load) or group name.
    pub name: String,
    /// Shot file relative to the campaign folder; for a group, its member ids joined by `;`.
    pub file: String,
    /// `converged`, `not_converged`, `invalid_input`, `fit_error` or `skipped`.
    pub outcome: Outcome,
    /// The fit's status (`converged`, `max_iterations`, `stalled`, `singular`…), when fitted.
    pub fit_status: Option<crate::fit::FitStatus>,
    /// The error, or the fit's message.
    pub message: String,
    /// Groups the shot is a member of (empty for a group row).
    pub groups: Vec<String>,
    /// Mach range over the stations.
    pub mach_range: Option<[f64; 2]>,
    /// Mean Mach over the stations.
    pub mach_mean: Option<f64>,
    /// Reynolds number (diameter) range.
    pub reynolds_range: Option<[f64; 2]>,
    /// Model α_t range at the stations, deg.
    pub alpha_t_range_deg: Option<[f64; 2]>,
    /// Reference Mach of the terms.
    pub mach_ref: Option<f64>,
    /// Reduced χ².
    pub reduced_chi2: Option<f64>,
    /// Solver iterations.
    pub iterations: Option<usize>,
    /// Residual RMS per channel (a group: over all its members' residuals).
    pub residual_rms: Option<ResidualRms>,
    /// The terms.
    pub terms: Vec<TermSummary>,
}

fn terms_of(c: &[CoefficientEstimate]) -> Vec<TermSummary> {
    c.iter()
        .map(|c| TermSummary {
            key: c.key.clone(),
            value: c.value,
            sigma: c.sigma,
            repeatability: None,
        })
        .collect()
}

/// A group's terms with their shot-to-shot scatter.
fn group_terms_of(g: &crate::fit::GroupFitResult) -> Vec<TermSummary> {
    let mut terms = terms_of(&g.coefficients);
    if let Some(rep) = &g.repeatability {
        for t in &mut terms {
            t.repeatability = rep.term(&t.key).map(|e| TermScatter {
                value: e.value,
                tau: e.tau,
                sigma_total: e.sigma_total,
                sigma_prediction: e.sigma_prediction,
            });
        }
    }
    terms
}

/// The rows of the shots, in run order.
pub fn shot_rows(run: &CampaignRun) -> Vec<SummaryRow> {
    run.shots
        .iter()
        .map(|s| {
            let id = s.id();
            let groups = run
                .groups
                .iter()
                .filter(|g| g.shots.contains(&id) && s.shot.is_some())
                .map(|g| g.name.clone())
                .collect();
            let f = s.fit.as_ref();
            SummaryRow {
                name: id,
                file: s.file.clone(),
                outcome: s.outcome,
                fit_status: f.map(|f| f.status),
                message: s.message.clone(),
                groups,
                mach_range: f.map(|f| f.mach_range),
                mach_mean: f.map(super::mean_mach),
                reynolds_range: f.map(|f| f.reynolds_range),
                alpha_t_range_deg: f.map(|f| f.alpha_t_range_deg),
                mach_ref: f.map(|f| f.mach_ref),
                reduced_chi2: f.map(|f| f.reduced_chi2),
                iterations: f.map(|f| f.iterations),
                residual_rms: f.map(|f| f.residual_rms.clone()),
                terms: f.map_or(vec![], |f| terms_of(&f.coefficients)),
            }
        })
        .collect()
}

/// The rows of the groups, in run order.
pub fn group_rows(run: &CampaignRun) -> Vec<SummaryRow> {
    run.groups
        .iter()
        .map(|g| {
            let r = g.result.as_ref();
            SummaryRow {
                name: g.name.clone(),
                file: g.shots.join(";"),
                outcome: g.outcome,
                fit_status: r.map(|r| r.status),
                message: g.message.clone(),
                groups: vec![],
                mach_range: r.map(|r| r.mach_range),
                mach_mean: r.map(super::group_mean_mach),
                reynolds_range: r.map(|r| r.reynolds_range),
                alpha_t_range_deg: r.map(|r| r.alpha_t_range_deg),
                mach_ref: r.map(|r| r.mach_ref),
                reduced_chi2: r.map(|r| r.reduced_chi2),
                iterations: r.map(|r| r.iterations),
                residual_rms: r.map(group_rms),
                terms: r.map_or(vec![], group_terms_of),
            }
        })
        .collect()
}

/// RMS of the residuals over all members of a group, per channel.
fn group_rms(g: &crate::fit::GroupFitResult) -> ResidualRms {
    let mut ss = [0.0f64; 6];
    let mut n = [0usize; 6];
    for m in &g.members {
        for s in &m.stations {
            for (i, r) in s.residual.iter().enumerate() {
                if let Some(r) = r {
                    ss[i] += r * r;
                    n[i] += 1;
                }
            }
        }
    }
    ResidualRms::from_sums(&ss, &n)
}

/// The term keys of a set of rows, ordered by coefficient, then α_t and Mach exponents.
fn term_keys(rows: &[SummaryRow]) -> Vec<String> {
    let mut keys: Vec<(crate::fit::config::TermKey, String)> = rows
        .iter()
        .flat_map(|r| r.terms.iter())
        .filter_map(|t| crate::fit::config::TermKey::parse(&t.key).map(|k| (k, t.key.clone())))
        .collect();
    keys.sort();
    keys.dedup();
    keys.into_iter().map(|(_, s)| s).collect()
}

/// Rows as CSV: fixed columns, then `<key>` and `<key>_sigma` for every term any row has (and,
/// for a term some group row gives a shot-to-shot scatter, its [`TermScatter`] columns).
pub fn rows_csv(rows: &[SummaryRow], first_column: &str) -> String {
    let keys = term_keys(rows);
    let mut s = format!(
        "{first_column},file,outcome,fit_status,groups,mach_min,mach_max,mach_mean,reynolds_min,\
         reynolds_max,alpha_t_min_deg,alpha_t_max_deg,mach_ref,reduced_chi2,iterations,rms_x_mm,\
         rms_y_mm,rms_z_mm,rms_pitch_deg,rms_yaw_deg,rms_roll_deg"
    );
    // The scatter columns of a term only where some row has them (groups.csv).
    let scattered: Vec<bool> = keys
        .iter()
        .map(|k| {
            rows.iter()
                .flat_map(|r| r.terms.iter())
                .any(|t| &t.key == k && t.repeatability.is_some())
        })
        .collect();
    for (k, sc) in keys.iter().zip(&scattered) {
        let _ = write!(s, ",{k},{k}_sigma");
        if *sc {
            let _ = write!(s, ",{k}_re,{k}_tau,{k}_sigma_total,{k}_sigma_prediction");
        }
    }
    s.push_str(",message\n");
    let f = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    for r in rows {
        let rms = r.residual_rms.clone().unwrap_or_default();
        let mut cells = vec![
            csv_field(&r.name),
            csv_field(&r.file),
            snake(&r.outcome),
            r.fit_status.map_or(String::new(), |st| snake(&st)),
            csv_field(&r.groups.join(";")),
            f(r.mach_range.map(|m| m[0])),
            f(r.mach_range.map(|m| m[1])),
            f(r.mach_mean),
            f(r.reynolds_range.map(|m| m[0])),
            f(r.reynolds_range.map(|m| m[1])),
            f(r.alpha_t_range_deg.map(|m| m[0])),
            f(r.alpha_t_range_deg.map(|m| m[1])),
            f(r.mach_ref),
            f(r.reduced_chi2),
            r.iterations.map_or(String::new(), |i| i.to_string()),
            f(rms.x_mm),
            f(rms.y_mm),
            f(rms.z_mm),
            f(rms.pitch_deg),
            f(rms.yaw_deg),
            f(rms.roll_deg),
        ];
        for (k, sc) in keys.iter().zip(&scattered) {
            let t = r.terms.iter().find(|t| &t.key == k);
            cells.push(f(t.map(|t| t.value)));
            cells.push(f(t.and_then(|t| t.sigma)));
            if *sc {
                let e = t.and_then(|t| t.repeatability);
                cells.push(f(e.map(|e| e.value)));
                cells.push(f(e.map(|e| e.tau)));
                cells.push(f(e.map(|e| e.sigma_total)));
                cells.push(f(e.map(|e| e.sigma_prediction)));
            }
        }
        cells.push(csv_field(&r.message));
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// The serde (snake_case) name of a unit enum variant.
fn snake<T: Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// `summary.json`: the campaign name, the shot rows and the group rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryFile {
    /// Tool name and version.
    pub tool: String,
    /// Campaign name.
    pub campaign: String,
    /// Shots converged / all.
    pub shots_converged: usize,
    /// Shots in the campaign.
    pub shots_total: usize,
    /// Groups converged.
    pub groups_converged: usize,
    /// Groups formed.
    pub groups_total: usize,
    /// The covariance of the groups' shared terms the database, figures and stability took
    /// (the campaign's `uncertainty`; absent in summaries written before it existed).
    #[serde(default)]
    pub uncertainty: crate::fit::result::group::Uncertainty,
    /// Campaign-level warnings.
    pub warnings: Vec<String>,
    /// A row per shot.
    pub shots: Vec<SummaryRow>,
    /// A row per group.
    pub groups: Vec<SummaryRow>,
}

/// The content of `summary.json`.
pub fn summary_file(run: &CampaignRun) -> SummaryFile {
    SummaryFile {
        tool: format!("rangefit {}", env!("CARGO_PKG_VERSION")),
        campaign: run.campaign.name.clone(),
        shots_converged: run.shots.iter().filter(|s| s.outcome.is_success()).count(),
        shots_total: run.shots.len(),
        groups_converged: run.groups.iter().filter(|g| g.outcome.is_success()).count(),
        groups_total: run.groups.len(),
        uncertainty: run.campaign.uncertainty,
        warnings: run.warnings.clone(),
        shots: shot_rows(run),
        groups: group_rows(run),
    }
}

/// One entry of `groups.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupEntry {
    /// Group name.
    pub name: String,
    /// Where it came from.
    pub origin: GroupOrigin,
    /// Member shot ids.
    pub shots: Vec<String>,
    /// How it ended.
    pub outcome: Outcome,
    /// Why it was skipped, or the fit's message.
    pub message: String,
    /// The configuration file used (relative to the campaign folder).
    pub config: Option<String>,
    /// The result (`None` when skipped).
    pub result: Option<crate::fit::GroupFitResult>,
}

/// The content of `groups.json`.
pub fn group_entries(run: &CampaignRun) -> Vec<GroupEntry> {
    run.groups
        .iter()
        .map(|g| GroupEntry {
            name: g.name.clone(),
            origin: g.origin.clone(),
            shots: g.shots.clone(),
            outcome: g.outcome,
            message: g.message.clone(),
            config: g.config_path.as_ref().map(|p| run.campaign.display_path(p)),
            result: g.result.clone(),
        })
        .collect()
}

fn json<T: Serialize>(v: &T) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(v).expect("campaign outputs always serialise");
    s.push('\n');
    s.into_bytes()
}

/// Write every data file of a run into `out` (created if missing); returns the paths written.
/// The report is written separately ([`super::report::write_campaign_report`]).
pub fn write_outputs(
    run: &CampaignRun,
    db: &AeroDatabase,
    out: &Path,
) -> Result<Vec<PathBuf>, WriteError> {
    std::fs::create_dir_all(out).map_err(|source| WriteError {
        path: out.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    let mut put = |name: String, bytes: Vec<u8>| -> Result<(), WriteError> {
        let path = out.join(name);
        write_atomic(&path, &bytes).map_err(|source| WriteError {
            path: path.clone(),
            source,
        })?;
        written.push(path);
        Ok(())
    };
    put(
        "summary.csv".into(),
        rows_csv(&shot_rows(run), "shot").into_bytes(),
    )?;
    put("summary.json".into(), json(&summary_file(run)))?;
    put(
        "groups.csv".into(),
        rows_csv(&group_rows(run), "group").into_bytes(),
    )?;
    put("groups.json".into(), json(&group_entries(run)))?;
    for g in group_entries(run) {
        if let Some(r) = &g.result {
            put(format!("{}.group.json", group_slug(&g.name)), json(r))?;
        }
    }
    for s in &run.shots {
        if let Some(f) = &s.fit {
            let stem = file_stem(&f.shot);
            put(format!("{stem}.fit.json"), json(f))?;
            put(
                format!("{stem}.residuals.csv"),
                residual_csv(f).into_bytes(),
            )?;
        }
    }
    put("database.csv".into(), db.to_csv().into_bytes())?;
    if let Some(t) = tables_csv(&sources(run)) {
        put("database-tables.csv".into(), t.into_bytes())?;
    }
    if let Some(t) = trims_csv(&sources(run)) {
        put("database-trims.csv".into(), t.into_bytes())?;
    }
    put("timing.json".into(), json(&run.timing))?;
    Ok(written)
}

/// File-name stem of a group: ASCII letters, digits, `.` and `-` only (spaces, dashes and other
/// characters of a display name such as "M1.5–2.0" become `-`), so the file is easy to use in a shell.
pub fn group_slug(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        let c = if c.is_ascii_alphanumeric() || c == '.' || c == '_' {
            c
        } else {
            '-'
        };
        if !(c == '-' && out.ends_with('-')) {
            out.push(c);
        }
    }
    let t = out.trim_matches('-').to_string();
    if t.is_empty() {
        "group".into()
    } else {
        t
    }
}

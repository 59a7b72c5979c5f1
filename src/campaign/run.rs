//! The parallel campaign runner.
//!
//! 1. Every shot file is loaded (in parallel); a file that does not load is a failure of that shot,
//!    with the loader's message (file and line). A second file with an id already taken is a
//!    failure too.
//! 2. Every loaded shot is fitted with its configuration, in parallel on a rayon pool of
//!    [`RunOptions::jobs`] threads; each fit is single-threaded. A fit that ends with a status other
//!    than `Converged` is kept (it is a status, not an error) and counted as failed.
//! 3. The groups are formed — the explicit ones of the campaign file, then those of each rule from
//!    the converged shots' mean Mach — and fitted in parallel on the same pool, each started from
//!    its members' single fits.
//!
//! Results are collected in input order (shot files sorted by path, groups in file then bin
//! order), so they do not depend on the number of jobs: each fit is a deterministic computation of
//! its own inputs.

use super::file::{Campaign, ConfigSource, GroupRule};
use super::mean_mach;
use crate::fit::{fit_group, fit_shot, FitResult, GroupFitResult};
use crate::input::{load_shot, Shot};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Options of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunOptions {
    /// Worker threads (≥ 1).
    pub jobs: usize,
}

impl Default for RunOptions {
    /// As many jobs as the machine has cores.
    fn default() -> Self {
        RunOptions {
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The thread pool could not be built.
    #[error("cannot start {jobs} worker threads: {message}")]
    Pool {
        /// Threads asked for.
        jobs: usize,
        /// The error.
        message: String,
    },
}

/// How one shot or group of a campaign ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Fitted and converged.
    Converged,
    /// Fitted, but the fit ended with another status (see the fit's `status`).
    NotConverged,
    /// The shot file (or its table, or facility) is invalid.
    InvalidInput,
    /// The fit could not be set up (too few measurements, no start…).
    FitError,
    /// A group that was not fitted (a member missing or not converged).
    Skipped,
}

impl Outcome {
    /// Whether this counts as a success.
    pub fn is_success(self) -> bool {
        self == Outcome::Converged
    }
}

/// One shot of a run.
#[derive(Debug, Clone)]
pub struct ShotRecord {
    /// The shot file.
    pub path: PathBuf,
    /// The shot file relative to the campaign folder (as shown in summaries).
    pub file: String,
    /// The loaded shot (`None` when it did not load).
    pub shot: Option<Shot>,
    /// The configuration file used (`None`: built-in default).
    pub config_path: Option<PathBuf>,
    /// The fit (`None` when the shot did not load or the fit could not be set up).
    pub fit: Option<FitResult>,
    /// How it ended.
    pub outcome: Outcome,
    /// The load or setup error, or the fit's status message.
    pub message: String,
}

impl ShotRecord {
    /// The shot id (the file stem when the shot did not load).
    pub fn id(&self) -> String {
        match &self.shot {
            Some(s) => s.id.clone(),
            None => self
                .path
                .file_stem()
                .map_or_else(|| self.file.clone(), |s| s.to_string_lossy().into_owned()),
        }
    }

    /// The fit, if it converged.
    pub fn converged_fit(&self) -> Option<&FitResult> {
        self.fit.as_ref().filter(|f| f.status.is_success())
    }
}

/// Where a group came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum GroupOrigin {
    /// A `[[group]]` of the campaign file.
    Explicit,
    /// A Mach bin of a `[[group_rule]]`.
    MachBin {
        /// Index of the rule in the file.
        rule: usize,
        /// The bin `[lo, hi)`.
        mach_bin: [f64; 2],
    },
}

/// One group of a run.
#[derive(Debug, Clone)]
pub struct GroupRecord {
    /// Group name.
    pub name: String,
    /// Where it came from.
    pub origin: GroupOrigin,
    /// Member shot ids.
    pub shots: Vec<String>,
    /// The configuration file used.
    pub config_path: Option<PathBuf>,
    /// The multiple fit (`None` when skipped or not set up).
    pub result: Option<GroupFitResult>,
    /// How it ended.
    pub outcome: Outcome,
    /// Why it was skipped, the setup error, or the fit's message.
    pub message: String,
}

impl GroupRecord {
    /// The group fit, if it converged.
    pub fn converged_fit(&self) -> Option<&GroupFitResult> {
        self.result.as_ref().filter(|g| g.status.is_success())
    }
}

/// Wall times of a run (kept out of the summaries, which must not depend on the machine).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Worker threads.
    pub jobs: usize,
    /// Loading the shots, s.
    pub load_s: f64,
    /// Fitting the shots, s.
    pub shots_s: f64,
    /// Fitting the groups, s.
    pub groups_s: f64,
    /// Whole run, s.
    pub total_s: f64,
    /// Per shot id: fit time, s.
    pub shot_fit_s: BTreeMap<String, f64>,
    /// Per group: fit time, s.
    pub group_fit_s: BTreeMap<String, f64>,
}

/// Everything a campaign run produced.
#[derive(Debug, Clone)]
pub struct CampaignRun {
    /// The campaign.
    pub campaign: Campaign,
    /// The shots, in path order.
    pub shots: Vec<ShotRecord>,
    /// The groups: explicit ones in file order, then rule groups by rule and bin.
    pub groups: Vec<GroupRecord>,
    /// Campaign-level findings (an override for an unknown shot…).
    pub warnings: Vec<String>,
    /// Wall times.
    pub timing: Timing,
}

impl CampaignRun {
    /// Whether every shot and every group converged.
    pub fn all_succeeded(&self) -> bool {
        self.shots.iter().all(|s| s.outcome.is_success())
            && self.groups.iter().all(|g| g.outcome.is_success())
    }

    /// One line per shot or group that did not succeed, naming the file (and line) or the group.
    pub fn failures(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .shots
            .iter()
            .filter(|s| !s.outcome.is_success())
            .map(|s| match s.outcome {
                Outcome::InvalidInput => format!("invalid input: {}", s.message),
                Outcome::FitError => format!("cannot fit {}: {}", s.file, s.message),
                _ => format!("{} ({}): not converged: {}", s.id(), s.file, s.message),
            })
            .collect();
        v.extend(
            self.groups
                .iter()
                .filter(|g| !g.outcome.is_success())
                .map(|g| match g.outcome {
                    Outcome::Skipped => format!("group {}: skipped: {}", g.name, g.message),
                    Outcome::FitError => format!("group {}: cannot fit: {}", g.name, g.message),
                    _ => format!("group {}: not converged: {}", g.name, g.message),
                }),
        );
        v
    }

    /// The shot record of a shot id.
    pub fn shot(&self, id: &str) -> Option<&ShotRecord> {
        self.shots
            .iter()
            .find(|s| s.shot.as_ref().is_some_and(|x| x.id == id))
    }
}

/// Told of progress as the run goes (from worker threads).
pub trait Observer: Sync {
    /// The shots are loaded; `shots` fits and (at least) `groups` explicit groups follow.
    fn fits_started(&self, _shots: usize, _groups: usize) {}
    /// A shot finished (fitted or failed).
    fn shot_finished(&self, _record: &ShotRecord) {}
    /// The groups are formed; `groups` group fits follow.
    fn groups_started(&self, _groups: usize) {}
    /// A group finished.
    fn group_finished(&self, _record: &GroupRecord) {}
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {}

/// A group to fit: name, origin, member ids, configuration.
struct PlannedGroup {
    name: String,
    origin: GroupOrigin,
    shots: Vec<String>,
    config: ConfigSource,
}

/// Run a campaign: load and fit every shot, then fit the groups.
pub fn run_campaign(
    campaign: &Campaign,
    options: RunOptions,
    observer: &dyn Observer,
) -> Result<CampaignRun, RunError> {
    let t0 = Instant::now();
    let jobs = options.jobs.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("rangefit-campaign-{i}"))
        .build()
        .map_err(|e| RunError::Pool {
            jobs,
            message: e.to_string(),
        })?;
    let mut warnings = Vec::new();

    // 1. Load.
    let loaded: Vec<Result<Shot, String>> = pool.install(|| {
        campaign
            .shots
            .par_iter()
            .map(|p| load_shot(p).map_err(|e| e.to_string()))
            .collect()
    });
    let load_s = t0.elapsed().as_secs_f64();
    let mut first_of_id: BTreeMap<String, usize> = BTreeMap::new();
    let mut records: Vec<ShotRecord> = Vec::with_capacity(loaded.len());
    for (i, (path, r)) in campaign.shots.iter().zip(loaded).enumerate() {
        let file = campaign.display_path(path);
        let mut rec = ShotRecord {
            path: path.clone(),
            file,
            shot: None,
            config_path: None,
            fit: None,
            outcome: Outcome::InvalidInput,
            message: String::new(),
        };
        match r {
            Err(e) => rec.message = e,
            Ok(shot) => {
                if let Some(&j) = first_of_id.get(&shot.id) {
                    rec.message = format!(
                        "{}: field 'id': shot id '{}' is also the id of {}",
                        path.display(),
                        shot.id,
                        campaign.shots[j].display()
                    );
                } else {
                    first_of_id.insert(shot.id.clone(), i);
                    rec.config_path = campaign.config_for(&shot.id).path.clone();
                    rec.shot = Some(shot);
                }
            }
        }
        records.push(rec);
    }
    for id in campaign.overrides.keys() {
        if !first_of_id.contains_key(id) {
            warnings.push(format!(
                "{}: field 'override.\"{id}\"': no shot of the campaign has this id",
                campaign.path.display()
            ));
        }
    }

    // 2. Fit the shots.
    let n_fits = records.iter().filter(|r| r.shot.is_some()).count();
    observer.fits_started(n_fits, campaign.groups.len());
    let t1 = Instant::now();
    let records: Vec<ShotRecord> = pool.install(|| {
        records
            .into_par_iter()
            .map(|mut rec| {
                if let Some(shot) = &rec.shot {
                    let cfg = &campaign.config_for(&shot.id).config;
                    match fit_shot(shot, cfg) {
                        Ok(fit) => {
                            rec.outcome = if fit.status.is_success() {
                                Outcome::Converged
                            } else {
                                Outcome::NotConverged
                            };
                            rec.message = fit.message.clone();
                            rec.fit = Some(fit);
                        }
                        Err(e) => {
                            rec.outcome = Outcome::FitError;
                            rec.message = e.to_string();
                        }
                    }
                }
                observer.shot_finished(&rec);
                rec
            })
            .collect()
    });
    let shots_s = t1.elapsed().as_secs_f64();

    // 3. Form and fit the groups.
    let mut planned: Vec<PlannedGroup> = campaign
        .groups
        .iter()
        .map(|g| PlannedGroup {
            name: g.name.clone(),
            origin: GroupOrigin::Explicit,
            shots: g.shots.clone(),
            config: g.config.clone(),
        })
        .collect();
    for (k, rule) in campaign.rules.iter().enumerate() {
        planned.extend(rule_groups(k, rule, &records));
    }
    // Names must stay unique (they name files): a later duplicate gets a suffix.
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for g in &mut planned {
        let n = seen.entry(g.name.clone()).or_insert(0);
        *n += 1;
        if *n > 1 {
            g.name = format!("{} ({})", g.name, n);
        }
    }
    observer.groups_started(planned.len());
    let by_id: BTreeMap<&str, &ShotRecord> = records
        .iter()
        .filter_map(|r| r.shot.as_ref().map(|s| (s.id.as_str(), r)))
        .collect();
    let t2 = Instant::now();
    let groups: Vec<GroupRecord> = pool.install(|| {
        planned
            .into_par_iter()
            .map(|g| {
                let rec = fit_planned(g, &by_id, campaign.select.as_ref());
                observer.group_finished(&rec);
                rec
            })
            .collect()
    });
    let groups_s = t2.elapsed().as_secs_f64();

    let timing = Timing {
        jobs,
        load_s,
        shots_s,
        groups_s,
        total_s: t0.elapsed().as_secs_f64(),
        shot_fit_s: records
            .iter()
            .filter_map(|r| r.fit.as_ref().map(|f| (f.shot.clone(), f.elapsed_s)))
            .collect(),
        group_fit_s: groups
            .iter()
            .filter_map(|g| g.result.as_ref().map(|r| (g.name.clone(), r.elapsed_s)))
            .collect(),
    };
    Ok(CampaignRun {
        campaign: campaign.clone(),
        shots: records,
        groups,
        warnings,
        timing,
    })
}

/// The groups of one rule: converged shots binned by mean Mach, bins with enough shots.
fn rule_groups(k: usize, rule: &GroupRule, records: &[ShotRecord]) -> Vec<PlannedGroup> {
    let mut bins: BTreeMap<i64, Vec<String>> = BTreeMap::new();
    for r in records {
        if let Some(f) = r.converged_fit() {
            bins.entry(rule.bin(mean_mach(f)))
                .or_default()
                .push(f.shot.clone());
        }
    }
    bins.into_iter()
        .filter(|(_, ids)| ids.len() >= rule.min_shots)
        .map(|(b, shots)| PlannedGroup {
            name: rule.bin_name(b),
            origin: GroupOrigin::MachBin {
                rule: k,
                mach_bin: rule.bin_edges(b),
            },
            shots,
            config: rule.config.clone(),
        })
        .collect()
}

/// Fit one group (or say why not).
fn fit_planned(
    g: PlannedGroup,
    by_id: &BTreeMap<&str, &ShotRecord>,
    select: Option<&crate::fit::select::SelectSettings>,
) -> GroupRecord {
    let mut rec = GroupRecord {
        name: g.name,
        origin: g.origin,
        shots: g.shots.clone(),
        config_path: g.config.path.clone(),
        result: None,
        outcome: Outcome::Skipped,
        message: String::new(),
    };
    let mut problems = Vec::new();
    let mut members: Vec<(&Shot, Option<FitResult>)> = Vec::new();
    for id in &g.shots {
        match by_id.get(id.as_str()) {
            None => problems.push(format!(
                "shot '{id}' is not in the campaign (or did not load)"
            )),
            Some(r) => match (&r.shot, r.converged_fit()) {
                (Some(s), Some(f)) => members.push((s, Some(f.clone()))),
                (Some(_), None) => problems.push(format!(
                    "member {id} has no converged single fit ({})",
                    r.message
                )),
                (None, _) => problems.push(format!("member {id} did not load")),
            },
        }
    }
    if !problems.is_empty() {
        rec.message = problems.join("; ");
        return rec;
    }
    let shots: Vec<&Shot> = members.iter().map(|(s, _)| *s).collect();
    let starts: Vec<Option<FitResult>> = members.into_iter().map(|(_, f)| f).collect();
    let fitted = match select {
        // `[select]` of the campaign: model selection over the group's joint problem.
        Some(sel) => {
            crate::fit::select::select_group(&rec.name, &shots, &g.config.config, &starts, sel)
        }
        None => fit_group(&rec.name, &shots, &g.config.config, &starts),
    };
    match fitted {
        Ok(r) => {
            rec.outcome = if r.status.is_success() {
                Outcome::Converged
            } else {
                Outcome::NotConverged
            };
            rec.message = r.message.clone();
            rec.result = Some(r);
        }
        Err(e) => {
            rec.outcome = Outcome::FitError;
            rec.message = e.to_string();
        }
    }
    rec
}

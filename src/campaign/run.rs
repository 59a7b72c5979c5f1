//! The parallel campaign runner.
//!
//! 1. Every shot file is loaded (in parallel); a file that does not load is a failure of that shot,
//!    with the loader's message (file and line). A second file with an id already taken is a
//!    failure too.
//! 2. Every loaded shot is fitted with its configuration on [`RunOptions::jobs`] worker threads
//!    ([`super::schedule`]); each fit is single-threaded. A fit that ends with a status other than
//!    `Converged` is kept (it is a status, not an error) and counted as failed.
//! 3. The groups — the explicit ones of the campaign file, then those of each rule from the
//!    converged shots' mean Mach — are fitted on the same workers, each started from its members'
//!    single fits: an explicit group as soon as its members' fits are done (while other shots are
//!    still fitted), the rule groups once every single fit is done. Ready groups go before shots,
//!    the group with more stations first, so the long fits start early and the short ones fill in.
//!
//! Results are collected in input order (shot files sorted by path, groups in file then bin
//! order), so they do not depend on the number of jobs: each fit is a deterministic computation of
//! its own inputs.

use super::file::{Campaign, ConfigSource, GroupRule};
use super::mean_mach;
use super::schedule::{map_in_order, run_tasks};
use crate::fit::{fit_group, fit_shot, FitResult, GroupFitResult};
use crate::input::{load_shot, Shot};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;
use std::sync::{Mutex, OnceLock, PoisonError};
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
    /// The campaign file is wrong in a way only its shots reveal (a group naming a shot that no
    /// shot file has, when every shot file loaded): found after loading, before the first fit.
    #[error(transparent)]
    Campaign(#[from] crate::campaign::file::CampaignError),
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

    /// The outcome in words, as messages and reports print it.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::NotConverged => "not converged",
            Outcome::InvalidInput => "invalid input",
            Outcome::FitError => "fit error",
            Outcome::Skipped => "skipped",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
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
    /// From the start of the fits to the end of the last single fit, s.
    pub shots_s: f64,
    /// From the start of the first group fit to the end of the last, s (explicit groups may
    /// start before the last single fit ends, so this can overlap `shots_s`).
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

/// A fit of the run: a shot (index in path order) or a group (index in group order).
enum Task {
    Shot(usize),
    Group(usize, Box<PlannedGroup>),
}

/// Which ready fit runs first: any group before any shot (groups are the long tasks, and longest
/// first balances the workers); among groups the one with more stations; among shots the members
/// of explicit groups first (they unlock those groups), then path order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Priority {
    Shot {
        unlocks_group: bool,
        path_order: std::cmp::Reverse<usize>,
    },
    Group {
        stations: usize,
    },
}

/// What the workers update as fits finish.
struct Progress {
    /// Per explicit group: member single fits not finished yet.
    pending: Vec<usize>,
    /// Per explicit group: the group until it is ready (then `None`).
    waiting: Vec<Option<PlannedGroup>>,
    /// Single fits not finished yet.
    shots_left: usize,
    /// Groups formed so far (explicit, then rule groups once every shot is done).
    planned: usize,
    /// Group names taken (a later duplicate gets a suffix).
    names: BTreeMap<String, usize>,
    /// When the last single fit finished.
    shots_done: Option<Instant>,
    /// When the first group fit started and the last one finished.
    groups_span: Option<(Instant, Instant)>,
}

/// A unique group name: `name`, or `name (k)` for its k-th use.
fn unique_name(names: &mut BTreeMap<String, usize>, name: String) -> String {
    let n = names.entry(name.clone()).or_insert(0);
    *n += 1;
    if *n > 1 {
        format!("{name} ({n})")
    } else {
        name
    }
}

/// Run a campaign: load and fit every shot, and fit the groups, on [`RunOptions::jobs`] worker
/// threads. An explicit group is fitted as soon as its members' single fits are done; the groups
/// of the rules once every single fit is done (a shot's Mach bin is known only from its fit).
pub fn run_campaign(
    campaign: &Campaign,
    options: RunOptions,
    observer: &dyn Observer,
) -> Result<CampaignRun, RunError> {
    let t0 = Instant::now();
    let jobs = options.jobs.max(1);
    let pool_error = |e: std::io::Error| RunError::Pool {
        jobs,
        message: e.to_string(),
    };
    let mut warnings = Vec::new();

    // 1. Load.
    let (records, first_of_id, load_s) = load_records(campaign, jobs, t0)?;
    let unloaded = records.iter().filter(|r| r.shot.is_none()).count();
    warnings.extend(campaign.check_group_members(&first_of_id, unloaded)?);
    warnings.extend(override_warnings(campaign, &first_of_id));

    // 2. The explicit groups and what they wait for.
    let ExplicitPlan {
        names,
        groups: explicit,
        unlocks,
        pending,
    } = plan_explicit(campaign, &first_of_id, records.len());
    // Stations of the members of a group (its priority: the cost of a fit grows with them).
    let observations: Vec<usize> = records
        .iter()
        .map(|r| r.shot.as_ref().map_or(0, |s| s.observations.len()))
        .collect();
    let group_task = |k: usize, g: PlannedGroup| {
        let stations = g
            .shots
            .iter()
            .filter_map(|id| first_of_id.get(id))
            .map(|&i| observations[i])
            .sum();
        (Priority::Group { stations }, Task::Group(k, Box::new(g)))
    };

    // 3. Fit the shots that loaded, and each group once it is ready.
    let n_fits = records.iter().filter(|r| r.shot.is_some()).count();
    observer.fits_started(n_fits, explicit.len());
    let Seeded {
        done,
        inputs,
        mut initial,
        waiting,
    } = seed_tasks(records, &unlocks, explicit, &pending, observer, &group_task);
    let n_explicit = waiting.len();
    let progress = Mutex::new(Progress {
        pending,
        waiting,
        shots_left: n_fits,
        planned: n_explicit,
        names,
        shots_done: None,
        groups_span: None,
    });
    let lock = || progress.lock().unwrap_or_else(PoisonError::into_inner);
    // The groups of the rules, formed once every single fit is done (from the final records).
    let rule_groups_now = |p: &mut Progress| -> Vec<(Priority, Task)> {
        let all: Vec<&ShotRecord> = done.iter().filter_map(OnceLock::get).collect();
        let mut out = Vec::new();
        for (k, rule) in campaign.rules.iter().enumerate() {
            for mut g in rule_groups(k, rule, &all) {
                g.name = unique_name(&mut p.names, g.name);
                out.push(group_task(p.planned, g));
                p.planned += 1;
            }
        }
        observer.groups_started(p.planned);
        out
    };
    if n_fits == 0 {
        initial.extend(rule_groups_now(&mut lock()));
    }
    let groups_out: Mutex<BTreeMap<usize, GroupRecord>> = Mutex::new(BTreeMap::new());
    // The shared pool of `jobs` threads and each worker's own one-thread pool (`fit_pools`).
    let (pool, solo_pools) = fit_pools(jobs)?;
    let unstarted = AtomicUsize::new(n_fits);
    let t1 = Instant::now();
    run_tasks(jobs, "rangefit-campaign", initial, |me, task, queue| {
        use std::sync::atomic::Ordering::Relaxed;
        // Single fits not yet started besides this task.
        let others = match task {
            Task::Shot(_) => unstarted.fetch_sub(1, Relaxed).saturating_sub(1),
            Task::Group(..) => unstarted.load(Relaxed),
        };
        let on = if others + 1 >= jobs {
            &solo_pools[me]
        } else {
            &pool
        };
        on.install(|| match task {
            Task::Shot(i) => {
                let taken = inputs[i]
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .take();
                let Some(mut rec) = taken else {
                    return;
                };
                fit_record(&mut rec, campaign);
                observer.shot_finished(&rec);
                let _ = done[i].set(rec);
                let mut ready = Vec::new();
                let mut p = lock();
                for &k in &unlocks[i] {
                    p.pending[k] -= 1;
                    if p.pending[k] == 0 {
                        if let Some(g) = p.waiting[k].take() {
                            ready.push(group_task(k, g));
                        }
                    }
                }
                p.shots_left -= 1;
                if p.shots_left == 0 {
                    p.shots_done = Some(Instant::now());
                    ready.extend(rule_groups_now(&mut p));
                }
                drop(p);
                for (priority, t) in ready {
                    queue.push(priority, t);
                }
            }
            Task::Group(k, g) => {
                let start = Instant::now();
                let lookup = |id: &str| first_of_id.get(id).and_then(|&i| done[i].get());
                let rec = fit_planned(*g, &lookup, campaign.select.as_ref());
                observer.group_finished(&rec);
                groups_out
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .insert(k, rec);
                let end = Instant::now();
                let mut p = lock();
                p.groups_span = Some(
                    p.groups_span
                        .map_or((start, end), |(a, b)| (a.min(start), b.max(end))),
                );
            }
        })
    })
    .map_err(pool_error)?;
    let clock = Clock {
        t0,
        t1,
        load_s,
        jobs,
    };
    Ok(finish_run(
        campaign, progress, done, groups_out, warnings, clock,
    ))
}

/// A campaign's tasks at the start: the shots that loaded (each waiting in `inputs` for its fit),
/// the explicit groups with no member to wait for; the others wait in `waiting`.
struct Seeded {
    /// Every shot's final record, once it has one (unloaded shots have theirs now).
    done: Vec<OnceLock<ShotRecord>>,
    /// A shot's record until its fit takes it.
    inputs: Vec<Mutex<Option<ShotRecord>>>,
    /// The tasks to start with.
    initial: Vec<(Priority, Task)>,
    /// The explicit groups still waiting for members (`None`: started).
    waiting: Vec<Option<PlannedGroup>>,
}

/// Seed the campaign's tasks ([`Seeded`]): a shot that did not load is final now (and told to
/// the observer); a loaded one is a task, ahead when it unlocks a group.
fn seed_tasks(
    records: Vec<ShotRecord>,
    unlocks: &[Vec<usize>],
    explicit: Vec<PlannedGroup>,
    pending: &[usize],
    observer: &dyn Observer,
    group_task: &dyn Fn(usize, PlannedGroup) -> (Priority, Task),
) -> Seeded {
    let done: Vec<OnceLock<ShotRecord>> = records.iter().map(|_| OnceLock::new()).collect();
    let mut inputs: Vec<Mutex<Option<ShotRecord>>> = Vec::with_capacity(records.len());
    let mut initial: Vec<(Priority, Task)> = Vec::new();
    for (i, rec) in records.into_iter().enumerate() {
        if rec.shot.is_some() {
            initial.push((
                Priority::Shot {
                    unlocks_group: !unlocks[i].is_empty(),
                    path_order: std::cmp::Reverse(i),
                },
                Task::Shot(i),
            ));
            inputs.push(Mutex::new(Some(rec)));
        } else {
            observer.shot_finished(&rec);
            let _ = done[i].set(rec);
            inputs.push(Mutex::new(None));
        }
    }
    let mut waiting: Vec<Option<PlannedGroup>> = Vec::with_capacity(explicit.len());
    for (k, g) in explicit.into_iter().enumerate() {
        if pending[k] == 0 {
            // No member to wait for (none loaded): ready now (and skipped, saying why).
            initial.push(group_task(k, g));
            waiting.push(None);
        } else {
            waiting.push(Some(g));
        }
    }
    Seeded {
        done,
        inputs,
        initial,
        waiting,
    }
}

/// When the campaign's phases started and how many threads ran them.
struct Clock {
    /// The start of the run.
    t0: Instant,
    /// The start of the fits.
    t1: Instant,
    /// Time spent loading the shots, s.
    load_s: f64,
    /// Worker threads.
    jobs: usize,
}

/// The run from its final records, groups and progress, with its timing.
fn finish_run(
    campaign: &Campaign,
    progress: Mutex<Progress>,
    done: Vec<OnceLock<ShotRecord>>,
    groups_out: Mutex<BTreeMap<usize, GroupRecord>>,
    warnings: Vec<String>,
    clock: Clock,
) -> CampaignRun {
    let Clock {
        t0,
        t1,
        load_s,
        jobs,
    } = clock;
    let p = progress
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner);
    let shots_s = p
        .shots_done
        .map_or(0.0, |t| t.duration_since(t1).as_secs_f64());
    let groups_s = p
        .groups_span
        .map_or(0.0, |(a, b)| b.duration_since(a).as_secs_f64());
    let records: Vec<ShotRecord> = done
        .into_iter()
        .map(|r| r.into_inner().expect("every shot has its final record"))
        .collect();
    let groups: Vec<GroupRecord> = groups_out
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .into_values()
        .collect();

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
    CampaignRun {
        campaign: campaign.clone(),
        shots: records,
        groups,
        warnings,
        timing,
    }
}

/// The campaign's explicit groups, named uniquely, and what the scheduler needs of them.
struct ExplicitPlan {
    /// How often each group name is used so far (rule groups named later continue it).
    names: BTreeMap<String, usize>,
    /// The groups.
    groups: Vec<PlannedGroup>,
    /// Per shot: the explicit groups it is a member of (each once).
    unlocks: Vec<Vec<usize>>,
    /// Per group: the members (that loaded) to wait for.
    pending: Vec<usize>,
}

fn plan_explicit(
    campaign: &Campaign,
    first_of_id: &BTreeMap<String, usize>,
    n_records: usize,
) -> ExplicitPlan {
    let mut names = BTreeMap::new();
    let explicit: Vec<PlannedGroup> = campaign
        .groups
        .iter()
        .map(|g| PlannedGroup {
            name: unique_name(&mut names, g.name.clone()),
            origin: GroupOrigin::Explicit,
            shots: g.shots.clone(),
            config: g.config.clone(),
        })
        .collect();
    let mut unlocks: Vec<Vec<usize>> = vec![vec![]; n_records];
    let mut pending = vec![0usize; explicit.len()];
    for (k, g) in explicit.iter().enumerate() {
        let mut members: Vec<usize> = g
            .shots
            .iter()
            .filter_map(|id| first_of_id.get(id).copied())
            .collect();
        members.sort_unstable();
        members.dedup();
        pending[k] = members.len();
        for i in members {
            unlocks[i].push(k);
        }
    }
    ExplicitPlan {
        names,
        groups: explicit,
        unlocks,
        pending,
    }
}

/// The shot records, the index of the first shot of each id, and the loading time (s).
type Loaded = (Vec<ShotRecord>, BTreeMap<String, usize>, f64);

/// Every shot file of the campaign loaded (in parallel, in order), as a record each: a shot that
/// does not load, or repeats an earlier shot's id, is a record of invalid input. Also the index of
/// the first shot of each id and the time the loading took (s, from `t0`).
fn load_records(campaign: &Campaign, jobs: usize, t0: Instant) -> Result<Loaded, RunError> {
    let loaded: Vec<Result<Shot, String>> =
        map_in_order(jobs, "rangefit-load", &campaign.shots, |p: &PathBuf| {
            load_shot(p).map_err(|e| e.to_string())
        })
        .map_err(|e| RunError::Pool {
            jobs,
            message: e.to_string(),
        })?;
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
    Ok((records, first_of_id, load_s))
}

/// A warning for each `[override."id"]` that names no shot of the campaign.
fn override_warnings(campaign: &Campaign, first_of_id: &BTreeMap<String, usize>) -> Vec<String> {
    campaign
        .overrides
        .keys()
        .filter(|id| !first_of_id.contains_key(*id))
        .map(|id| {
            format!(
                "{}: field 'override.\"{id}\"': no shot of the campaign has this id",
                campaign.path.display()
            )
        })
        .collect()
}

/// The pools the fits run in: one of `jobs` threads shared by the tail of the campaign, and a
/// one-thread pool per worker (see `run_campaign`).
fn fit_pools(jobs: usize) -> Result<(rayon::ThreadPool, Vec<rayon::ThreadPool>), RunError> {
    let pool_error = |e: rayon::ThreadPoolBuildError| RunError::Pool {
        jobs,
        message: e.to_string(),
    };
    // Every fit runs inside one pool of `jobs` threads, so the data parallelism inside a fit (the
    // Jacobian's passes, a group's members) shares the same `jobs` cores instead of starting the
    // global pool beside the workers: `--jobs 1` is one thread, `--jobs 2` two.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("rangefit-fit-{i}"))
        .build()
        .map_err(pool_error)?;
    // While enough single fits remain to keep the other workers busy, a task gains nothing from
    // parallelism inside it and loses to work stealing (a fit waits for a Jacobian pass that a
    // busy neighbour stole: each single fit took 20 % longer on 2 jobs than on 1); such a task
    // runs on its worker's own one-thread pool. The tail (the last shots, and the groups after
    // them) uses the shared pool, where a group's members and passes spread over idle threads.
    let solo = (0..jobs)
        .map(|i| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .thread_name(move |_| format!("rangefit-solo-{i}"))
                .build()
        })
        .collect::<Result<_, _>>()
        .map_err(pool_error)?;
    Ok((pool, solo))
}

/// Fit the loaded shot of `rec` with its configuration and record how it ended.
fn fit_record(rec: &mut ShotRecord, campaign: &Campaign) {
    let Some(shot) = &rec.shot else {
        return;
    };
    let cfg = &campaign.config_for(&shot.id).config;
    match fit_shot(shot, cfg) {
        Ok(mut fit) => {
            // The whiteness test and the colour-corrected σ's, as `rangefit fit` gives them.
            if campaign.whiteness {
                crate::fit::studies::whiteness::test_fit(shot, cfg, &mut fit);
            }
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

/// The groups of one rule: converged shots binned by mean Mach, bins with enough shots.
fn rule_groups(k: usize, rule: &GroupRule, records: &[&ShotRecord]) -> Vec<PlannedGroup> {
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
fn fit_planned<'r>(
    g: PlannedGroup,
    by_id: &dyn Fn(&str) -> Option<&'r ShotRecord>,
    select: Option<&crate::fit::studies::select::SelectSettings>,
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
        match by_id(id) {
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
        Some(sel) => crate::fit::studies::select::select_group(
            &rec.name,
            &shots,
            &g.config.config,
            &starts,
            sel,
        ),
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

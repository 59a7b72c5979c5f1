//! `rangefit campaign CAMPAIGN.toml --out DIR [--jobs N]`: fit every shot of a campaign in
//! parallel, then its groups; write the summaries, results, database and report into `DIR`.
//!
//! Exit status: 0 when every shot and group converged, 1 when some did not (or a shot file is
//! invalid; the others are still fitted and written), 2 when the campaign file itself is wrong.

use crate::campaign::run::{GroupRecord, ShotRecord};
use crate::campaign::{run_campaign, Campaign, Observer, RunOptions};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Arguments of `rangefit campaign`.
#[derive(Debug, clap::Args)]
pub struct CampaignArgs {
    /// The campaign file (TOML: shots, default fit configuration, groups, group rules).
    pub campaign: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: the number of cores). Results do not depend on it.
    #[arg(long, short, allow_negative_numbers = true, value_parser = super::count)]
    pub jobs: Option<usize>,
    /// Print only a status line per shot and group and the closing verdict (no opening line, no
    /// progress bar, no list of files); warnings and failures still go to standard error, as
    /// with `fit --quiet`.
    #[arg(long, short)]
    pub quiet: bool,
}

/// A progress bar over the fits: done / failed / ETA; hidden when stderr is not a terminal.
struct Progress {
    bar: ProgressBar,
    done: AtomicUsize,
    failed: AtomicUsize,
    /// Shots to fit (the bar's length is these and the groups).
    shots: AtomicUsize,
}

impl Progress {
    /// The bar on a terminal's standard error, unless `quiet`.
    fn new(quiet: bool) -> Self {
        let bar = if !quiet && std::io::stderr().is_terminal() {
            ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix:>7} [{bar:30}] {pos}/{len} {msg} ({elapsed}, ETA {eta})",
            )
            .expect("a valid progress template")
            .progress_chars("=> "),
        );
        Progress {
            bar,
            done: AtomicUsize::new(0),
            failed: AtomicUsize::new(0),
            shots: AtomicUsize::new(0),
        }
    }

    fn tick(&self, ok: bool) {
        if ok {
            self.done.fetch_add(1, Ordering::Relaxed);
        } else {
            self.failed.fetch_add(1, Ordering::Relaxed);
        }
        self.bar.set_message(format!(
            "done {}, failed {}",
            self.done.load(Ordering::Relaxed),
            self.failed.load(Ordering::Relaxed)
        ));
        self.bar.inc(1);
    }
}

/// One bar over all fits: the shots and explicit groups from the start, the rule groups added
/// once they are formed (explicit groups may finish before that).
impl Observer for Progress {
    fn fits_started(&self, shots: usize, groups: usize) {
        self.bar.set_prefix("fits");
        self.bar.set_length((shots + groups) as u64);
        self.bar.set_message("done 0, failed 0");
        self.shots.store(shots, Ordering::Relaxed);
    }
    fn shot_finished(&self, r: &ShotRecord) {
        if r.shot.is_some() {
            self.tick(r.outcome.is_success());
        }
    }
    fn groups_started(&self, groups: usize) {
        self.bar
            .set_length((self.shots.load(Ordering::Relaxed) + groups) as u64);
    }
    fn group_finished(&self, r: &GroupRecord) {
        self.tick(r.outcome.is_success());
    }
}

/// Run the campaign and write everything; the exit code says whether all succeeded.
pub fn run(args: CampaignArgs) -> anyhow::Result<ExitCode> {
    let campaign = Campaign::load(&args.campaign)?;
    let options = match args.jobs {
        Some(0) => anyhow::bail!("--jobs: expected a number ≥ 1, found 0"),
        Some(jobs) => RunOptions { jobs },
        None => RunOptions::default(),
    };
    if !args.quiet {
        errln!(
            "campaign '{}': {} shot files, {} explicit groups, {} group rules, {} jobs",
            campaign.name,
            campaign.shots.len(),
            campaign.groups.len(),
            campaign.rules.len(),
            options.jobs
        );
    }
    // A folder that cannot be written fails now, not after the fitting (exit status 3).
    crate::cli::check_writable(&args.out)?;
    let progress = Progress::new(args.quiet);
    let run = run_campaign(&campaign, options, &progress)?;
    progress.bar.finish_and_clear();

    let (files, rep) =
        crate::app::campaign::write_files(&run, &campaign, &args.out, options.jobs, true)?;
    // The files first, then the terminal: a reader who stops reading loses nothing.
    for w in &run.warnings {
        errln!("warning: {w}");
    }
    for s in &run.shots {
        if let Some(shot) = &s.shot {
            for w in &shot.warnings {
                errln!("warning: {w}");
            }
        }
        match &s.fit {
            Some(f) => outln!(
                "{:<12} {}, \u{3c7}\u{b2}_\u{3bd} = {:.3}, Mach {:.2}\u{2013}{:.2}, \u{3b1}_t {:.1}\u{2013}{:.1}\u{b0}",
                f.shot,
                f.status,
                f.reduced_chi2,
                f.mach_range[0],
                f.mach_range[1],
                f.alpha_t_range_deg[0],
                f.alpha_t_range_deg[1]
            ),
            None => outln!("{:<12} {}", s.id(), s.outcome),
        }
    }
    for g in &run.groups {
        match &g.result {
            Some(r) => outln!(
                "group {:<12} {}, {} shots, \u{3c7}\u{b2}_\u{3bd} = {:.3}, Mach {:.2}\u{2013}{:.2}",
                g.name,
                r.status,
                r.shots.len(),
                r.reduced_chi2,
                r.mach_range[0],
                r.mach_range[1]
            ),
            None => outln!("group {:<12} {}", g.name, g.outcome),
        }
    }

    if !args.quiet {
        outln!(
            "wrote {} data files and {} report files into {} ({:.1} s, {} jobs)",
            files.len(),
            rep.len(),
            args.out.display(),
            run.timing.total_s,
            run.timing.jobs
        );
    }
    let failures = run.failures();
    if failures.is_empty() {
        outln!(
            "all {} shots and {} groups converged",
            run.shots.len(),
            run.groups.len()
        );
        Ok(ExitCode::SUCCESS)
    } else {
        errln!("{} failed:", failures.len());
        for f in &failures {
            errln!("  {f}");
        }
        Ok(ExitCode::from(1))
    }
}

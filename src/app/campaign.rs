//! `campaign`: write a run's data files and report side by side (the run itself is
//! [`crate::campaign::run_campaign`]).

use crate::campaign::run::CampaignRun;
use crate::campaign::{outputs, report, AeroDatabase, Campaign};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// The data files of a run and, with `with_report`, its report, written into `out` side by side on
/// `jobs` threads (as many as the fits had); returns (data files, report files).
pub fn write_files(
    run: &CampaignRun,
    campaign: &Campaign,
    out: &Path,
    jobs: usize,
    with_report: bool,
) -> anyhow::Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("rangefit-report-{i}"))
        .build()
        .with_context(|| format!("cannot start {jobs} worker threads"))?;
    let (files, rep) = pool.install(|| {
        let db = AeroDatabase::build(run, &campaign.database);
        rayon::join(
            || outputs::write_outputs(run, &db, out),
            || match with_report {
                true => report::write_campaign_report(run, &db, out).map(Some),
                false => Ok(None),
            },
        )
    });
    let files = files?;
    let rep = rep
        .with_context(|| format!("cannot write the campaign report into {}", out.display()))?
        .unwrap_or_default();
    Ok((files, rep))
}

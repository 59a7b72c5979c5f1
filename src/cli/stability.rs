//! `rangefit stability FIT.json|GROUP.json [--mach 1.5,2,2.5] [--amplitudes 2,5,10,15]
//! [--up-to DEG] [--samples N] [--seed S] [--compare TABLE.csv] [--out DIR]`: the dynamic
//! stability of a fit (effective damping, ξ, growth, and the limit-cycle answer with its
//! probability) as `<id>.stability.json`, `<id>.stability.csv` and three figures.

use crate::analysis::stability::{AnalysisSettings, QuestionSettings};
use crate::app::stability::{about, load_source, run as analyse, write};
use crate::fit::result::group::Uncertainty;
use crate::input::SettingError;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit stability`.
#[derive(Debug, clap::Args)]
pub struct StabilityArgs {
    /// A fit result (`<id>.fit.json`) or a group fit result (`<group>.group.json`).
    pub fit: PathBuf,
    /// Mach numbers to tabulate, comma-separated (default: 5 points over the fit's Mach span).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub mach: Vec<f64>,
    /// Amplitudes to tabulate, deg, comma-separated (default 2,5,10,15).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub amplitudes: Vec<f64>,
    /// The limit-cycle question's amplitude range (0, DEG] (default: the largest measured α_t
    /// × 1.5; at most 90).
    #[arg(long = "up-to", value_name = "DEG", allow_negative_numbers = true)]
    pub up_to: Option<f64>,
    /// Coefficient samples of the limit-cycle answer.
    #[arg(long, default_value_t = crate::analysis::stability::answer::DEFAULT_SAMPLES)]
    pub samples: usize,
    /// Seed of the coefficient samples (same seed, same answer, whatever the thread count).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// An effective-damping table to compare (CSV `mach,amplitude_deg,cmqs,cmqs_sigma,source`).
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// For a group result: its shared terms as random-effects values with their total σ, which
    /// holds the shot-to-shot scatter (`total`, default), or the joint fit's values with their
    /// statistical σ (`statistical`).
    #[arg(long, default_value = "total")]
    pub uncertainty: Uncertainty,
    /// Analyse the oscillation about the statically stable trim of C_m nearest DEG (0: about
    /// α_t = 0). Default: the stable trim inside the measured α_t range, if the fitted C_m has
    /// one; else α_t = 0.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub about: Option<f64>,
    /// Output folder (default: the folder of the fit result).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Analyse a fit or group result that did not converge (refused otherwise); the output's notes
    /// record it.
    #[arg(long)]
    pub allow_unconverged: bool,
}

/// Run the analysis and write its files.
pub fn run(args: StabilityArgs) -> anyhow::Result<ExitCode> {
    let settings = AnalysisSettings {
        machs: args.mach.clone(),
        amplitudes_deg: args.amplitudes.clone(),
        question: QuestionSettings {
            up_to_deg: args.up_to,
            samples: args.samples,
            seed: args.seed,
        },
    };
    settings
        .validate()
        .map_err(|e: SettingError| anyhow::anyhow!("{}: {}", e.option(), e.message))?;
    let (src, stem) = load_source(&args.fit, args.uncertainty, args.allow_unconverged)?;
    let src = about(src, args.about)
        .map_err(|e| anyhow::anyhow!("--about: {}: {e}", args.fit.display()))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::app::folder_of(&args.fit));
    crate::app::check_writable(&out)?;
    let (result, table) = analyse(&src, &settings, args.compare.as_deref())?;
    let files = write(&src, &result, &table, &stem, &out)?;
    outln!(
        "{} ({}): m D²/2I_y = {:.3}, ρS/4m = {:.4e} /m",
        src.name,
        src.kind,
        result.inertia_factor,
        result.growth_factor_per_m
    );
    if let Some(u) = result.uncertainty {
        outln!("  shared terms: {} (--uncertainty {u})", u.describe());
    }
    if let Some(a) = &result.about {
        outln!(
            "  about the trim α_eq = {:.2}°{} at M {:.3} ({}): amplitudes, ξ and limit cycles are about it",
            a.alpha_eq_deg,
            a.sigma_deg.map_or(String::new(), |s| format!(" ± {s:.2}°")),
            a.mach,
            if a.from == "user" { "--about" } else { "the stable trim the data hold" }
        );
    }
    for n in &result.notes {
        outln!("  note: {n}");
    }
    if let Some(q) = &result.limit_cycle_question {
        outln!(
            "  limit cycles below {:.1}° ({}; {} coefficient samples, seed {}):",
            q.up_to_deg,
            q.range_source(),
            q.samples,
            q.seed
        );
    }
    for &m in &result.machs {
        let answer = result.limit_cycles_answer.iter().find(|a| a.mach == m);
        let lcs: Vec<String> = result
            .limit_cycles
            .iter()
            .filter(|l| l.mach == m)
            .map(|l| {
                format!(
                    "{:.2}° ± {} ({}{})",
                    l.amplitude_deg,
                    l.sigma_deg.map_or("—".into(), |s| format!("{s:.2}°")),
                    if l.stable { "stable" } else { "unstable" },
                    if l.extrapolated { ", extrapolated" } else { "" }
                )
            })
            .collect();
        outln!(
            "  M = {m:.3}: {}",
            answer.map_or("(no answer)", |a| a.statement.as_str())
        );
        outln!(
            "             point estimate: {}",
            if lcs.is_empty() {
                "no zero of ξ in (0, 90°)".to_string()
            } else {
                format!("zeros of ξ at {}", lcs.join(", "))
            }
        );
    }
    if !result.comparison.is_empty() {
        outln!("  compared with {} points:", result.comparison.len());
        for c in &result.comparison {
            if c.outside_mach_range {
                outln!(
                    "    M {:.2}, A {:>5.1}°: table {:+.4}: outside the fit's Mach range {:.2}–{:.2}, not compared",
                    c.mach,
                    c.amplitude_deg,
                    c.cmqs_table,
                    src.mach_range[0],
                    src.mach_range[1]
                );
                continue;
            }
            outln!(
                "    M {:.2}, A {:>5.1}°: table {:+.4}, fit {:+.4} ± {}, difference {:+.4}{}{}",
                c.mach,
                c.amplitude_deg,
                c.cmqs_table,
                c.cmqs_fit,
                c.cmqs_fit_sigma.map_or("—".into(), |s| format!("{s:.4}")),
                c.difference,
                c.difference_sigma
                    .map_or(String::new(), |z| format!(" ({z:+.2}σ)")),
                if c.extrapolated { ", extrapolated" } else { "" }
            );
        }
    }
    outln!("  wrote {}", files.json.display());
    outln!("  wrote {}", files.csv.display());
    for f in &files.figures {
        outln!("  wrote {}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}

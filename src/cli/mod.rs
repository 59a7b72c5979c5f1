//! Command-line arguments and dispatch. Each subcommand lives in its own file and turns raw
//! arguments into resolved library objects before any computation.

use clap::{Parser, Subcommand};
use std::io::Write as _;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// `println!` for the commands: once standard output is closed (`rangefit … | head`, or `less`
/// quit early) it stops printing instead of panicking, so the command goes on, writes its files
/// and exits as usual.
macro_rules! outln {
    ($($arg:tt)*) => { $crate::cli::print_line($crate::cli::Stream::Out, format_args!($($arg)*)) };
}

/// `eprintln!` for the commands, closed-stream safe as [`outln!`].
macro_rules! errln {
    ($($arg:tt)*) => { $crate::cli::print_line($crate::cli::Stream::Err, format_args!($($arg)*)) };
}

pub mod campaign;
pub mod check;
pub mod estimate;
pub mod fit;
pub mod flight;
pub mod plan;
pub mod report;
pub mod simulate;
pub mod stability;

/// rangefit: ballistic-range trajectory reconstruction and aerodynamic parameter identification.
#[derive(Debug, Parser)]
#[command(name = "rangefit", version, about, long_about = None)]
pub struct Args {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate shot files and print a summary of each.
    Check(check::CheckArgs),
    /// Simulate a shot from a spec (truth + seeded noise) and write shot files.
    Simulate(simulate::SimulateArgs),
    /// Fit a shot: identify the aerodynamic terms and the initial state.
    Fit(fit::FitArgs),
    /// Write the report (PNG figures + PDF) of a fit already made.
    Report(report::ReportArgs),
    /// Predict the σ of every term for planned shots (test planning) before firing them.
    Plan(plan::PlanArgs),
    /// Fit every shot of a campaign in parallel, then its groups; write summaries and a report.
    Campaign(campaign::CampaignArgs),
    /// Dynamic stability of a fit: effective damping, ξ, growth, limit cycles (JSON, CSV, figures).
    Stability(stability::StabilityArgs),
    /// Fly the full-scale vehicle through its entry with the range's aerodynamics: the oscillation
    /// amplitude along the flight and at the stop, with its distribution (JSON, CSV, figures, PDF).
    Flight(flight::FlightArgs),
    /// The slender-body estimate of a body of revolution (C_Nα, C_mα, C_mq, C_mα̇) from its radius
    /// profile and CG, beside a fit or written as a [priors] block.
    Estimate(estimate::EstimateArgs),
}

/// Run a parsed command line; the exit code says whether everything succeeded.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    match args.command {
        Command::Check(a) => check::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Report(a) => report::run(a),
        Command::Campaign(a) => campaign::run(a),
        Command::Stability(a) => stability::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Flight(a) => flight::run(a),
        Command::Estimate(a) => estimate::run(a),
    }
}

/// Exit status of a command that could not write its output (a read-only or full folder): its own
/// status, distinct from 2 (bad input) and 1 (a fit that did not converge).
pub const EXIT_OUTPUT: u8 = 3;

pub use crate::app::{check_writable, output_error, OutputError};

/// Which standard stream a line goes to.
#[derive(Debug, Clone, Copy)]
pub enum Stream {
    /// Standard output: results and the files written.
    Out,
    /// Standard error: warnings, failures, progress.
    Err,
}

/// Set once a write to standard output failed (its reader has gone): nothing more is printed there.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);
/// The same for standard error.
static STDERR_CLOSED: AtomicBool = AtomicBool::new(false);

/// Print one line to `stream`; after the first failed write (a closed pipe, a full disk behind a
/// redirect) that stream is left alone for the rest of the run. Printing is never a reason to
/// stop: the files a command writes do not depend on anyone reading its terminal output.
pub fn print_line(stream: Stream, args: std::fmt::Arguments<'_>) {
    let closed = match stream {
        Stream::Out => &STDOUT_CLOSED,
        Stream::Err => &STDERR_CLOSED,
    };
    if closed.load(Ordering::Relaxed) {
        return;
    }
    let written = match stream {
        Stream::Out => {
            let mut out = std::io::stdout().lock();
            writeln!(out, "{args}").and_then(|()| out.flush())
        }
        Stream::Err => writeln!(std::io::stderr().lock(), "{args}"),
    };
    if written.is_err() {
        closed.store(true, Ordering::Relaxed);
    }
}

/// The line after a command that writes three files and its figures (`plan`, `flight`): the
/// three, then how many figures follow them in `files`.
pub fn print_written(files: &[std::path::PathBuf]) {
    if let [a, b, c, figures @ ..] = files {
        outln!(
            "wrote {}, {}, {} and {} figures",
            a.display(),
            b.display(),
            c.display(),
            figures.len()
        );
    }
}

/// A whole-number argument (`--monte-carlo N`, `--jobs N`, `--seed S`) read in words: clap alone
/// takes `-5` for an unknown flag and suggests `-- -5`, and says `invalid digit` for `2.5`.
/// The argument needs `allow_negative_numbers = true` so a negative value reaches this parser.
pub fn whole_number(text: &str) -> Result<u64, String> {
    let t = text.trim();
    match t.parse::<u64>() {
        Ok(n) => Ok(n),
        Err(_) if t.parse::<f64>().is_ok_and(|v| v < 0.0) => {
            Err(format!("expected a whole number ≥ 0, found {t} (negative)"))
        }
        Err(_) => Err(format!("expected a whole number ≥ 0, found \"{t}\"")),
    }
}

/// [`whole_number`] as a `usize` (a count).
pub fn count(text: &str) -> Result<usize, String> {
    let n = whole_number(text)?;
    usize::try_from(n).map_err(|_| format!("expected a count, found {n} (too large)"))
}

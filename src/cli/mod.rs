//! Command-line arguments and dispatch. Each subcommand lives in its own file and turns raw
//! arguments into resolved library objects before any computation.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod campaign;
pub mod check;
pub mod fit;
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
    }
}

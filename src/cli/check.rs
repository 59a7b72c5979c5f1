//! `rangefit check SHOT.toml… [--config FIT.toml]`: every check `rangefit fit` makes of its
//! inputs, without fitting.

use crate::fit::studies::select::load_config;
use crate::fit::{check_inputs, FitConfig};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Shot files to validate.
    #[arg(required = true)]
    pub shots: Vec<PathBuf>,
    /// The fit configuration the shots are to be fitted with (checked too); default: the model
    /// `rangefit fit` uses without one.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Validate each shot as `rangefit fit` would (the files, then whether the fit can be set up with
/// the configuration) and print its summary; exit 1 when any is invalid, 2 for a bad configuration.
pub fn run(args: CheckArgs) -> anyhow::Result<ExitCode> {
    let config = match &args.config {
        Some(p) => load_config(p)?.0,
        None => FitConfig::default(),
    };
    let with = match &args.config {
        Some(p) => format!("the configuration {}", p.display()),
        None => "the default configuration (CA.a0, CN.a1, Cm.a1, Cmqs.a0; give --config to check against yours)".to_string(),
    };
    let mut bad = 0;
    for path in &args.shots {
        match crate::input::load_shot(path) {
            Ok(shot) => {
                outln!("{}", crate::input::summary::check_summary(&shot));
                match check_inputs(&shot, &config) {
                    Ok(()) => outln!("fit: can be set up with {with}"),
                    Err(e) => {
                        bad += 1;
                        errln!("invalid: {e}");
                        errln!("  (checked with {with})");
                    }
                }
            }
            Err(e) => {
                bad += 1;
                errln!("invalid: {e}");
            }
        }
    }
    if bad > 0 {
        errln!("{bad} of {} shot file(s) invalid", args.shots.len());
        Ok(ExitCode::from(1))
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

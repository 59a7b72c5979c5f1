//! `rangefit check SHOT.toml…`

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Shot files to validate.
    #[arg(required = true)]
    pub shots: Vec<PathBuf>,
}

/// Validate each shot and print its summary; non-zero exit when any is invalid.
pub fn run(args: CheckArgs) -> anyhow::Result<ExitCode> {
    let mut bad = 0;
    for path in &args.shots {
        match crate::input::load_shot(path) {
            Ok(shot) => println!("{}", crate::input::summary::check_summary(&shot)),
            Err(e) => {
                bad += 1;
                eprintln!("invalid: {e}");
            }
        }
    }
    if bad > 0 {
        eprintln!("{bad} of {} shot file(s) invalid", args.shots.len());
        Ok(ExitCode::from(1))
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

//! `rangefit` command line: a thin layer over the library (see `rangefit --help`).

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = rangefit::cli::Args::parse();
    match rangefit::cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

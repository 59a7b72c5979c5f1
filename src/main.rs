//! `rangefit` command line: a thin layer over the library (see `rangefit --help`).

use clap::Parser;
use std::io::Write as _;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = rangefit::cli::Args::parse();
    match rangefit::cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            // Not `eprintln!`: it panics when standard error is closed.
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            ExitCode::from(2)
        }
    }
}

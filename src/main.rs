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
            match e.downcast_ref::<rangefit::cli::OutputError>() {
                Some(_) => ExitCode::from(rangefit::cli::EXIT_OUTPUT),
                None => ExitCode::from(2),
            }
        }
    }
}

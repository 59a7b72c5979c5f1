//! The use cases: one module per command, between the products (`fit`, `analysis`, `flight`,
//! `plan`, `campaign`, `report`) and the front ends (`cli`, the Python package). Each loads and
//! checks its inputs, runs, and writes its products; the command line parses arguments and prints,
//! Python converts types, and neither holds a rule of its own.

pub mod campaign;
pub mod flight;
pub mod plan;
pub mod report;
pub mod result_file;
pub mod stability;

use crate::input::SettingError;
use std::path::{Path, PathBuf};

/// The worker threads of a command: `jobs` of them (`None`: one per core); 0 is an error naming
/// the setting.
pub fn thread_pool(jobs: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    if jobs == Some(0) {
        return Err(SettingError::new("jobs", "expected a number ≥ 1, found 0").into());
    }
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(j) = jobs {
        pool = pool.num_threads(j);
    }
    pool.build()
        .map_err(|e| anyhow::anyhow!("cannot start the worker threads: {e}"))
}

/// The folder a command writes beside its input result when no output folder is given.
pub fn folder_of(path: &Path) -> PathBuf {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// An output file or folder that could not be written (the command line's exit status 3); one message, naming the
/// path and the system's reason.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {message}", path.display())]
pub struct OutputError {
    /// The file or folder.
    pub path: std::path::PathBuf,
    /// The system's reason.
    pub message: String,
}

/// The [`OutputError`] of writing `path`.
pub fn output_error(path: &std::path::Path, e: &std::io::Error) -> anyhow::Error {
    anyhow::Error::new(OutputError {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Create the output folder `dir` and check that a file can be written in it, before any work
/// is done: a read-only folder fails here, not after the fitting.
pub fn check_writable(dir: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| output_error(dir, &e))?;
    let probe = crate::output::temp_sibling(&dir.join("write-check"));
    std::fs::write(&probe, b"").map_err(|e| output_error(dir, &e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

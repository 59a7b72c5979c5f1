//! The use cases: one module per command, between the products (`fit`, `analysis`, `flight`,
//! `plan`, `campaign`, `report`) and the front ends (`cli`, the Python package). Each loads and
//! checks its inputs, runs, and writes its products; the command line parses arguments and prints,
//! Python converts types, and neither holds a rule of its own.

pub mod campaign;
pub mod fit;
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

/// A command's products written into `out` (created): its data files (`(name, bytes)`, each
/// written atomically), then its figures and its PDF `pdf_name` by their writers (errors named
/// `what figure`, `what PDF`); returns the data files, the PDF, then the figures. Used by
/// `plan` and `flight`.
pub fn write_products<F, P>(
    out: &Path,
    what: &str,
    data: &[(&str, Vec<u8>)],
    figures: F,
    pdf_name: &str,
    pdf: P,
) -> anyhow::Result<Vec<PathBuf>>
where
    F: FnOnce(&Path) -> Result<Vec<PathBuf>, String>,
    P: FnOnce(&Path) -> Result<(), String>,
{
    use anyhow::Context as _;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut files = Vec::with_capacity(data.len() + 1);
    for (name, bytes) in data {
        let path = out.join(name);
        crate::output::write_atomic(&path, bytes)
            .with_context(|| format!("cannot write {}", path.display()))?;
        files.push(path);
    }
    let figs = figures(out).map_err(|e| anyhow::anyhow!("{what} figure: {e}"))?;
    let pdf_path = out.join(pdf_name);
    pdf(&pdf_path).map_err(|e| anyhow::anyhow!("{what} PDF: {e}"))?;
    files.push(pdf_path);
    files.extend(figs);
    Ok(files)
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

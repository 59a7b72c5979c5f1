//! `rangefit._rangefit`: the Rust side of the Python package `rangefit` (docs/python.md).
//!
//! A thin layer over the library, as `src/cli/` is: each function turns its arguments into the
//! library's resolved objects, runs the library with the GIL released (`Python::detach`), and
//! hands back results as the same JSON the CLI writes (`serde_json::to_string_pretty`), which the
//! pure-Python layer (`python/rangefit/__init__.py`) parses and dresses in numpy arrays. Every
//! error becomes `rangefit.RangefitError` (a `ValueError`) with the file, line and field of the
//! library's [`InputError`] when the error carries one.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rangefit::analysis::stability::result::StabilitySource;
use rangefit::analysis::stability::{analyse, AnalysisSettings, QuestionSettings};
use rangefit::campaign::{outputs, run_campaign};
use rangefit::campaign::{Campaign, RunOptions, Silent};
use rangefit::fit::config::{ConfigError, FitConfigFile};
use rangefit::fit::studies::select::load_config;
use rangefit::fit::{fit_shot, FitConfig, FitResult};
use rangefit::input::InputError;
use std::error::Error as StdError;
use std::path::{Path, PathBuf};
use std::sync::Arc;

create_exception!(
    _rangefit,
    RangefitError,
    PyValueError,
    "An error of rangefit: bad input or setup. `file`, `line` and `field` say where, when known (else None)."
);

/// Where an error is, from the first [`InputError`] or [`ConfigError`] in its source chain.
#[derive(Default)]
struct Location {
    file: Option<String>,
    line: Option<usize>,
    field: Option<String>,
}

/// The error an `#[error(transparent)]` wrapper holds: `source()` skips it, so it is looked for
/// by type.
fn unwrap_transparent<'a>(x: &'a (dyn StdError + 'static)) -> &'a (dyn StdError + 'static) {
    use rangefit::campaign::CampaignError;
    use rangefit::plan::PlanError;
    use rangefit::simulate::error::SynthError;
    if let Some(rangefit::campaign::run::RunError::Campaign(c)) =
        x.downcast_ref::<rangefit::campaign::run::RunError>()
    {
        return unwrap_transparent(c);
    }
    if let Some(c) = x.downcast_ref::<CampaignError>() {
        return match c {
            CampaignError::Input(e) => e,
            CampaignError::Config(e) => e,
        };
    }
    if let Some(SynthError::Input(e)) = x.downcast_ref::<SynthError>() {
        return e;
    }
    if let Some(PlanError::Input(e)) = x.downcast_ref::<PlanError>() {
        return e;
    }
    x
}

fn locate(e: &(dyn StdError + 'static)) -> Location {
    let mut cur: Option<&(dyn StdError + 'static)> = Some(e);
    while let Some(x) = cur {
        let x = unwrap_transparent(x);
        if let Some(ie) = x.downcast_ref::<InputError>() {
            let file = Some(ie.path().display().to_string());
            let (line, field) = match ie {
                InputError::NotUtf8 { line, .. }
                | InputError::Toml { line, .. }
                | InputError::Line { line, .. } => (Some(*line), None),
                InputError::Cell { line, column, .. } => (Some(*line), Some(column.clone())),
                InputError::Field { field, .. } => (None, Some(field.clone())),
                InputError::FacilityNotFound { .. } => (None, Some("facility".to_string())),
                InputError::Io { .. } => (None, None),
            };
            return Location { file, line, field };
        }
        if let Some(ce) = x.downcast_ref::<ConfigError>() {
            return Location {
                file: Some(ce.path.display().to_string()),
                ..Location::default()
            };
        }
        cur = x.source();
    }
    Location::default()
}

/// A `RangefitError` with the message `message` and the attributes of `loc`.
fn raise(py: Python<'_>, message: String, loc: Location) -> PyErr {
    let err = RangefitError::new_err(message.clone());
    let value = err.value(py);
    let set = || -> PyResult<()> {
        value.setattr("message", message)?;
        value.setattr("file", loc.file)?;
        value.setattr("line", loc.line)?;
        value.setattr("field", loc.field)?;
        Ok(())
    };
    match set() {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// A library error as a `RangefitError`, located.
fn to_py(py: Python<'_>, e: &(dyn StdError + 'static)) -> PyErr {
    raise(py, e.to_string(), locate(e))
}

/// A library error about `file` as a `RangefitError`: located by its source chain, else in `file`
/// (a fit's errors name the shot in their message, not as an input error).
fn to_py_in(py: Python<'_>, e: &(dyn StdError + 'static), file: &Path) -> PyErr {
    let mut loc = locate(e);
    if loc.file.is_none() {
        loc.file = Some(file.display().to_string());
    }
    raise(py, e.to_string(), loc)
}

/// A `RangefitError` with no location (an argument of the Python call).
fn plain(py: Python<'_>, message: impl Into<String>) -> PyErr {
    raise(py, message.into(), Location::default())
}

fn json<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<String> {
    serde_json::to_string_pretty(v).map_err(|e| plain(py, format!("cannot write JSON: {e}")))
}

// ---------------------------------------------------------------------------------------------
// Shot

/// A loaded, validated shot (`load_shot`).
#[pyclass(frozen, name = "Shot", module = "rangefit._rangefit")]
struct PyShot {
    inner: Arc<rangefit::input::Shot>,
}

#[pymethods]
impl PyShot {
    /// Shot id.
    #[getter]
    fn id(&self) -> String {
        self.inner.id.clone()
    }
    /// The shot file, as given.
    #[getter]
    fn path(&self) -> String {
        self.inner.path.display().to_string()
    }
    /// The measurement table file.
    #[getter]
    fn table_path(&self) -> String {
        self.inner.table_path.display().to_string()
    }
    /// Facility name.
    #[getter]
    fn facility(&self) -> String {
        self.inner.facility.name.clone()
    }
    /// Non-fatal findings of the loader.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }
    /// Station id of each observation, in time order.
    #[getter]
    fn station(&self) -> Vec<String> {
        self.inner
            .observations
            .iter()
            .map(|o| o.station.clone())
            .collect()
    }
    /// 1-based line of each observation in the table file.
    #[getter]
    fn line(&self) -> Vec<usize> {
        self.inner.observations.iter().map(|o| o.line).collect()
    }
    /// Station times, s.
    #[getter]
    fn t_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.inner.observations.iter().map(|o| o.t_s).collect();
        PyArray1::from_vec(py, v)
    }
    /// Measured values, (n, 6): x, y, z (m), pitch, yaw, roll (rad); NaN where not measured.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let obs = &self.inner.observations;
        let v: Vec<f64> = obs
            .iter()
            .flat_map(|o| o.values.iter().map(|x| x.unwrap_or(f64::NAN)))
            .collect();
        PyArray1::from_vec(py, v).reshape([obs.len(), 6])
    }
    /// Resolved 1-σ of each cell, (n, 6), m and rad.
    #[getter]
    fn sigma<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let obs = &self.inner.observations;
        let v: Vec<f64> = obs.iter().flat_map(|o| o.sigma).collect();
        PyArray1::from_vec(py, v).reshape([obs.len(), 6])
    }
    /// The model's mass and inertia, as a JSON object.
    fn body_json(&self, py: Python<'_>) -> PyResult<String> {
        json(py, &self.inner.body)
    }
    /// The still air of the test, as a JSON object.
    fn atmosphere_json(&self, py: Python<'_>) -> PyResult<String> {
        json(py, &self.inner.atmosphere)
    }
}

/// Load and validate a shot file (`<id>.toml` with its table).
#[pyfunction]
fn load_shot(py: Python<'_>, path: PathBuf) -> PyResult<PyShot> {
    let shot = py
        .detach(|| rangefit::input::load_shot(&path))
        .map_err(|e| to_py(py, &e))?;
    Ok(PyShot {
        inner: Arc::new(shot),
    })
}

// ---------------------------------------------------------------------------------------------
// FitConfig

/// A resolved fit configuration.
#[pyclass(frozen, name = "FitConfig", module = "rangefit._rangefit")]
#[derive(Clone)]
struct PyFitConfig {
    inner: Arc<FitConfig>,
}

#[pymethods]
impl PyFitConfig {
    /// The default model: `CA.a0, CN.a1, Cm.a1, Cmqs.a0`.
    #[staticmethod]
    fn default() -> Self {
        PyFitConfig {
            inner: Arc::new(FitConfig::default()),
        }
    }
    /// Read a fit configuration file (as `rangefit fit --config`; a `[select]` table is ignored,
    /// as the CLI does without `--select`).
    #[staticmethod]
    fn from_path(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let (config, _select) = load_config(&path).map_err(|e| to_py(py, &e))?;
        Ok(PyFitConfig {
            inner: Arc::new(config),
        })
    }
    /// Parse a fit configuration from TOML text; `name` stands for the file in errors.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, name: &str) -> PyResult<Self> {
        let path = Path::new(name);
        let file: FitConfigFile =
            toml::from_str(text).map_err(|e| to_py(py, &InputError::toml(path, text, &e)))?;
        let config = FitConfig::from_file(file, path).map_err(|e| to_py(py, &e))?;
        Ok(PyFitConfig {
            inner: Arc::new(config),
        })
    }
    /// Parse a fit configuration from JSON text with the fields of the TOML file.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<arguments>"))]
    fn from_json(py: Python<'_>, text: &str, name: &str) -> PyResult<Self> {
        let path = Path::new(name);
        let file: FitConfigFile = serde_json::from_str(text).map_err(|e| {
            plain(
                py,
                format!(
                    "{name}: {}",
                    rangefit::input::error::plain_words(&e.to_string())
                ),
            )
        })?;
        let config = FitConfig::from_file(file, path).map_err(|e| to_py(py, &e))?;
        Ok(PyFitConfig {
            inner: Arc::new(config),
        })
    }
    /// Keys of the free terms, e.g. `["CA.a0", "CN.a1", …]`.
    #[getter]
    fn free_terms(&self) -> Vec<String> {
        self.inner.free.iter().map(|k| k.key()).collect()
    }
    /// Held terms and their values.
    #[getter]
    fn fixed_terms(&self) -> Vec<(String, f64)> {
        self.inner
            .fixed
            .iter()
            .map(|(k, v)| (k.key(), *v))
            .collect()
    }
    /// Reference Mach (None: the shot's mean Mach).
    #[getter]
    fn mach_ref(&self) -> Option<f64> {
        self.inner.mach_ref
    }
    fn __repr__(&self) -> String {
        format!("FitConfig(free_terms={:?})", self.free_terms())
    }
}

// ---------------------------------------------------------------------------------------------
// FitResult

/// The result of a fit; `to_json()` is the CLI's `<id>.fit.json`.
#[pyclass(frozen, name = "FitResult", module = "rangefit._rangefit")]
struct PyFitResult {
    inner: Arc<FitResult>,
    /// The shot fitted (for the report), when known.
    shot: Option<Arc<rangefit::input::Shot>>,
    /// The result file it was read from (the report looks for its shot beside it).
    file: Option<PathBuf>,
}

#[pymethods]
impl PyFitResult {
    /// The result as the CLI writes it (`serde_json::to_string_pretty`).
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        json(py, &*self.inner)
    }
    /// Shot id.
    #[getter]
    fn shot_id(&self) -> String {
        self.inner.shot.clone()
    }
    /// Status as the CLI prints it (`converged`, …).
    #[getter]
    fn status(&self) -> String {
        self.inner.status.to_string()
    }
    /// Whether the status is a success.
    #[getter]
    fn converged(&self) -> bool {
        self.inner.status.is_success()
    }
    /// Reduced χ².
    #[getter]
    fn reduced_chi2(&self) -> f64 {
        self.inner.reduced_chi2
    }
    /// Read a fit result file (`<id>.fit.json`).
    #[staticmethod]
    fn from_path(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let text = rangefit::input::error::read_text(&path).map_err(|e| to_py(py, &e))?;
        let fit: FitResult = serde_json::from_str(&text).map_err(|e| {
            raise(
                py,
                format!(
                    "{}: line {}: {}; expected a fit result (<id>.fit.json)",
                    path.display(),
                    e.line(),
                    rangefit::input::error::plain_words(&e.to_string())
                ),
                Location {
                    file: Some(path.display().to_string()),
                    line: Some(e.line()),
                    field: None,
                },
            )
        })?;
        Ok(PyFitResult {
            inner: Arc::new(fit),
            shot: None,
            file: Some(path),
        })
    }
}

/// Fit one shot as `rangefit fit` does (the fit, then, with `whiteness`, the residual whiteness
/// test), with the GIL released.
#[pyfunction]
#[pyo3(signature = (shot, config = None, whiteness = true))]
fn fit(
    py: Python<'_>,
    shot: &PyShot,
    config: Option<&PyFitConfig>,
    whiteness: bool,
) -> PyResult<PyFitResult> {
    let s = Arc::clone(&shot.inner);
    let config = config.map_or_else(|| Arc::new(FitConfig::default()), |c| Arc::clone(&c.inner));
    use rangefit::app::fit::{fit_job, FitJob, JobError};
    let job = FitJob {
        config: &config,
        select: None,
        whiteness,
        monte_carlo: None,
    };
    let f = match py.detach(|| fit_job(&s, &job, &|| {})) {
        Ok(o) => o.fit,
        Err(JobError::Fit(e)) => return Err(to_py_in(py, &e, &shot.inner.path)),
        Err(e) => return Err(plain(py, e.to_string())),
    };
    Ok(PyFitResult {
        inner: Arc::new(f),
        shot: Some(Arc::clone(&shot.inner)),
        file: None,
    })
}

/// Wall time of each of `n` fits of `shot` timed inside Rust (`fit_shot` alone, as criterion's
/// `fit_shot` benchmark), with the GIL released: the in-process baseline of
/// `python/bench/overhead.py`, same build and same process as the Python calls it is compared with.
#[pyfunction]
fn _fit_times_s(py: Python<'_>, shot: &PyShot, config: &PyFitConfig, n: usize) -> Vec<f64> {
    let (s, c) = (Arc::clone(&shot.inner), Arc::clone(&config.inner));
    py.detach(|| {
        (0..n)
            .map(|_| {
                let t0 = std::time::Instant::now();
                let r = fit_shot(&s, &c);
                let dt = t0.elapsed().as_secs_f64();
                drop(r);
                dt
            })
            .collect()
    })
}

/// Write the shot report (PNG figures and PDF) of a fit into `out`; returns the files written.
/// The shot is `shot`, else the one fitted, else the result's `shot_file` (as recorded, else
/// beside the result file it was read from, as `rangefit report` finds it).
#[pyfunction]
#[pyo3(signature = (result, out, shot = None))]
fn report(
    py: Python<'_>,
    result: &PyFitResult,
    out: PathBuf,
    shot: Option<&PyShot>,
) -> PyResult<Vec<String>> {
    let s = match (shot, &result.shot) {
        (Some(s), _) => Arc::clone(&s.inner),
        (None, Some(s)) => Arc::clone(s),
        (None, None) => Arc::new(
            py.detach(|| {
                rangefit::app::report::shot_of(&result.inner, result.file.as_deref(), None)
            })
            .map_err(|e| plain(py, format!("{e:#}")))?,
        ),
    };
    rangefit::app::report::check_shot(&s, &result.inner)
        .map_err(|e| plain(py, format!("{e:#}")))?;
    let fit = Arc::clone(&result.inner);
    let files = py
        .detach(|| rangefit::report::write_shot_report(&fit, &s, &out))
        .map_err(|e| to_py(py, &e))?;
    let mut v: Vec<String> = files
        .figures
        .iter()
        .map(|f| f.path.display().to_string())
        .collect();
    v.push(files.pdf.display().to_string());
    Ok(v)
}

// ---------------------------------------------------------------------------------------------
// simulate, plan, stability, campaign

/// Simulate a shot from a spec into `out` (seed: overrides the spec's); returns the shot file
/// written.
#[pyfunction]
#[pyo3(signature = (spec, out, seed = None))]
fn simulate(py: Python<'_>, spec: PathBuf, out: PathBuf, seed: Option<u64>) -> PyResult<String> {
    use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
    let written = py
        .detach(|| {
            let mut spec = load_spec(&spec)?;
            if let Some(seed) = seed {
                spec.seed = seed;
            }
            let facility = resolve_facility(&spec)?;
            let shot = simulate_shot(&spec, &facility)?;
            rangefit::simulate::write::write_shot(&shot, &spec, &facility, &out)
        })
        .map_err(|e| to_py(py, &e))?;
    Ok(written.shot.display().to_string())
}

/// Evaluate a plan file; returns `plan.json` as text, and writes `plan.json`, `plan.csv`, the
/// figures and `plan.pdf` into `out` when given.
#[pyfunction]
#[pyo3(signature = (path, out = None))]
fn plan(py: Python<'_>, path: PathBuf, out: Option<PathBuf>) -> PyResult<String> {
    let p = rangefit::plan::load_plan(&path).map_err(|e| to_py(py, &e))?;
    let result = py
        .detach(|| rangefit::plan::evaluate(&p, &|_| {}))
        .map_err(|e| to_py(py, &e))?;
    let text = json(py, &result)?;
    if let Some(out) = out {
        py.detach(|| rangefit::app::plan::write_outputs(&result, &out))
            .map_err(|e| plain(py, format!("{e:#}")))?;
    }
    Ok(text)
}

/// The arguments of an analysis, checked by the library as the CLI's are; empty
/// `mach`/`amplitudes` take the CLI's defaults.
fn analysis_settings(
    py: Python<'_>,
    mach: Vec<f64>,
    amplitudes: Vec<f64>,
    up_to: Option<f64>,
    samples: usize,
    seed: u64,
) -> PyResult<AnalysisSettings> {
    let settings = AnalysisSettings {
        machs: mach,
        amplitudes_deg: amplitudes,
        question: QuestionSettings {
            up_to_deg: up_to,
            samples,
            seed,
        },
    };
    settings.validate().map_err(|e| setting(py, &e))?;
    Ok(settings)
}

/// A setting out of its range, as a RangefitError naming the argument.
fn setting(py: Python<'_>, e: &rangefit::input::SettingError) -> PyErr {
    raise(
        py,
        e.to_string(),
        Location {
            field: Some(e.field.to_string()),
            ..Location::default()
        },
    )
}

/// The dynamic stability of a fit (as `rangefit stability`): returns `<id>.stability.json` as
/// text. Empty `mach`/`amplitudes` take the CLI's defaults.
#[pyfunction]
#[pyo3(signature = (result, mach, amplitudes, up_to = None, samples = 4000, seed = 0, about = None, allow_unconverged = false))]
#[allow(clippy::too_many_arguments)]
fn stability(
    py: Python<'_>,
    result: &PyFitResult,
    mach: Vec<f64>,
    amplitudes: Vec<f64>,
    up_to: Option<f64>,
    samples: usize,
    seed: u64,
    about: Option<f64>,
    allow_unconverged: bool,
) -> PyResult<String> {
    let settings = analysis_settings(py, mach, amplitudes, up_to, samples, seed)?;
    let src = rangefit::app::stability::source_of_fit(&result.inner, allow_unconverged)
        .map_err(|e| plain(py, format!("{e:#}")))?;
    let src = about_source(py, src, about, None)?;
    let r = py.detach(|| analyse(&src, &settings));
    json(py, &r)
}

/// The source about the trim nearest `about` deg (`--about`), or as it is.
fn about_source(
    py: Python<'_>,
    src: StabilitySource,
    about: Option<f64>,
    file: Option<String>,
) -> PyResult<StabilitySource> {
    match about {
        None => Ok(src),
        Some(deg) => src.about_deg(deg).map_err(|e| {
            raise(
                py,
                format!("about: {e}"),
                Location {
                    file,
                    field: Some("about".into()),
                    ..Location::default()
                },
            )
        }),
    }
}

/// The dynamic stability of a result file, a fit's or a group's (as `rangefit stability FILE
/// --uncertainty U`): returns the `.stability.json` as text.
#[pyfunction]
#[pyo3(signature = (path, mach, amplitudes, up_to = None, samples = 4000, seed = 0, uncertainty = "total", about = None, allow_unconverged = false))]
#[allow(clippy::too_many_arguments)]
fn stability_file(
    py: Python<'_>,
    path: PathBuf,
    mach: Vec<f64>,
    amplitudes: Vec<f64>,
    up_to: Option<f64>,
    samples: usize,
    seed: u64,
    uncertainty: &str,
    about: Option<f64>,
    allow_unconverged: bool,
) -> PyResult<String> {
    let uncertainty: rangefit::fit::result::group::Uncertainty =
        uncertainty.parse().map_err(|e: String| {
            raise(
                py,
                format!("uncertainty: {e}"),
                Location {
                    field: Some("uncertainty".into()),
                    ..Location::default()
                },
            )
        })?;
    let settings = analysis_settings(py, mach, amplitudes, up_to, samples, seed)?;
    let (src, _stem) = rangefit::app::stability::load_source(&path, uncertainty, allow_unconverged)
        .map_err(|e| {
            raise(
                py,
                format!("{e:#}"),
                Location {
                    file: Some(path.display().to_string()),
                    ..Location::default()
                },
            )
        })?;
    let src = about_source(py, src, about, Some(path.display().to_string()))?;
    let r = py.detach(|| analyse(&src, &settings));
    json(py, &r)
}

/// A campaign run: the fits of its shots and groups.
#[pyclass(frozen, name = "CampaignRun", module = "rangefit._rangefit")]
struct PyCampaignRun {
    /// The shot fits, in path order (shots that could not be fitted are absent).
    #[pyo3(get)]
    fits: Vec<Py<PyFitResult>>,
    /// Each group fit as `<group>.group.json` text.
    #[pyo3(get)]
    groups: Vec<String>,
    /// One line per shot or group that did not succeed.
    #[pyo3(get)]
    failures: Vec<String>,
    /// Campaign-level warnings.
    #[pyo3(get)]
    warnings: Vec<String>,
    /// `summary.json` as text.
    #[pyo3(get)]
    summary: String,
    /// The files written (data files and report), when an output folder was given.
    #[pyo3(get)]
    files: Vec<String>,
}

/// Run a campaign file on `jobs` threads (None: all cores) with the GIL released; with `out`,
/// write its data files (and with `report`, its report) there, as `rangefit campaign` does.
#[pyfunction]
#[pyo3(signature = (path, out = None, jobs = None, report = true))]
fn campaign(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    report: bool,
) -> PyResult<PyCampaignRun> {
    let c = Campaign::load(&path).map_err(|e| to_py(py, &e))?;
    let options = match jobs {
        Some(0) => {
            let e = rangefit::input::SettingError::new("jobs", "expected a number ≥ 1, found 0");
            return Err(setting(py, &e));
        }
        Some(jobs) => RunOptions { jobs },
        None => RunOptions::default(),
    };
    let run = py
        .detach(|| run_campaign(&c, options, &Silent))
        .map_err(|e| to_py(py, &e))?;
    let mut files = Vec::new();
    if let Some(out) = &out {
        let (data, rep) = py
            .detach(|| rangefit::app::campaign::write_files(&run, &c, out, options.jobs, report))
            .map_err(|e| plain(py, format!("{e:#}")))?;
        files = data
            .iter()
            .chain(&rep)
            .map(|p| p.display().to_string())
            .collect();
    }
    let mut fits = Vec::new();
    for s in &run.shots {
        if let Some(f) = &s.fit {
            let r = PyFitResult {
                inner: Arc::new(f.clone()),
                shot: s.shot.clone().map(Arc::new),
                file: None,
            };
            fits.push(Py::new(py, r)?);
        }
    }
    let groups = run
        .groups
        .iter()
        .filter_map(|g| g.result.as_ref())
        .map(|g| json(py, g))
        .collect::<PyResult<Vec<String>>>()?;
    Ok(PyCampaignRun {
        fits,
        groups,
        failures: run.failures(),
        warnings: run.warnings.clone(),
        summary: json(py, &outputs::summary_file(&run))?,
        files,
    })
}

/// Fly a flight file (as `rangefit flight`) on `jobs` threads (None: all cores) with the GIL
/// released; returns `flight.json` as text, and writes the flight's files into `out` when given.
#[pyfunction]
#[pyo3(signature = (path, out = None, samples = 0, seed = 0, jobs = None, allow_unconverged = false))]
fn flight(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    samples: usize,
    seed: u64,
    jobs: Option<usize>,
    allow_unconverged: bool,
) -> PyResult<String> {
    use rangefit::app::flight::{fly, load_case, write_outputs, CaseError};
    let settings = rangefit::flight::FlightSettings { samples, seed };
    settings.validate().map_err(|e| setting(py, &e))?;
    if jobs == Some(0) {
        let e = rangefit::input::SettingError::new("jobs", "expected a number ≥ 1, found 0");
        return Err(setting(py, &e));
    }
    let case = load_case(&path, samples, allow_unconverged).map_err(|e| match &e {
        CaseError::File(ie) => to_py(py, ie),
        CaseError::Aero { path, field, .. } => raise(
            py,
            e.to_string(),
            Location {
                file: Some(path.display().to_string()),
                line: None,
                field: Some(field.to_string()),
            },
        ),
    })?;
    let at = |m: String| {
        raise(
            py,
            m,
            Location {
                file: Some(path.display().to_string()),
                ..Location::default()
            },
        )
    };
    let result = py
        .detach(|| fly(&case, &settings, jobs, &|| {}))
        .map_err(|e| at(format!("{e:#}")))?
        .map_err(|e| at(format!("{}: {e}", path.display())))?;
    if let Some(out) = &out {
        py.detach(|| write_outputs(&result, out))
            .map_err(|e| plain(py, format!("{e:#}")))?;
    }
    json(py, &result)
}

/// The Rust side of the `rangefit` package.
#[pymodule]
fn _rangefit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("RangefitError", m.py().get_type::<RangefitError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyShot>()?;
    m.add_class::<PyFitConfig>()?;
    m.add_class::<PyFitResult>()?;
    m.add_class::<PyCampaignRun>()?;
    m.add_function(wrap_pyfunction!(load_shot, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(report, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(stability_file, m)?)?;
    m.add_function(wrap_pyfunction!(campaign, m)?)?;
    m.add_function(wrap_pyfunction!(flight, m)?)?;
    m.add_function(wrap_pyfunction!(_fit_times_s, m)?)?;
    Ok(())
}

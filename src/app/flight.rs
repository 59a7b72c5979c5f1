//! `flight`: read a flight file and its aerodynamic source (refusing a source that did not
//! converge), fly it on the asked threads, and write its files.

use super::result_file::{check_converged, load_result, Accept, ResultFile};
use crate::flight::file::{load_flight, AeroSpec};
use crate::flight::result::{FlightCase, FlightResult, FlightRunError};
use crate::flight::similitude::RangeShot;
use crate::flight::{fly_all, FlightAero, FlightSettings, Vehicle};
use crate::input::InputError;
use std::path::{Path, PathBuf};

/// The aerodynamics a flight file names, with the range shots behind them and the note of a
/// source flown with `allow_unconverged`.
fn resolve_aero(
    spec: &AeroSpec,
    vehicle: &Vehicle,
    allow_unconverged: bool,
) -> anyhow::Result<(FlightAero, Vec<RangeShot>, Option<String>)> {
    let verbs = ["fly", "flown"];
    match spec {
        AeroSpec::Source { path, uncertainty } => {
            let name = path.display().to_string();
            match load_result(path, Accept::FitOrGroup)? {
                ResultFile::Fit(f) => {
                    let note =
                        check_converged(&name, f.status, &f.message, allow_unconverged, verbs)?;
                    Ok((
                        FlightAero::of_fit(name, &f),
                        vec![RangeShot::of_fit(&f)],
                        note,
                    ))
                }
                ResultFile::Group(g) => {
                    let note =
                        check_converged(&name, g.status, &g.message, allow_unconverged, verbs)?;
                    let a = FlightAero::of_group(name.clone(), &g, *uncertainty)
                        .ok_or_else(|| anyhow::anyhow!("{name}: a group result without members"))?;
                    let shots = g.members.iter().map(RangeShot::of_fit).collect();
                    Ok((a, shots, note))
                }
            }
        }
        AeroSpec::Inline {
            model,
            mach_range,
            alpha_t_max_deg,
        } => Ok((
            FlightAero::inline(model.clone(), *mach_range, *alpha_t_max_deg, vehicle),
            vec![],
            None,
        )),
    }
}

/// Why a flight file cannot be flown as given.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The flight file itself (file, line or field named).
    #[error(transparent)]
    File(#[from] InputError),
    /// Its aerodynamics: the source cannot be read, did not converge, or has no covariance for
    /// `--samples`.
    #[error("{}: field '{field}': {message}", path.display())]
    Aero {
        /// The flight file.
        path: PathBuf,
        /// `aero.source` or `aero`.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// A flight file's case, with what the flight's warnings must record.
#[derive(Debug, Clone)]
pub struct LoadedCase {
    /// The flight to fly.
    pub case: FlightCase,
    /// Notes for the result's warnings (a source flown with `--allow-unconverged`).
    pub notes: Vec<String>,
}

/// The flight a flight file describes, its aerodynamic source read (with the range shots behind
/// it); `samples > 0` needs the terms' covariance, and a source that did not converge is refused
/// unless `allow_unconverged`.
pub fn load_case(
    path: &Path,
    samples: usize,
    allow_unconverged: bool,
) -> Result<LoadedCase, CaseError> {
    let spec = load_flight(path)?;
    let (aero, range_shots, note) = resolve_aero(&spec.aero, &spec.vehicle, allow_unconverged)
        .map_err(|e| CaseError::Aero {
            path: path.to_path_buf(),
            field: "aero.source",
            message: format!("{e:#}"),
        })?;
    if samples > 0 && !aero.has_covariance() {
        return Err(CaseError::Aero {
            path: path.to_path_buf(),
            field: "aero",
            message: format!("--samples needs the terms' covariance, and {} has none (inline terms, or every term held): give a fit or group result as aero.source, or fly without --samples", aero.source),
        });
    }
    Ok(LoadedCase {
        case: FlightCase {
            name: spec.name.clone(),
            vehicle: spec.vehicle,
            planet: spec.planet.clone(),
            entry: spec.entry,
            stop: spec.stop,
            aero,
            range_shots,
        },
        notes: note.into_iter().collect(),
    })
}

/// Fly `loaded` with `settings` on `jobs` threads (`None`: one per core); the notes of the case
/// open the result's warnings. The outer error is a setting or the threads; the inner the flight.
pub fn fly(
    loaded: &LoadedCase,
    settings: &FlightSettings,
    jobs: Option<usize>,
    progress: &(dyn Fn() + Sync),
) -> anyhow::Result<Result<FlightResult, FlightRunError>> {
    settings.validate()?;
    let pool = super::thread_pool(jobs)?;
    let result = pool.install(|| fly_all(&loaded.case, settings, progress));
    Ok(result.map(|mut r| {
        r.warnings.splice(0..0, loaded.notes.iter().cloned());
        r
    }))
}

/// The files of a flight, written into `out` (created): `flight.json`, `flight.csv`, the
/// figures and `flight.pdf`; returns them, the figures last.
pub fn write_outputs(result: &FlightResult, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let data = [
        (
            "flight.json",
            serde_json::to_string_pretty(result)?.into_bytes(),
        ),
        ("flight.csv", result.to_csv().into_bytes()),
    ];
    super::write_products(
        out,
        "flight",
        &data,
        |dir| crate::report::flight::write_figures(result, dir),
        "flight.pdf",
        |pdf| crate::report::flight::write_pdf(result, pdf),
    )
}

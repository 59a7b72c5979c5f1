//! Why a synthetic shot could not be made or written.

use crate::input::InputError;
use crate::simulate::integrator::SimError;
use std::path::PathBuf;

/// Why a synthetic shot could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// The spec or the facility is bad (names the file and field).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The flight could not be simulated (diverging model, too many steps, …).
    #[error("{}: simulating shot '{id}': {source}", path.display())]
    Simulation {
        /// The spec file.
        path: PathBuf,
        /// The shot id.
        id: String,
        /// The integrator's error.
        source: SimError,
    },
    /// A file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The facility cannot be placed beside the shot without overwriting a different file.
    #[error("{}: exists and differs from the facility file {}; remove it or choose another output folder", path.display(), facility.display())]
    FacilityConflict {
        /// The file in the output folder.
        path: PathBuf,
        /// The facility file that was to be copied there.
        facility: PathBuf,
    },
}

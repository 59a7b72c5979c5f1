//! Files → domain types: facilities, shots and their measurement tables (conventions.md §6).
//!
//! Plain serde structs in [`files`] mirror the files field for field, with units in their names;
//! loading converts them once into the SI/radian domain types below and checks every invariant.
//! Every error names the file, and for table rows the line and column ([`InputError`]).

pub mod error;
pub mod facility;
pub mod files;
pub mod shot;
pub mod summary;
pub mod table;

pub use error::{InputError, SettingError};
pub use facility::{find_facility, load_facility, load_facility_at, FacilityLocation};
pub use shot::load_shot;

use crate::physics::{Atmosphere, BodyProperties};
use std::path::PathBuf;

/// A measurement channel of a station.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Channel {
    /// Range-frame X of the CG, m.
    X,
    /// Range-frame Y of the CG, m.
    Y,
    /// Range-frame Z of the CG, m.
    Z,
    /// Pitch Euler angle θ.
    Pitch,
    /// Yaw Euler angle ψ.
    Yaw,
    /// Roll Euler angle φ.
    Roll,
}

impl Channel {
    /// All channels in table order.
    pub const ALL: [Channel; 6] = [
        Channel::X,
        Channel::Y,
        Channel::Z,
        Channel::Pitch,
        Channel::Yaw,
        Channel::Roll,
    ];

    /// The column name of this channel in a measurement table.
    pub fn column(self) -> &'static str {
        match self {
            Channel::X => "x_m",
            Channel::Y => "y_m",
            Channel::Z => "z_m",
            Channel::Pitch => "pitch_deg",
            Channel::Yaw => "yaw_deg",
            Channel::Roll => "roll_deg",
        }
    }

    /// Whether this is an angle channel (θ, ψ, φ).
    pub fn is_angle(self) -> bool {
        matches!(self, Channel::Pitch | Channel::Yaw | Channel::Roll)
    }

    /// Index 0..6 in [`Channel::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// 1-σ measurement precision, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigma {
    /// Position precision, m.
    pub position_m: f64,
    /// Angle precision, rad.
    pub angle_rad: f64,
}

/// One shadowgraph station of a facility.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    /// Station identifier, unique within the facility.
    pub id: String,
    /// Downrange position of the station, m.
    pub x_m: f64,
}

/// A facility (range) definition.
#[derive(Debug, Clone, PartialEq)]
pub struct Facility {
    /// Identifier used by shot files.
    pub name: String,
    /// Free text: what it is and where the numbers come from.
    pub description: String,
    /// Gravitational acceleration, m/s² (default 9.80665).
    pub gravity_m_s2: f64,
    /// Test gas (default dry air).
    pub gas: crate::physics::Gas,
    /// Default measurement precision.
    pub sigma: Sigma,
    /// Stations in downrange order.
    pub stations: Vec<Station>,
    /// Where it was read from: a file, or the facilities bundled with rangefit.
    pub location: facility::FacilityLocation,
}

impl Facility {
    /// The file it was read from, as messages show it (`(bundled) <name>.toml` for a facility
    /// compiled into the binary).
    pub fn path(&self) -> PathBuf {
        self.location.display_path()
    }

    /// The station with this id.
    pub fn station(&self, id: &str) -> Option<&Station> {
        self.stations.iter().find(|s| s.id == id)
    }
}

/// One row of a measurement table: what one station saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Station id.
    pub station: String,
    /// Station time, s (taken as exact).
    pub t_s: f64,
    /// Measured values in SI (m, rad) indexed by [`Channel::index`]; `None` = not measured.
    pub values: [Option<f64>; 6],
    /// Resolved 1-σ for each channel (row, else shot, else facility), SI.
    pub sigma: [f64; 6],
    /// 1-based line number of the row in the table file.
    pub line: usize,
    /// Whether the row's attitude was written in the other Z-Y-X branch (|pitch| > 90°, yaw and
    /// roll turned by 180°); `values` hold it in the principal branch (|pitch| ≤ 90°).
    pub alternate_branch: bool,
}

impl Observation {
    /// Measured value of a channel, SI.
    pub fn get(&self, c: Channel) -> Option<f64> {
        self.values[c.index()]
    }
}

/// A loaded, validated shot.
#[derive(Debug, Clone)]
pub struct Shot {
    /// Shot identifier.
    pub id: String,
    /// The shot file.
    pub path: PathBuf,
    /// The measurement table file.
    pub table_path: PathBuf,
    /// The facility it was fired in.
    pub facility: Facility,
    /// Mass and inertia of the model.
    pub body: BodyProperties,
    /// Still air of the test.
    pub atmosphere: Atmosphere,
    /// Observations in time order.
    pub observations: Vec<Observation>,
    /// Non-fatal findings (unknown station ids, …), each naming file and line.
    pub warnings: Vec<String>,
}

impl Shot {
    /// The flight context of the shot: its body in its air, with its facility's gravity.
    pub fn flight_context(&self) -> crate::physics::FlightContext {
        crate::physics::FlightContext::new(&self.body, &self.atmosphere, self.facility.gravity_m_s2)
    }

    /// Number of observations that measure `c`.
    pub fn count(&self, c: Channel) -> usize {
        self.observations
            .iter()
            .filter(|o| o.get(c).is_some())
            .count()
    }
}

//! Measurement tables (`<id>.csv`, conventions.md §6 and §5).
//!
//! A header row, then one row per station in time order. Columns in any order:
//! `station, t_s, x_m, y_m, z_m, pitch_deg, yaw_deg, roll_deg`, optional `sigma_pos_m,
//! sigma_ang_deg`; `station` and `t_s` are required. An empty cell means "not measured". Values are
//! converted to SI and radians here, and each channel's σ is resolved: the row's, else the shot's,
//! else the facility's (the caller passes the last two already merged as `default_sigma`).

use super::{error::read_text, Channel, Facility, InputError, Observation, Sigma};
use std::collections::HashMap;
use std::path::Path;

/// Column of the station id.
pub const STATION_COLUMN: &str = "station";
/// Column of the station time, s.
pub const TIME_COLUMN: &str = "t_s";
/// Column of the per-row position σ, m.
pub const SIGMA_POS_COLUMN: &str = "sigma_pos_m";
/// Column of the per-row angle σ, deg.
pub const SIGMA_ANG_COLUMN: &str = "sigma_ang_deg";

/// Every column a measurement table may have, in the documented order.
pub const KNOWN_COLUMNS: [&str; 10] = [
    STATION_COLUMN,
    TIME_COLUMN,
    "x_m",
    "y_m",
    "z_m",
    "pitch_deg",
    "yaw_deg",
    "roll_deg",
    SIGMA_POS_COLUMN,
    SIGMA_ANG_COLUMN,
];

/// Largest magnitude of a measured pitch, deg: a Z-Y-X pitch beyond ±90° is the other branch of
/// the same rotation (conventions.md §1), beyond ±180° it is no pitch at all.
pub const MAX_ANGLE_DEG: f64 = 180.0;

/// Largest magnitude of a measured yaw or roll, deg: any angle is an attitude (yaw written as
/// 180.2 or −179.8, roll counted on past a turn); ten turns bound a plausible unwrapped roll and
/// catch a unit slip (a value in mrad or arc-seconds).
pub const MAX_TURNING_ANGLE_DEG: f64 = 3600.0;

/// A loaded measurement table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Rows in file (= time) order.
    pub observations: Vec<Observation>,
    /// Non-fatal findings, each naming the file and line (e.g. a station the facility lacks).
    pub warnings: Vec<String>,
}

/// Where each known column sits in the header.
#[derive(Debug, Default)]
struct Columns {
    station: usize,
    time: usize,
    channels: [Option<usize>; 6],
    sigma_pos: Option<usize>,
    sigma_ang: Option<usize>,
    count: usize,
}

/// Read and check a measurement table.
///
/// `facility` is used to warn about station ids it lacks; `default_sigma` is the shot's σ where it
/// gives one, else the facility's. Errors: unreadable or non-UTF-8 file, missing/unknown/duplicate
/// column, ragged row, empty or non-numeric or non-finite cell, angle outside ±180°, σ ≤ 0, times not
/// strictly increasing, a station id twice, no data rows.
pub fn read_table(
    path: &Path,
    facility: &Facility,
    default_sigma: Sigma,
) -> Result<Table, InputError> {
    let text = read_text(path)?;
    parse_table(path, &text, facility, default_sigma)
}

/// [`read_table`] on text already read; `path` is used in messages only.
pub fn parse_table(
    path: &Path,
    text: &str,
    facility: &Facility,
    default_sigma: Sigma,
) -> Result<Table, InputError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut records = reader.records();

    let header = match records.next() {
        Some(r) => r.map_err(|e| csv_error(path, &e))?,
        None => {
            return Err(InputError::line(
                path,
                1,
                format!(
                    "expected a header row naming the columns ({}), found an empty file",
                    KNOWN_COLUMNS.join(", ")
                ),
            ))
        }
    };
    let header_line = line_of(&header);
    let columns = parse_header(path, header_line, &header)?;

    let mut observations: Vec<Observation> = Vec::new();
    let mut warnings = Vec::new();
    let mut first_line_of_station: HashMap<String, usize> = HashMap::new();
    for record in records {
        let record = record.map_err(|e| csv_error(path, &e))?;
        let line = line_of(&record);
        if record.len() == 1 && record.get(0).is_some_and(str::is_empty) {
            continue; // a blank line (only whitespace)
        }
        if record.len() != columns.count {
            return Err(InputError::line(
                path,
                line,
                format!(
                    "expected {} fields as in the header, found {}",
                    columns.count,
                    record.len()
                ),
            ));
        }
        let obs = parse_row(path, line, &record, &columns, default_sigma)?;

        if let Some(prev) = observations.last() {
            if obs.t_s <= prev.t_s {
                return Err(InputError::cell(
                    path,
                    line,
                    TIME_COLUMN,
                    format!(
                        "expected times strictly increasing, found {} after {} on line {}",
                        obs.t_s, prev.t_s, prev.line
                    ),
                ));
            }
        }
        if let Some(&first) = first_line_of_station.get(&obs.station) {
            return Err(InputError::cell(
                path,
                line,
                STATION_COLUMN,
                format!(
                    "station '{}' appears twice, on line {first} and on line {line}; expected one row per station",
                    obs.station
                ),
            ));
        }
        if facility.station(&obs.station).is_none() {
            warnings.push(format!(
                "{}: line {line}: station '{}' is not a station of facility '{}' ({})",
                path.display(),
                obs.station,
                facility.name,
                facility.path().display()
            ));
        }
        first_line_of_station.insert(obs.station.clone(), line);
        observations.push(obs);
    }

    if observations.is_empty() {
        return Err(InputError::line(
            path,
            header_line + 1,
            "expected at least one data row after the header, found none",
        ));
    }
    Ok(Table {
        observations,
        warnings,
    })
}

fn line_of(record: &csv::StringRecord) -> usize {
    record
        .position()
        .map_or(1, |p| usize::try_from(p.line()).unwrap_or(usize::MAX))
}

fn csv_error(path: &Path, e: &csv::Error) -> InputError {
    let line = e
        .position()
        .map_or(1, |p| usize::try_from(p.line()).unwrap_or(usize::MAX));
    InputError::line(path, line, format!("malformed CSV: {e}"))
}

fn parse_header(
    path: &Path,
    line: usize,
    header: &csv::StringRecord,
) -> Result<Columns, InputError> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    let mut station = None;
    let mut time = None;
    let mut cols = Columns {
        count: header.len(),
        ..Columns::default()
    };
    for (i, name) in header.iter().enumerate() {
        if let Some(first) = seen.insert(name, i) {
            return Err(InputError::line(
                path,
                line,
                format!(
                    "column '{name}' appears twice (fields {} and {}); expected each column once",
                    first + 1,
                    i + 1
                ),
            ));
        }
        match name {
            STATION_COLUMN => station = Some(i),
            TIME_COLUMN => time = Some(i),
            SIGMA_POS_COLUMN => cols.sigma_pos = Some(i),
            SIGMA_ANG_COLUMN => cols.sigma_ang = Some(i),
            _ => match Channel::ALL.iter().find(|c| c.column() == name) {
                Some(c) => cols.channels[c.index()] = Some(i),
                None => {
                    return Err(InputError::line(
                        path,
                        line,
                        format!(
                            "unknown column '{name}'; expected columns among: {}",
                            KNOWN_COLUMNS.join(", ")
                        ),
                    ))
                }
            },
        }
    }
    let missing = |what: &str| {
        InputError::line(
            path,
            line,
            format!(
                "missing required column '{what}' (the header has: {})",
                header.iter().collect::<Vec<_>>().join(", ")
            ),
        )
    };
    cols.station = station.ok_or_else(|| missing(STATION_COLUMN))?;
    cols.time = time.ok_or_else(|| missing(TIME_COLUMN))?;
    Ok(cols)
}

/// A cell as an optional finite number; `None` if empty.
fn number(path: &Path, line: usize, column: &str, cell: &str) -> Result<Option<f64>, InputError> {
    if cell.is_empty() {
        return Ok(None);
    }
    match cell.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        Ok(_) => Err(InputError::cell(
            path,
            line,
            column,
            format!("expected a finite number, found {cell:?}"),
        )),
        Err(_) => Err(InputError::cell(
            path,
            line,
            column,
            format!("expected a number, found {cell:?}"),
        )),
    }
}

fn parse_row(
    path: &Path,
    line: usize,
    record: &csv::StringRecord,
    cols: &Columns,
    default_sigma: Sigma,
) -> Result<Observation, InputError> {
    let cell = |i: usize| record.get(i).unwrap_or("");

    let station = cell(cols.station);
    if station.is_empty() {
        return Err(InputError::cell(
            path,
            line,
            STATION_COLUMN,
            "expected a station id, found an empty cell",
        ));
    }
    let t_s = number(path, line, TIME_COLUMN, cell(cols.time))?.ok_or_else(|| {
        InputError::cell(
            path,
            line,
            TIME_COLUMN,
            "expected the station time in s, found an empty cell",
        )
    })?;

    let sigma_cell = |i: Option<usize>, column: &str| -> Result<Option<f64>, InputError> {
        let Some(i) = i else { return Ok(None) };
        match number(path, line, column, cell(i))? {
            Some(s) if s <= 0.0 => Err(InputError::cell(
                path,
                line,
                column,
                format!("expected a σ > 0, found {s}"),
            )),
            s => Ok(s),
        }
    };
    let sigma_pos =
        sigma_cell(cols.sigma_pos, SIGMA_POS_COLUMN)?.unwrap_or(default_sigma.position_m);
    let sigma_ang = sigma_cell(cols.sigma_ang, SIGMA_ANG_COLUMN)?
        .map_or(default_sigma.angle_rad, f64::to_radians);

    let mut values = [None; 6];
    let mut sigma = [0.0; 6];
    for c in Channel::ALL {
        let k = c.index();
        sigma[k] = if c.is_angle() { sigma_ang } else { sigma_pos };
        let Some(i) = cols.channels[k] else { continue };
        let Some(v) = number(path, line, c.column(), cell(i))? else {
            continue;
        };
        values[k] = Some(if c.is_angle() {
            let (limit, what) = match c {
                Channel::Pitch => (MAX_ANGLE_DEG, "a Z-Y-X pitch in [-180, 180] deg (beyond ±90° the other branch of the same attitude)"),
                _ => (MAX_TURNING_ANGLE_DEG, "an angle in [-3600, 3600] deg"),
            };
            if v.abs() > limit {
                return Err(InputError::cell(
                    path,
                    line,
                    c.column(),
                    format!("expected {what}, found {v}"),
                ));
            }
            v.to_radians()
        } else {
            v
        });
    }

    // The attitude in the principal Z-Y-X branch, as the model's is predicted (residuals,
    // start and figures then read the same rotation whichever branch the file is written in).
    let ([roll, pitch, yaw], alternate_branch) = crate::physics::frames::principal_attitude([
        values[Channel::Roll.index()],
        values[Channel::Pitch.index()],
        values[Channel::Yaw.index()],
    ]);
    values[Channel::Roll.index()] = roll;
    values[Channel::Pitch.index()] = pitch;
    values[Channel::Yaw.index()] = yaw;
    Ok(Observation {
        station: station.to_string(),
        t_s,
        values,
        sigma,
        line,
        alternate_branch,
    })
}

//! Facility files (`ranges/<name>.toml`, conventions.md §6) and where a shot's facility is found.

use super::files::{
    parse_toml, positive, required, required_positive, required_text, FacilityFile, GasFile,
};
use super::{error::read_text, Facility, InputError, Sigma, Station};
use crate::physics::Gas;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Standard gravity, m/s², the default of `gravity_m_s2`.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// Environment variable listing extra facility folders, colon-separated.
pub const RANGES_ENV: &str = "RANGEFIT_RANGES";

/// A facility file compiled into the binary, so an installed `rangefit` finds the bundled
/// facilities by name wherever it runs, with no source tree beside it.
#[derive(Debug, PartialEq, Eq)]
pub struct BundledFacility {
    /// The name a shot file gives (the file stem in `ranges/`).
    pub name: &'static str,
    /// The file's text.
    pub text: &'static str,
}

/// Every facility of the project's `ranges/` folder (a test keeps the list complete).
pub const BUNDLED: [BundledFacility; 3] = [
    BundledFacility {
        name: "arf-207m",
        text: include_str!("../../ranges/arf-207m.toml"),
    },
    BundledFacility {
        name: "hffaf-23m",
        text: include_str!("../../ranges/hffaf-23m.toml"),
    },
    BundledFacility {
        name: "spark-200m",
        text: include_str!("../../ranges/spark-200m.toml"),
    },
];

/// The names of the bundled facilities.
pub fn bundled_names() -> Vec<&'static str> {
    BUNDLED.iter().map(|b| b.name).collect()
}

/// Where a facility comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum FacilityLocation {
    /// A facility file.
    File(PathBuf),
    /// A facility compiled into the binary ([`BUNDLED`]).
    Bundled(&'static BundledFacility),
}

impl FacilityLocation {
    /// The path messages show: the file, or `(bundled) <name>.toml`.
    pub fn display_path(&self) -> PathBuf {
        match self {
            FacilityLocation::File(p) => p.clone(),
            FacilityLocation::Bundled(b) => PathBuf::from(format!("(bundled) {}.toml", b.name)),
        }
    }

    /// The facility file's bytes (to copy it beside a simulated shot).
    pub fn bytes(&self) -> Result<Vec<u8>, InputError> {
        match self {
            FacilityLocation::File(p) => std::fs::read(p).map_err(|source| InputError::Io {
                path: p.clone(),
                source,
            }),
            FacilityLocation::Bundled(b) => Ok(b.text.as_bytes().to_vec()),
        }
    }

    /// Whether both name the same facility file (a file by its canonical path).
    pub fn same_as(&self, other: &FacilityLocation) -> bool {
        match (self, other) {
            (FacilityLocation::File(a), FacilityLocation::File(b)) => {
                a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
            }
            (FacilityLocation::Bundled(a), FacilityLocation::Bundled(b)) => a.name == b.name,
            _ => false,
        }
    }
}

/// Read and check the facility at a location ([`find_facility`]).
pub fn load_facility_at(location: &FacilityLocation) -> Result<Facility, InputError> {
    match location {
        FacilityLocation::File(p) => load_facility(p),
        FacilityLocation::Bundled(b) => {
            let path = location.display_path();
            let file: FacilityFile = parse_toml(&path, b.text)?;
            facility_from_file(location.clone(), file)
        }
    }
}

/// Read and check a facility file.
///
/// Checks: `name` present; `gravity_m_s2` finite > 0 (default 9.80665); `[sigma] position_m` and
/// `angle_deg` finite > 0; an optional `[gas]` with all four constants > 0 and `gamma > 1` (default
/// dry air); at least one `[[station]]`, ids unique and non-empty, `x_m` finite and strictly
/// increasing (downrange order). The angle σ is stored in radians.
pub fn load_facility(path: &Path) -> Result<Facility, InputError> {
    let text = read_text(path)?;
    let file: FacilityFile = parse_toml(path, &text)?;
    facility_from_file(FacilityLocation::File(path.to_path_buf()), file)
}

fn facility_from_file(
    location: FacilityLocation,
    file: FacilityFile,
) -> Result<Facility, InputError> {
    let display = location.display_path();
    let path = display.as_path();
    let name = required_text(path, "name", file.name.as_deref(), "the facility's name")?;
    let gravity_m_s2 = match file.gravity_m_s2 {
        Some(g) => positive(path, "gravity_m_s2", g)?,
        None => STANDARD_GRAVITY_M_S2,
    };
    let sigma_file = required(
        path,
        "sigma",
        file.sigma,
        "a [sigma] table with position_m, angle_deg",
    )?;
    let sigma = Sigma {
        position_m: required_positive(path, "sigma.position_m", sigma_file.position_m)?,
        angle_rad: required_positive(path, "sigma.angle_deg", sigma_file.angle_deg)?.to_radians(),
    };
    let gas = match file.gas {
        Some(g) => gas_from_file(path, g)?,
        None => Gas::DRY_AIR,
    };

    if file.station.is_empty() {
        return Err(InputError::field(
            path,
            "station",
            "expected at least one [[station]] with id and x_m, found none",
        ));
    }
    let mut stations: Vec<Station> = Vec::with_capacity(file.station.len());
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (i, s) in file.station.iter().enumerate() {
        let n = i + 1;
        let id = required_text(
            path,
            &format!("station[{n}].id"),
            s.id.as_deref(),
            "a station id",
        )?;
        let field = format!("station[{n}].x_m");
        let x_m = required(path, &field, s.x_m, "a downrange position in m")?;
        if !x_m.is_finite() {
            return Err(InputError::field(
                path,
                field,
                format!("station '{id}': expected a finite number, found {x_m}"),
            ));
        }
        if let Some(&first) = seen.get(&id) {
            return Err(InputError::field(
                path,
                format!("station[{n}].id"),
                format!(
                    "station id '{id}' is already used by station[{first}]; ids must be unique"
                ),
            ));
        }
        if let Some(prev) = stations.last() {
            if x_m <= prev.x_m {
                return Err(InputError::field(
                    path,
                    field,
                    format!(
                        "station '{id}' at x_m = {x_m} is not downrange of the station before it, \
                         '{}' at x_m = {}; expected stations in downrange order (x_m increasing)",
                        prev.id, prev.x_m
                    ),
                ));
            }
        }
        seen.insert(id.clone(), n);
        stations.push(Station { id, x_m });
    }

    Ok(Facility {
        name,
        description: file.description.unwrap_or_default(),
        gravity_m_s2,
        gas,
        sigma,
        stations,
        location,
    })
}

fn gas_from_file(path: &Path, g: GasFile) -> Result<Gas, InputError> {
    let gamma = required_positive(path, "gas.gamma", g.gamma)?;
    if gamma <= 1.0 {
        return Err(InputError::field(
            path,
            "gas.gamma",
            format!("expected a ratio of specific heats > 1, found {gamma}"),
        ));
    }
    Ok(Gas {
        r_gas_j_kg_k: required_positive(path, "gas.r_gas_j_kg_k", g.r_gas_j_kg_k)?,
        gamma,
        sutherland_c1: required_positive(path, "gas.sutherland_c1", g.sutherland_c1)?,
        sutherland_s_k: required_positive(path, "gas.sutherland_s_k", g.sutherland_s_k)?,
    })
}

/// Whether a shot's `facility` value is a path (it ends in `.toml`) rather than a name.
pub fn is_facility_path(value: &str) -> bool {
    value.trim().to_ascii_lowercase().ends_with(".toml")
}

/// The folders searched, in order, for a facility given by name from a shot in `shot_dir`:
/// the shot's folder, then each folder of `RANGEFIT_RANGES` (duplicates removed). After them come
/// the facilities bundled with rangefit ([`BUNDLED`]); nothing depends on the current directory or
/// on where the binary was built.
pub fn facility_search_dirs(shot_dir: &Path) -> Vec<PathBuf> {
    // A shot given as a bare file name lives in the current directory.
    let shot_dir = if shot_dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        shot_dir
    };
    let mut dirs: Vec<PathBuf> = vec![shot_dir.to_path_buf()];
    if let Some(list) = std::env::var_os(RANGES_ENV) {
        let list = list.to_string_lossy().into_owned();
        dirs.extend(
            list.split(':')
                .filter(|d| !d.trim().is_empty())
                .map(PathBuf::from),
        );
    }
    let mut unique: Vec<PathBuf> = Vec::with_capacity(dirs.len());
    for d in dirs {
        let same = |u: &PathBuf| {
            u == &d || matches!((u.canonicalize(), d.canonicalize()), (Ok(a), Ok(b)) if a == b)
        };
        if !unique.iter().any(same) {
            unique.push(d);
        }
    }
    unique
}

/// Where the facility of a shot is.
///
/// `value` is the shot's `facility` field and `shot_dir` the shot file's folder. A value ending in
/// `.toml` is a path relative to `shot_dir` (returned whether or not it exists; reading it reports
/// a missing file). Otherwise `<value>.toml` is looked for in [`facility_search_dirs`], first found
/// wins, and then among the [`BUNDLED`] facilities; if none has it the error
/// ([`InputError::FacilityNotFound`]) lists the folders searched and carries `shot_dir` as its path
/// ([`crate::input::load_shot`] puts the shot file there instead).
pub fn find_facility(value: &str, shot_dir: &Path) -> Result<FacilityLocation, InputError> {
    let value = value.trim();
    if is_facility_path(value) {
        return Ok(FacilityLocation::File(shot_dir.join(value)));
    }
    let searched = facility_search_dirs(shot_dir);
    let file = format!("{value}.toml");
    if !value.is_empty() {
        if let Some(found) = searched.iter().map(|d| d.join(&file)).find(|p| p.is_file()) {
            return Ok(FacilityLocation::File(found));
        }
        if let Some(b) = BUNDLED.iter().find(|b| b.name == value) {
            return Ok(FacilityLocation::Bundled(b));
        }
    }
    Err(InputError::FacilityNotFound {
        path: shot_dir.to_path_buf(),
        value: value.to_string(),
        searched,
        bundled: bundled_names(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_facilities_load_from_anywhere() {
        for name in ["arf-207m", "hffaf-23m", "spark-200m"] {
            let at = find_facility(name, Path::new("/nonexistent")).expect(name);
            assert!(matches!(at, FacilityLocation::Bundled(_)), "{at:?}");
            let f = load_facility_at(&at).expect(name);
            assert_eq!(f.name, name);
        }
    }

    /// Every facility file of `ranges/` is bundled, with the same text.
    #[test]
    fn every_project_facility_is_bundled() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("ranges");
        let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
            .collect();
        on_disk.sort();
        assert_eq!(on_disk, bundled_names());
        for b in &BUNDLED {
            let text = std::fs::read_to_string(dir.join(format!("{}.toml", b.name))).unwrap();
            assert_eq!(text, b.text, "{}", b.name);
        }
    }
}

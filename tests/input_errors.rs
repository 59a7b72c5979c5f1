//! Bad-input tests: one per class of malformed shot, facility or table file. Each writes its files
//! into a temporary folder and asserts that the message names the file, where in it (line, column or
//! field) and what was expected. A good shot, the project's facilities and the reference shot load.

mod common;
use common::assert_has;

use approx::assert_relative_eq;
use proptest::prelude::*;
use rangefit::input::summary::check_summary;
use rangefit::input::{load_facility, load_shot, Channel, InputError, Shot};
use std::path::{Path, PathBuf};

const FACILITY: &str = r#"
name = "t-range"
description = "test range"
[sigma]
position_m = 0.0005
angle_deg = 0.15
[[station]]
id = "S01"
x_m = 1.0
[[station]]
id = "S02"
x_m = 2.0
[[station]]
id = "S03"
x_m = 3.0
[[station]]
id = "S04"
x_m = 4.0
[[station]]
id = "S05"
x_m = 5.0
"#;

const SHOT: &str = r#"
id = "EX-001"
facility = "t-range"
measurements = "EX-001.csv"
[model]
mass_kg = 0.0512
diameter_m = 0.0254
ixx_kg_m2 = 2.9e-6
iyy_kg_m2 = 2.1e-6
[atmosphere]
pressure_pa = 101325.0
temperature_k = 293.15
[sigma]
angle_deg = 0.10
"#;

const CSV: &str = "\
station,t_s,x_m,y_m,z_m,pitch_deg,yaw_deg,roll_deg,sigma_pos_m,sigma_ang_deg
S01,0.001,1.0,0.0,0.0,1.0,-2.0,,0.001,
S02,0.002,2.0,0.001,0.0,2.0,-1.0,,,0.5
S03,0.003,3.0,0.002,,3.0,0.0,,,
S04,0.004,4.0,0.003,0.001,4.0,1.0,,,
";

/// A shot, its table and its facility in a temporary folder.
struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Self {
        let f = Fixture {
            dir: tempfile::tempdir().expect("tempdir"),
        };
        f.write("t-range.toml", FACILITY);
        f.write("EX-001.toml", SHOT);
        f.write("EX-001.csv", CSV);
        f
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn write(&self, name: &str, text: impl AsRef<[u8]>) {
        std::fs::write(self.path(name), text).expect("write");
    }

    /// Replace `from` by `to` in file `name` (which must contain it).
    fn edit(&self, name: &str, from: &str, to: &str) {
        let text = std::fs::read_to_string(self.path(name)).expect("read");
        assert!(text.contains(from), "{name} has no {from:?}");
        self.write(name, text.replacen(from, to, 1));
    }

    fn load(&self) -> Result<Shot, InputError> {
        load_shot(&self.path("EX-001.toml"))
    }

    /// The message of the error the shot must fail with.
    fn error(&self) -> String {
        match self.load() {
            Ok(_) => panic!("the shot loaded, expected an error"),
            Err(e) => e.to_string(),
        }
    }

    fn with_csv(csv: &str) -> Self {
        let f = Fixture::new();
        f.write("EX-001.csv", csv);
        f
    }
}

// ----------------------------------------------------------------------------------------------
// Good input.

#[test]
fn good_shot_loads_with_si_values_and_sigma_precedence() {
    let f = Fixture::new();
    let shot = f.load().expect("good shot");
    assert_eq!(shot.id, "EX-001");
    assert_eq!(shot.facility.name, "t-range");
    assert_eq!(shot.facility.stations.len(), 5);
    assert_eq!(shot.observations.len(), 4);
    assert!(shot.warnings.is_empty(), "{:?}", shot.warnings);
    assert_eq!(shot.body.izz_kg_m2, shot.body.iyy_kg_m2);
    assert_eq!(shot.body.products_kg_m2, [0.0; 3]);
    assert_eq!(shot.atmosphere.relative_humidity, None);

    let o = &shot.observations;
    assert_eq!(o[0].line, 2);
    assert_eq!(o[3].line, 5);
    assert_eq!(o[1].station, "S02");
    assert_relative_eq!(o[1].t_s, 0.002);
    assert_relative_eq!(o[1].get(Channel::Pitch).unwrap(), 2.0_f64.to_radians());
    assert_relative_eq!(o[0].get(Channel::Yaw).unwrap(), (-2.0_f64).to_radians());
    assert_relative_eq!(o[2].get(Channel::X).unwrap(), 3.0);
    assert_eq!(o[2].get(Channel::Z), None);
    assert_eq!(shot.count(Channel::Roll), 0);
    assert_eq!(shot.count(Channel::Z), 3);

    // σ: row > shot > facility. Row 1 gives sigma_pos_m; the shot gives angle_deg = 0.10.
    let (pos, ang) = (Channel::X.index(), Channel::Pitch.index());
    assert_relative_eq!(o[0].sigma[pos], 0.001);
    assert_relative_eq!(o[0].sigma[ang], 0.10_f64.to_radians());
    // Row 2 gives sigma_ang_deg; position falls back to the facility's 0.0005 m.
    assert_relative_eq!(o[1].sigma[pos], 0.0005);
    assert_relative_eq!(o[1].sigma[Channel::Roll.index()], 0.5_f64.to_radians());
    // Row 3: shot angle, facility position.
    assert_relative_eq!(o[2].sigma[Channel::Z.index()], 0.0005);
    assert_relative_eq!(o[2].sigma[Channel::Yaw.index()], 0.10_f64.to_radians());
    assert_relative_eq!(shot.facility.sigma.angle_rad, 0.15_f64.to_radians());
}

#[test]
fn optional_model_fields_and_columns_in_any_order() {
    let f = Fixture::new();
    f.edit(
        "EX-001.toml",
        "iyy_kg_m2 = 2.1e-6",
        "iyy_kg_m2 = 2.1e-6\nizz_kg_m2 = 2.2e-6\nixy_kg_m2 = -1e-8\nxcg_m = 0.05",
    );
    f.edit(
        "EX-001.toml",
        "temperature_k = 293.15",
        "temperature_k = 293.15\nrelative_humidity = 0.5",
    );
    f.write("EX-001.csv", "yaw_deg,t_s,station\n1.5,0.1,S02\n,0.2,S03\n");
    let shot = f.load().expect("good shot");
    assert_eq!(shot.body.izz_kg_m2, 2.2e-6);
    assert_eq!(shot.body.products_kg_m2, [-1e-8, 0.0, 0.0]);
    assert_eq!(shot.body.xcg_m, Some(0.05));
    assert_eq!(shot.atmosphere.relative_humidity, Some(0.5));
    assert_eq!(shot.observations[0].station, "S02");
    assert_relative_eq!(
        shot.observations[0].get(Channel::Yaw).unwrap(),
        1.5_f64.to_radians()
    );
    assert_eq!(shot.observations[1].values, [None; 6]);
}

#[test]
fn facility_by_path_and_from_project_ranges() {
    let f = Fixture::new();
    f.edit(
        "EX-001.toml",
        "facility = \"t-range\"",
        "facility = \"t-range.toml\"",
    );
    assert_eq!(f.load().expect("by path").facility.name, "t-range");

    // A name the shot's folder lacks is found in the project's ranges/.
    f.edit(
        "EX-001.toml",
        "facility = \"t-range.toml\"",
        "facility = \"hffaf-23m\"",
    );
    f.write(
        "EX-001.csv",
        "station,t_s,x_m\nS01,0.001,0.8\nS16,0.02,21.8\n",
    );
    let shot = f.load().expect("project facility");
    assert_eq!(shot.facility.stations.len(), 16);
    assert!(shot.warnings.is_empty(), "{:?}", shot.warnings);
}

#[test]
fn facility_name_differing_from_file_name_warns() {
    let f = Fixture::new();
    f.edit(
        "t-range.toml",
        "name = \"t-range\"",
        "name = \"other-range\"",
    );
    let shot = f.load().expect("loads");
    assert_eq!(shot.warnings.len(), 1, "{:?}", shot.warnings);
    assert_has(
        &shot.warnings[0],
        &["EX-001.toml", "'t-range'", "'other-range'", "differs"],
    );
}

#[test]
fn project_facilities_load() {
    for (name, n) in [("arf-207m", 50), ("hffaf-23m", 16), ("spark-200m", 40)] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("ranges")
            .join(format!("{name}.toml"));
        let fac = load_facility(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(fac.name, name);
        assert_eq!(fac.stations.len(), n);
        assert!(fac.stations.windows(2).all(|w| w[0].x_m < w[1].x_m));
        assert!(!fac.description.is_empty());
    }
}

#[test]
fn val_reference_shot_loads() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/reference/REF-CAP-01.toml"
    ));
    let shot = load_shot(path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(shot.observations.len(), 48);
    assert!(shot.warnings.is_empty(), "{:?}", shot.warnings);
    assert_eq!(shot.facility.name, "ref-arf-207m");
    assert_eq!(shot.count(Channel::Roll), 0);
    assert_eq!(shot.count(Channel::Pitch), 48);

    let summary = check_summary(&shot);
    assert_has(
        &summary,
        &[
            "REF-CAP-01",
            "ref-arf-207m: 48 stations",
            "roll_deg 48 (not measured)",
            "warnings: none",
        ],
    );
    // The reference flies from Mach 2.77 (t = 0) to 1.55 (README.md): the quadratic-fit Mach at the
    // first and last station must be near those.
    let mach = summary
        .lines()
        .find(|l| l.starts_with("Mach:"))
        .expect("Mach line");
    let nums: Vec<f64> = mach
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|s| s.parse().ok())
        .collect();
    assert_eq!(nums.len(), 3, "{mach}");
    assert!(nums[1] > 2.4 && nums[1] < 2.85, "{mach}");
    assert!(nums[2] > 1.3 && nums[2] < 1.8, "{mach}");
}

#[test]
fn summary_handles_a_single_row() {
    let f = Fixture::with_csv("station,t_s,x_m\nS01,0.001,1.0\n");
    let summary = check_summary(&f.load().expect("loads"));
    assert_has(
        &summary,
        &[
            "mean n/a",
            "start n/a",
            "S02, S03, S04, S05",
            "roll_deg 1 (not measured)",
        ],
    );
}

// ----------------------------------------------------------------------------------------------
// Measurement table.

#[test]
fn missing_required_column() {
    let f = Fixture::with_csv("station,x_m\nS01,1.0\n");
    assert_has(
        &f.error(),
        &["EX-001.csv", "line 1", "missing required column 't_s'"],
    );
    let f = Fixture::with_csv("t_s,x_m\n0.1,1.0\n");
    assert_has(
        &f.error(),
        &["EX-001.csv", "line 1", "missing required column 'station'"],
    );
}

#[test]
fn unknown_column() {
    let f = Fixture::with_csv("station,t_s,pitch_degs\nS01,0.1,1.0\n");
    assert_has(
        &f.error(),
        &[
            "EX-001.csv",
            "line 1",
            "unknown column 'pitch_degs'",
            "pitch_deg",
            "sigma_ang_deg",
        ],
    );
}

#[test]
fn duplicate_column() {
    let f = Fixture::with_csv("station,t_s,x_m,x_m\nS01,0.1,1.0,1.0\n");
    assert_has(
        &f.error(),
        &["EX-001.csv", "line 1", "column 'x_m' appears twice"],
    );
}

#[test]
fn non_numeric_cell() {
    let f = Fixture::new();
    f.edit(
        "EX-001.csv",
        "S03,0.003,3.0,0.002,,3.0",
        "S03,0.003,3.0,0.002,,n/a",
    );
    assert_has(
        &f.error(),
        &["EX-001.csv: line 4: column 'pitch_deg': expected a number, found \"n/a\""],
    );
}

#[test]
fn nan_and_infinite_cells() {
    let f = Fixture::new();
    f.edit("EX-001.csv", "S02,0.002,2.0", "S02,0.002,NaN");
    assert_has(
        &f.error(),
        &["EX-001.csv: line 3: column 'x_m': expected a finite number, found \"NaN\""],
    );
    let f = Fixture::new();
    f.edit("EX-001.csv", "S02,0.002", "S02,inf");
    assert_has(
        &f.error(),
        &["EX-001.csv: line 3: column 't_s': expected a finite number"],
    );
}

#[test]
fn empty_time_cell() {
    let f = Fixture::new();
    f.edit("EX-001.csv", "S02,0.002", "S02,");
    assert_has(
        &f.error(),
        &["EX-001.csv: line 3: column 't_s': expected the station time"],
    );
}

#[test]
fn empty_station_cell() {
    let f = Fixture::new();
    f.edit("EX-001.csv", "S02,0.002", ",0.002");
    assert_has(
        &f.error(),
        &["EX-001.csv: line 3: column 'station': expected a station id"],
    );
}

#[test]
fn non_increasing_time() {
    let f = Fixture::new();
    f.edit("EX-001.csv", "S03,0.003", "S03,0.002");
    assert_has(
        &f.error(),
        &[
            "EX-001.csv: line 4: column 't_s'",
            "strictly increasing",
            "0.002 after 0.002 on line 3",
        ],
    );
    let f = Fixture::new();
    f.edit("EX-001.csv", "S04,0.004", "S04,0.0025");
    assert_has(&f.error(), &["line 5", "0.0025 after 0.003 on line 4"]);
}

#[test]
fn empty_table() {
    let f = Fixture::with_csv("station,t_s,x_m\n");
    assert_has(
        &f.error(),
        &[
            "EX-001.csv: line 2",
            "expected at least one data row",
            "found none",
        ],
    );
    let f = Fixture::with_csv("");
    assert_has(
        &f.error(),
        &["EX-001.csv: line 1", "expected a header row", "empty file"],
    );
}

#[test]
fn ragged_row() {
    let f = Fixture::new();
    f.edit(
        "EX-001.csv",
        "S03,0.003,3.0,0.002,,3.0,0.0,,,",
        "S03,0.003,3.0,0.002,,3.0,0.0",
    );
    assert_has(
        &f.error(),
        &[
            "EX-001.csv: line 4",
            "expected 10 fields as in the header, found 7",
        ],
    );
}

#[test]
fn duplicate_station() {
    let f = Fixture::new();
    f.edit("EX-001.csv", "S04,", "S02,");
    assert_has(
        &f.error(),
        &[
            "EX-001.csv: line 5: column 'station'",
            "'S02' appears twice, on line 3 and on line 5",
        ],
    );
}

#[test]
fn unknown_station_is_a_warning() {
    let f = Fixture::new();
    f.edit("EX-001.csv", "S04,", "S99,");
    let shot = f.load().expect("an unknown station is not an error");
    assert_eq!(shot.observations.len(), 4);
    assert_eq!(shot.warnings.len(), 1, "{:?}", shot.warnings);
    assert_has(
        &shot.warnings[0],
        &["EX-001.csv", "line 5", "'S99'", "t-range"],
    );
    assert!(check_summary(&shot).contains("S99"));
}

#[test]
fn angle_out_of_range() {
    // A pitch beyond ±180° is no Z-Y-X angle; beyond ±90° it is the other branch (loads).
    let f = Fixture::new();
    f.edit(
        "EX-001.csv",
        "S02,0.002,2.0,0.001,0.0,2.0,-1.0",
        "S02,0.002,2.0,0.001,0.0,200,-1.0",
    );
    assert_has(
        &f.error(),
        &["EX-001.csv: line 3: column 'pitch_deg': expected a Z-Y-X pitch in [-180, 180] deg"],
    );
    // Yaw and roll may be unwrapped (a turning shell); more than ten turns is a unit slip.
    let f = Fixture::new();
    f.edit(
        "EX-001.csv",
        "S02,0.002,2.0,0.001,0.0,2.0,-1.0",
        "S02,0.002,2.0,0.001,0.0,2.0,-4000",
    );
    assert_has(
        &f.error(),
        &["EX-001.csv: line 3: column 'yaw_deg': expected an angle in [-3600, 3600] deg, found -4000"],
    );
}

#[test]
fn attitude_beyond_ninety_degrees_loads_as_the_principal_branch() {
    let f = Fixture::new();
    f.edit(
        "EX-001.csv",
        "S02,0.002,2.0,0.001,0.0,2.0,-1.0",
        "S02,0.002,2.0,0.001,0.0,120,-1.0",
    );
    let shot = f.load().expect("a pitch of 120° is an attitude");
    let o = &shot.observations[1];
    assert!(o.alternate_branch, "the row was given on the other branch");
    let pitch = o.get(rangefit::input::Channel::Pitch).expect("pitch kept");
    assert!(
        (pitch.to_degrees() - 60.0).abs() < 1e-9,
        "principal pitch is 180° − 120° = 60°, found {}",
        pitch.to_degrees()
    );
}

#[test]
fn negative_or_zero_row_sigma() {
    let f = Fixture::new();
    f.edit("EX-001.csv", ",0.001,\n", ",-0.001,\n");
    assert_has(
        &f.error(),
        &["EX-001.csv: line 2: column 'sigma_pos_m': expected a σ > 0, found -0.001"],
    );
    let f = Fixture::new();
    f.edit("EX-001.csv", ",,0.5\n", ",,0\n");
    assert_has(
        &f.error(),
        &["EX-001.csv: line 3: column 'sigma_ang_deg': expected a σ > 0, found 0"],
    );
}

#[test]
fn binary_garbage_table() {
    let f = Fixture::new();
    f.write(
        "EX-001.csv",
        [
            0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a, 0xff, 0x00, 0xfe,
        ],
    );
    assert_has(&f.error(), &["EX-001.csv", "not UTF-8 text", "line 1"]);
}

// ----------------------------------------------------------------------------------------------
// Shot file.

#[test]
fn non_positive_mass() {
    let f = Fixture::new();
    f.edit("EX-001.toml", "mass_kg = 0.0512", "mass_kg = -1");
    assert_has(
        &f.error(),
        &["EX-001.toml: field 'model.mass_kg': expected a number > 0, found -1"],
    );
    let f = Fixture::new();
    f.edit("EX-001.toml", "mass_kg = 0.0512", "mass_kg = nan");
    assert_has(
        &f.error(),
        &["EX-001.toml: field 'model.mass_kg': expected a finite number > 0"],
    );
}

#[test]
fn missing_inertia() {
    let f = Fixture::new();
    f.edit("EX-001.toml", "ixx_kg_m2 = 2.9e-6\n", "");
    assert_has(
        &f.error(),
        &[
            "EX-001.toml: field 'model.ixx_kg_m2': required, missing",
            "number > 0",
        ],
    );
}

#[test]
fn missing_table_in_shot() {
    let f = Fixture::new();
    f.edit(
        "EX-001.toml",
        "[atmosphere]\npressure_pa = 101325.0\ntemperature_k = 293.15\n",
        "",
    );
    assert_has(
        &f.error(),
        &["EX-001.toml: field 'atmosphere': required, missing"],
    );
}

#[test]
fn bad_atmosphere_and_shot_sigma() {
    let f = Fixture::new();
    f.edit("EX-001.toml", "temperature_k = 293.15", "temperature_k = 0");
    assert_has(
        &f.error(),
        &["EX-001.toml: field 'atmosphere.temperature_k': expected a number > 0"],
    );
    let f = Fixture::new();
    f.edit(
        "EX-001.toml",
        "temperature_k = 293.15",
        "temperature_k = 293.15\nrelative_humidity = 1.5",
    );
    assert_has(
        &f.error(),
        &["field 'atmosphere.relative_humidity': expected a fraction in [0, 1], found 1.5"],
    );
    let f = Fixture::new();
    f.edit("EX-001.toml", "angle_deg = 0.10", "angle_deg = -0.1");
    assert_has(
        &f.error(),
        &["EX-001.toml: field 'sigma.angle_deg': expected a number > 0, found -0.1"],
    );
}

#[test]
fn wrong_type_field() {
    let f = Fixture::new();
    f.edit("EX-001.toml", "mass_kg = 0.0512", "mass_kg = \"heavy\"");
    // In the file's words: a number, not the Rust type behind the field.
    let msg = f.error();
    assert_has(
        &msg,
        &[
            "EX-001.toml: line 6, column",
            "\"heavy\"",
            "expected a number",
        ],
    );
    assert!(!msg.contains("f64"), "{msg}");
}

#[test]
fn unknown_field_in_shot() {
    let f = Fixture::new();
    f.edit("EX-001.toml", "mass_kg = 0.0512", "mas_kg = 0.0512");
    assert_has(
        &f.error(),
        &[
            "EX-001.toml: line 6, column 1",
            "unknown field `mas_kg`",
            "mass_kg",
        ],
    );
}

#[test]
fn missing_measurements_file() {
    let f = Fixture::new();
    std::fs::remove_file(f.path("EX-001.csv")).expect("rm");
    assert_has(
        &f.error(),
        &[
            "EX-001.toml: field 'measurements'",
            "no file at",
            "EX-001.csv",
        ],
    );
}

#[test]
fn unknown_facility() {
    let f = Fixture::new();
    f.edit(
        "EX-001.toml",
        "facility = \"t-range\"",
        "facility = \"no-such-range\"",
    );
    let msg = f.error();
    assert_has(
        &msg,
        &[
            "EX-001.toml: field 'facility'",
            "'no-such-range.toml'",
            "searched:",
            &f.dir.path().display().to_string(),
            "bundled with rangefit: arf-207m, hffaf-23m, spark-200m",
        ],
    );
    // The facilities come with the binary, not from the tree it was built in.
    assert!(!msg.contains(env!("CARGO_MANIFEST_DIR")), "{msg}");
    let f = Fixture::new();
    f.edit(
        "EX-001.toml",
        "facility = \"t-range\"",
        "facility = \"missing.toml\"",
    );
    assert_has(
        &f.error(),
        &["EX-001.toml: field 'facility'", "missing.toml"],
    );
}

#[test]
fn broken_toml_shot() {
    let f = Fixture::new();
    f.edit(
        "EX-001.toml",
        "diameter_m = 0.0254",
        "diameter_m = = 0.0254",
    );
    assert_has(&f.error(), &["EX-001.toml: line 7, column"]);
    let f = Fixture::new();
    f.edit("EX-001.toml", "[atmosphere]", "[atmosphere");
    assert_has(&f.error(), &["EX-001.toml: line 10, column"]);
}

#[test]
fn binary_garbage_shot() {
    let f = Fixture::new();
    f.write("EX-001.toml", b"id = \"EX\"\n\xc3\x28\xff\xfe garbage");
    assert_has(&f.error(), &["EX-001.toml", "not UTF-8 text", "line 2"]);
}

// ----------------------------------------------------------------------------------------------
// Facility file.

#[test]
fn binary_garbage_facility() {
    let f = Fixture::new();
    f.write("t-range.toml", [0u8, 159, 146, 150, 0xff, 7, 8]);
    assert_has(&f.error(), &["t-range.toml", "not UTF-8 text"]);
}

#[test]
fn broken_toml_facility() {
    let f = Fixture::new();
    f.edit("t-range.toml", "x_m = 3.0", "x_m = 3.0.0");
    assert_has(&f.error(), &["t-range.toml: line 15, column"]);
}

#[test]
fn facility_stations_out_of_order() {
    let f = Fixture::new();
    f.edit("t-range.toml", "x_m = 3.0", "x_m = 1.5");
    assert_has(
        &f.error(),
        &[
            "t-range.toml: field 'station[3].x_m'",
            "'S03' at x_m = 1.5",
            "'S02' at x_m = 2",
            "downrange order",
        ],
    );
}

#[test]
fn facility_duplicate_station_id() {
    let f = Fixture::new();
    f.edit("t-range.toml", "id = \"S04\"", "id = \"S02\"");
    assert_has(
        &f.error(),
        &[
            "t-range.toml: field 'station[4].id'",
            "'S02' is already used by station[2]",
        ],
    );
}

#[test]
fn facility_missing_or_bad_fields() {
    let f = Fixture::new();
    f.edit(
        "t-range.toml",
        "[sigma]\nposition_m = 0.0005\nangle_deg = 0.15\n",
        "",
    );
    assert_has(
        &f.error(),
        &["t-range.toml: field 'sigma': required, missing"],
    );
    let f = Fixture::new();
    f.edit("t-range.toml", "position_m = 0.0005", "position_m = 0");
    assert_has(
        &f.error(),
        &["t-range.toml: field 'sigma.position_m': expected a number > 0, found 0"],
    );
    let f = Fixture::new();
    f.edit(
        "t-range.toml",
        "description = \"test range\"",
        "gravity_m_s2 = -9.8",
    );
    assert_has(
        &f.error(),
        &["t-range.toml: field 'gravity_m_s2': expected a number > 0"],
    );
    let f = Fixture::new();
    f.edit("t-range.toml", "name = \"t-range\"\n", "");
    assert_has(
        &f.error(),
        &["t-range.toml: field 'name': required, missing"],
    );
    let f = Fixture::new();
    f.write(
        "t-range.toml",
        "name = \"t-range\"\n[sigma]\nposition_m = 0.001\nangle_deg = 0.1\n",
    );
    assert_has(
        &f.error(),
        &["t-range.toml: field 'station': expected at least one [[station]]"],
    );
}

#[test]
fn facility_gas() {
    let f = Fixture::new();
    let gas = "[gas]\nr_gas_j_kg_k = 2077.1\ngamma = 1.667\nsutherland_c1 = 1.5e-6\nsutherland_s_k = 79.4\n";
    f.edit("t-range.toml", "[[station]]", &format!("{gas}[[station]]"));
    f.edit(
        "EX-001.toml",
        "temperature_k = 293.15",
        "temperature_k = 293.15\nrelative_humidity = 0.4",
    );
    let shot = f.load().expect("helium range");
    assert_eq!(shot.atmosphere.gas.r_gas_j_kg_k, 2077.1);
    assert_eq!(shot.atmosphere.relative_humidity, None);
    assert_has(&shot.warnings.join("\n"), &["relative_humidity", "not air"]);

    let f = Fixture::new();
    f.edit(
        "t-range.toml",
        "[[station]]",
        &format!("{}[[station]]", gas.replace("1.667", "0.9")),
    );
    assert_has(
        &f.error(),
        &["t-range.toml: field 'gas.gamma': expected a ratio of specific heats > 1"],
    );
}

#[test]
fn unknown_field_in_facility() {
    let f = Fixture::new();
    f.edit("t-range.toml", "x_m = 2.0", "xm = 2.0");
    assert_has(
        &f.error(),
        &["t-range.toml: line 12, column 1", "unknown field `xm`"],
    );
}

// ----------------------------------------------------------------------------------------------
// Never a panic.

/// Mutations of a byte string: replace, insert or delete at a position (taken modulo the length).
fn mutate(base: &[u8], edits: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut v = base.to_vec();
    for &(pos, kind, byte) in edits {
        let i = if v.is_empty() { 0 } else { pos % v.len() };
        match kind % 3 {
            0 if !v.is_empty() => v[i] = byte,
            1 => v.insert(i, byte),
            _ if !v.is_empty() => {
                v.remove(i);
            }
            _ => {}
        }
    }
    v
}

/// Bytes that make CSV and TOML interesting.
fn interesting_byte() -> impl Strategy<Value = u8> {
    prop_oneof![
        Just(b','),
        Just(b'\n'),
        Just(b'"'),
        Just(b'='),
        Just(b'['),
        Just(b'.'),
        Just(b'-'),
        Just(b'e'),
        Just(b'n'),
        Just(b'0'),
        Just(b'9'),
        any::<u8>(),
    ]
}

proptest! {
    #![proptest_config(common::proptest_config(200))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let f = Fixture::new();
        f.write("EX-001.csv", &bytes);
        let _ = f.load();
        f.write("EX-001.toml", &bytes);
        let _ = f.load();
        let f = Fixture::new();
        f.write("t-range.toml", &bytes);
        let _ = f.load();
    }

    #[test]
    fn mutated_csv_never_panics(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), interesting_byte()), 1..12)
    ) {
        let f = Fixture::new();
        f.write("EX-001.csv", mutate(CSV.as_bytes(), &edits));
        if let Err(e) = f.load() {
            // Whatever fails names a file.
            let msg = e.to_string();
            prop_assert!(msg.contains("EX-001.csv") || msg.contains("EX-001.toml"), "{}", msg);
        }
    }

    #[test]
    fn mutated_toml_never_panics(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), interesting_byte()), 1..8)
    ) {
        let f = Fixture::new();
        f.write("EX-001.toml", mutate(SHOT.as_bytes(), &edits));
        let _ = f.load();
        let f = Fixture::new();
        f.write("t-range.toml", mutate(FACILITY.as_bytes(), &edits));
        let _ = f.load();
    }
}

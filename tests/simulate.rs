//! Synthetic shots (`rangefit simulate`): the truth against the reference shots (`val_*`), seeded
//! determinism and noise statistics, missing cells and outliers, the written files read back by the
//! shot loader, and bad specs.

mod common;
use common::{reference_dir, simulate_spec_file};

use rangefit::input::{load_shot, Channel, Facility, FacilityLocation, Sigma, Station};
use rangefit::physics::frames::wrap_pi;
use rangefit::physics::Gas;
use rangefit::simulate::synth::{
    load_spec, resolve_facility, simulate_shot, SimulationSpec, SynthError, TruthFile,
};
use rangefit::simulate::write::write_shot;
use std::path::{Path, PathBuf};

/// Position agreement with the reference rows: 1e-5 m (the noise is 5e-4 m).
const POSITION_TOL_M: f64 = 1e-5;
/// Angle agreement with the reference rows: 1e-4 deg (the noise is 0.1–0.15 deg).
const ANGLE_TOL_DEG: f64 = 1e-4;
/// Crossing-time agreement: 1e-5 m at ~900 m/s is ~1e-8 s.
const TIME_TOL_S: f64 = 1e-8;

/// The REF-CAP-01 truth case as a spec file, its facility given by absolute path.
fn ref_cap_spec_text() -> String {
    let facility = reference_dir().join("ref-arf-207m.toml");
    format!(
        r#"
id = "SIM-CAP"
facility = "{}"
seed = 11
mach_ref = 2.5
t_max_s = 3.0

[model]
mass_kg = 0.62
diameter_m = 0.05
ixx_kg_m2 = 0.00016
iyy_kg_m2 = 0.00011
xcg_m = 0.0135

[atmosphere]
pressure_pa = 101325.0
temperature_k = 293.15

[aero]
CA = [[1.55, 0, 0], [-1.2, 2, 0], [0.04, 0, 1]]
CN = [[0.25, 1, 0]]
Cm = [[-0.12, 1, 0], [0.05, 3, 0]]
Cmqs = [[0.15, 0, 0], [-8.0, 2, 0]]

[sigma]
position_m = 0.0005
angle_deg = 0.15

[initial]
t_s = 0.0
x_m = 0.0
y_m = 0.01
z_m = -0.02
vx_m_s = 961.0495374953363
vy_m_s = 0.3
vz_m_s = -1.0
pitch_deg = 6.0
yaw_deg = 3.0
roll_deg = 0.0
p_rad_s = 0.0
q_rad_s = 3.0
r_rad_s = -4.0
"#,
        facility.display()
    )
}

fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn read_truth(path: &Path) -> TruthFile {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn val_truth_rows_match_reference_capsule() {
    let dir = tempfile::tempdir().unwrap();
    let spec_path = write_spec(dir.path(), "SIM-CAP.spec.toml", &ref_cap_spec_text());
    let out = dir.path().join("out");
    let written = simulate_spec_file(&spec_path, &out);

    let ours = read_truth(&written.truth);
    let reference: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(reference_dir().join("REF-CAP-01.truth.json")).unwrap(),
    )
    .unwrap();
    let ref_rows = reference["rows"].as_array().unwrap();
    assert_eq!(ours.rows.len(), ref_rows.len());
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert!((ours.rho - f(&reference, "rho")).abs() < 1e-12 * ours.rho);
    assert!((ours.speed_of_sound - f(&reference, "speed_of_sound")).abs() < 1e-9);
    let (mut dp, mut da, mut dt) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b) in ours.rows.iter().zip(ref_rows) {
        assert_eq!(a.station, b["station"].as_str().unwrap());
        dt = dt.max((a.t_s - f(b, "t_s")).abs());
        for (x, k) in [(a.x_m, "x_m"), (a.y_m, "y_m"), (a.z_m, "z_m")] {
            dp = dp.max((x - f(b, k)).abs());
        }
        for (x, k) in [
            (a.pitch_deg, "pitch_deg"),
            (a.yaw_deg, "yaw_deg"),
            (a.roll_deg, "roll_deg"),
            (a.alpha_t_deg, "alpha_t_deg"),
        ] {
            da = da.max(wrap_pi((x - f(b, k)).to_radians()).abs().to_degrees());
        }
        assert!((a.mach - f(b, "mach")).abs() < 1e-7);
    }
    println!("max |Δt| = {dt:.3e} s, |Δpos| = {dp:.3e} m, |Δangle| = {da:.3e} deg");
    assert!(dt < TIME_TOL_S, "times differ by {dt} s");
    assert!(dp < POSITION_TOL_M, "positions differ by {dp} m");
    assert!(da < ANGLE_TOL_DEG, "angles differ by {da} deg");

    // The facility was given by path: a copy sits beside the shot, referenced by file name, and
    // the truth file's case reads back as a spec from there.
    assert_eq!(written.facility_reference, "ref-arf-207m.toml");
    assert_eq!(written.facility_copy, Some(out.join("ref-arf-207m.toml")));
    assert_eq!(ours.case.facility, "ref-arf-207m.toml");
    let mut case = ours.case.clone();
    case.path = out.join("case.toml");
    assert_eq!(resolve_facility(&case).unwrap().stations.len(), 48);
    // Writing again into the same folder finds the identical copy and keeps it.
    simulate_spec_file(&spec_path, &out);
}

#[test]
fn regress_same_seed_same_bytes_other_seed_other_noise() {
    let dir = tempfile::tempdir().unwrap();
    let spec_path = write_spec(dir.path(), "s.toml", &ref_cap_spec_text());
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let wa = simulate_spec_file(&spec_path, &a);
    let wb = simulate_spec_file(&spec_path, &b);
    for (x, y) in [
        (&wa.shot, &wb.shot),
        (&wa.table, &wb.table),
        (&wa.truth, &wb.truth),
    ] {
        assert_eq!(
            std::fs::read(x).unwrap(),
            std::fs::read(y).unwrap(),
            "{x:?}"
        );
    }
    // No temporary files are left behind.
    for entry in std::fs::read_dir(&a).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "{name}");
    }

    let mut spec = load_spec(&spec_path).unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let s11 = simulate_shot(&spec, &facility).unwrap();
    spec.seed = 12;
    let s12 = simulate_shot(&spec, &facility).unwrap();
    assert_eq!(
        s11.truth, s12.truth,
        "the truth does not depend on the seed"
    );
    let differing = s11
        .rows
        .iter()
        .zip(&s12.rows)
        .filter(|(p, q)| p.y_m != q.y_m && p.pitch_deg != q.pitch_deg)
        .count();
    assert_eq!(differing, s11.rows.len(), "another seed changes every cell");
}

/// A synthetic facility of `n` stations 1 m apart from 1 m.
fn facility_of(n: usize) -> Facility {
    Facility {
        name: "synthetic".into(),
        description: "built in code".into(),
        gravity_m_s2: 9.80665,
        gas: Gas::DRY_AIR,
        sigma: Sigma {
            position_m: 0.0005,
            angle_rad: 0.15f64.to_radians(),
        },
        stations: (1..=n)
            .map(|i| Station {
                id: format!("T{i:03}"),
                x_m: i as f64,
            })
            .collect(),
        location: FacilityLocation::File(PathBuf::from("synthetic.toml")),
    }
}

fn spec_from(text: &str) -> SimulationSpec {
    toml::from_str(text).unwrap()
}

/// A spec for [`facility_of`] (roll measured, the facility's σ), with extra top-level keys `top`
/// and extra tables `tail` appended.
fn synthetic_spec(top: &str, tail: &str) -> SimulationSpec {
    let base = ref_cap_spec_text()
        .replace("[sigma]\nposition_m = 0.0005\nangle_deg = 0.15\n", "")
        .replace(
            "seed = 11",
            &format!("seed = 5\nmeasure_roll = true\n{top}"),
        );
    spec_from(&format!("{base}\n{tail}"))
}

#[test]
fn regress_noise_statistics() {
    let n = 200;
    let facility = facility_of(n);
    let spec = synthetic_spec("", "");
    let shot = simulate_shot(&spec, &facility).unwrap();
    assert_eq!(shot.rows.len(), n);
    // σ defaults to the facility's.
    assert_eq!(shot.sigma, facility.sigma);
    let sigma_of = |c: Channel| {
        if c.is_angle() {
            facility.sigma.angle_rad.to_degrees()
        } else {
            facility.sigma.position_m
        }
    };
    let stats = |z: &[f64]| {
        let m = z.iter().sum::<f64>() / z.len() as f64;
        let v = z.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (z.len() - 1) as f64;
        (m, v.sqrt())
    };
    // Normalised residuals z = (noisy − truth)/σ are N(0, 1): the sample mean has standard error
    // 1/√n and the sample std about 1/√(2n); 4 standard errors makes a false failure (for a fixed
    // seed, a regression anyway) a ~6e-5 event per check.
    let mut pooled = Vec::new();
    for c in Channel::ALL {
        let z: Vec<f64> = shot
            .rows
            .iter()
            .zip(&shot.truth)
            .map(|(r, t)| {
                let d = r.get(c).unwrap() - t.get(c);
                let d = if c.is_angle() {
                    wrap_pi(d.to_radians()).to_degrees()
                } else {
                    d
                };
                d / sigma_of(c)
            })
            .collect();
        let (m, s) = stats(&z);
        let k = z.len() as f64;
        println!("{}: mean {m:.3}, std {s:.3}", c.column());
        assert!(m.abs() < 4.0 / k.sqrt(), "{}: mean {m}", c.column());
        assert!(
            (s - 1.0).abs() < 4.0 / (2.0 * k).sqrt(),
            "{}: std {s}",
            c.column()
        );
        pooled.extend(z);
    }
    let (m, s) = stats(&pooled);
    let k = pooled.len() as f64;
    assert!(m.abs() < 4.0 / k.sqrt(), "pooled mean {m}");
    assert!((s - 1.0).abs() < 4.0 / (2.0 * k).sqrt(), "pooled std {s}");
    // Channels are independent: the correlation of x and y noise is ~N(0, 1/n).
    let zx: Vec<f64> = shot
        .rows
        .iter()
        .zip(&shot.truth)
        .map(|(r, t)| (r.x_m.unwrap() - t.x_m) / facility.sigma.position_m)
        .collect();
    let zy: Vec<f64> = shot
        .rows
        .iter()
        .zip(&shot.truth)
        .map(|(r, t)| (r.y_m.unwrap() - t.y_m) / facility.sigma.position_m)
        .collect();
    let r = zx.iter().zip(&zy).map(|(a, b)| a * b).sum::<f64>() / n as f64;
    assert!(r.abs() < 4.0 / (n as f64).sqrt(), "x–y correlation {r}");
}

#[test]
fn regress_missing_cells_and_outliers_land_where_specified() {
    let facility = facility_of(200);
    let clean = simulate_shot(&synthetic_spec("", ""), &facility).unwrap();
    let spec = synthetic_spec(
        "missing_fraction = 0.3",
        r#"
[[missing]]
station = "T003"
channel = "pitch_deg"

[[missing]]
station = "T004"
channel = "x_m"

[[outlier]]
station = "T010"
channel = "yaw_deg"
offset = 2.0

[[outlier]]
station = "T011"
channel = "z_m"
offset = -0.01

[[outlier]]
station = "T012"
channel = "roll_deg"
offset = 179.0
"#,
    );
    let shot = simulate_shot(&spec, &facility).unwrap();
    let row = |id: &str| shot.rows.iter().find(|r| r.station == id).unwrap();
    let clean_row = |id: &str| clean.rows.iter().find(|r| r.station == id).unwrap();
    assert_eq!(row("T003").pitch_deg, None);
    assert_eq!(row("T004").x_m, None);
    // Outliers are the noisy value plus the offset (the noise itself is unchanged by the options),
    // and are never dropped at random.
    let d = row("T010").yaw_deg.unwrap() - clean_row("T010").yaw_deg.unwrap();
    assert!((d - 2.0).abs() < 1e-12, "{d}");
    let d = row("T011").z_m.unwrap() - clean_row("T011").z_m.unwrap();
    assert!((d + 0.01).abs() < 1e-12, "{d}");
    let r = row("T012").roll_deg.unwrap();
    assert!(r > -180.0 && r <= 180.0, "wrapped: {r}");
    let d = wrap_pi((r - clean_row("T012").roll_deg.unwrap() - 179.0).to_radians());
    assert!(d.abs() < 1e-12);
    // Every cell not dropped keeps its clean-shot value, apart from the outliers.
    let mut dropped = 0;
    let mut cells = 0;
    for (a, b) in shot.rows.iter().zip(&clean.rows) {
        assert_eq!(a.t_s, b.t_s);
        for c in Channel::ALL {
            let explicit = matches!(
                (a.station.as_str(), c),
                ("T003", Channel::Pitch) | ("T004", Channel::X)
            );
            let outlier = matches!(
                (a.station.as_str(), c),
                ("T010", Channel::Yaw) | ("T011", Channel::Z) | ("T012", Channel::Roll)
            );
            match a.get(c) {
                None if !explicit => dropped += 1,
                Some(v) if !outlier => assert_eq!(Some(v), b.get(c)),
                _ => {}
            }
            if !explicit && !outlier {
                cells += 1;
            }
        }
    }
    // 1195 cells, each dropped with p = 0.3: binomial std √(n p (1−p)) ≈ 15.8; allow 4 of them.
    let expected = 0.3 * cells as f64;
    let sd = (cells as f64 * 0.3 * 0.7).sqrt();
    assert!(
        (dropped as f64 - expected).abs() < 4.0 * sd,
        "{dropped} of {cells} dropped"
    );

    // The written table leaves those cells empty.
    let dir = tempfile::tempdir().unwrap();
    let mut spec = spec;
    spec.facility = "synthetic".into();
    let fac_path = dir.path().join("facility-src").join("synthetic.toml");
    std::fs::create_dir_all(fac_path.parent().unwrap()).unwrap();
    std::fs::write(&fac_path, facility_toml(&facility)).unwrap();
    let mut facility = facility;
    facility.location = FacilityLocation::File(fac_path);
    let written = write_shot(&shot, &spec, &facility, dir.path()).unwrap();
    let text = std::fs::read_to_string(&written.table).unwrap();
    let line = text.lines().find(|l| l.starts_with("T003,")).unwrap();
    assert_eq!(line.split(',').nth(5), Some(""), "{line}");
    let line = text.lines().find(|l| l.starts_with("T004,")).unwrap();
    assert_eq!(line.split(',').nth(2), Some(""), "{line}");
}

/// A facility file for a facility built in code.
fn facility_toml(f: &Facility) -> String {
    let mut s = format!(
        "name = \"{}\"\n[sigma]\nposition_m = {}\nangle_deg = {}\n",
        f.name,
        f.sigma.position_m,
        f.sigma.angle_rad.to_degrees()
    );
    for st in &f.stations {
        s.push_str(&format!(
            "[[station]]\nid = \"{}\"\nx_m = {:?}\n",
            st.id, st.x_m
        ));
    }
    s
}

#[test]
fn regress_written_shot_loads_and_matches() {
    let dir = tempfile::tempdir().unwrap();
    let facility = facility_of(30);
    let fac_dir = dir.path().join("ranges");
    std::fs::create_dir_all(&fac_dir).unwrap();
    std::fs::write(fac_dir.join("synthetic.toml"), facility_toml(&facility)).unwrap();
    let text = ref_cap_spec_text()
        .replace(
            &format!(
                "facility = \"{}\"",
                reference_dir().join("ref-arf-207m.toml").display()
            ),
            "facility = \"synthetic\"",
        )
        .replace("seed = 11", "seed = 9\nmeasure_roll = true")
        + "\n[[missing]]\nstation = \"T007\"\nchannel = \"roll_deg\"\n";
    // The facility is found by name from the spec's folder (the spec sits beside it).
    let spec_path = write_spec(&fac_dir, "SIM-CAP.toml", &text);
    let out = dir.path().join("shots");
    let spec = load_spec(&spec_path).unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let shot = simulate_shot(&spec, &facility).unwrap();
    let written = write_shot(&shot, &spec, &facility, &out).unwrap();
    // Not found by name from the output folder: copied beside the shot.
    assert_eq!(written.facility_reference, "synthetic.toml");

    let loaded = load_shot(&written.shot).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    assert_eq!(loaded.id, "SIM-CAP");
    assert_eq!(loaded.facility.name, "synthetic");
    assert_eq!(loaded.facility.stations, facility.stations);
    assert_eq!(loaded.body.mass_kg, 0.62);
    assert_eq!(loaded.body.iyy_kg_m2, 0.00011);
    assert_eq!(loaded.body.izz_kg_m2, 0.00011);
    assert_eq!(loaded.body.xcg_m, Some(0.0135));
    assert_eq!(loaded.atmosphere.pressure_pa, 101325.0);
    assert_eq!(loaded.observations.len(), shot.rows.len());
    for (o, r) in loaded.observations.iter().zip(&shot.rows) {
        assert_eq!(o.station, r.station);
        // Written to 1e-10 s, 1e-7 m, 1e-6 deg: agreement to half of that (plus rounding).
        assert!((o.t_s - r.t_s).abs() <= 0.5e-10 + 1e-15, "{}", o.station);
        for c in Channel::ALL {
            match (o.get(c), r.get(c)) {
                (None, None) => {}
                (Some(v), Some(w)) if c.is_angle() => {
                    assert!((v.to_degrees() - w).abs() <= 0.5e-6 + 1e-12)
                }
                (Some(v), Some(w)) => assert!((v - w).abs() <= 0.5e-7 + 1e-15),
                (v, w) => panic!("{} {}: {v:?} vs {w:?}", o.station, c.column()),
            }
            let sigma = if c.is_angle() {
                shot.sigma.angle_rad
            } else {
                shot.sigma.position_m
            };
            assert!((o.sigma[c.index()] - sigma).abs() < 1e-12 * sigma);
        }
    }
    assert_eq!(loaded.observations[6].get(Channel::Roll), None);
    assert_eq!(loaded.count(Channel::Roll), 29);
}

fn spec_error(dir: &Path, name: &str, text: &str) -> String {
    let path = write_spec(dir, name, text);
    let result: Result<_, SynthError> = load_spec(&path).and_then(|spec| {
        let facility = resolve_facility(&spec)?;
        simulate_shot(&spec, &facility)
    });
    match result {
        Ok(_) => panic!("{name}: expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_spec_unknown_field() {
    let dir = tempfile::tempdir().unwrap();
    let text = ref_cap_spec_text().replace("mach_ref = 2.5", "mach_ref = 2.5\nmach_rev = 2.5");
    let msg = spec_error(dir.path(), "typo.toml", &text);
    assert!(
        msg.contains("typo.toml") && msg.contains("mach_rev") && msg.contains("line 6"),
        "{msg}"
    );
    let text = ref_cap_spec_text().replace("xcg_m = 0.0135", "xcg_m = 0.0135\nizz = 1.0");
    let msg = spec_error(dir.path(), "typo2.toml", &text);
    assert!(msg.contains("typo2.toml") && msg.contains("izz"), "{msg}");
}

#[test]
fn bad_spec_unknown_facility() {
    let dir = tempfile::tempdir().unwrap();
    let text = ref_cap_spec_text().replace(
        &reference_dir()
            .join("ref-arf-207m.toml")
            .display()
            .to_string(),
        "no-such-range",
    );
    let msg = spec_error(dir.path(), "nofac.toml", &text);
    assert!(
        msg.contains("nofac.toml") && msg.contains("facility") && msg.contains("no-such-range"),
        "{msg}"
    );
}

#[test]
fn bad_spec_station_not_reached() {
    let dir = tempfile::tempdir().unwrap();
    let text = ref_cap_spec_text().replace("t_max_s = 3.0", "t_max_s = 0.05");
    let msg = spec_error(dir.path(), "short.toml", &text);
    assert!(
        msg.contains("short.toml") && msg.contains("'t_max_s'") && msg.contains("not reached"),
        "{msg}"
    );
}

#[test]
fn bad_spec_fields_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("mass_kg = 0.62", "mass_kg = -0.62", "model.mass_kg"),
        (
            "[sigma]\nposition_m = 0.0005",
            "[sigma]\nposition_m = 0.0",
            "sigma.position_m",
        ),
        ("Cmqs = ", "Cxx = [[1.0, 0, 0]]\nCmqs = ", "aero"),
        ("x_m = 0.0\n", "x_m = 50.0\n", "initial.x_m"),
        (
            "seed = 11",
            "seed = 11\nstations = [\"S001\", \"S999\"]",
            "stations[2]",
        ),
        (
            "r_rad_s = -4.0\n",
            "r_rad_s = -4.0\n[[missing]]\nstation = \"S001\"\nchannel = \"roll_deg\"\n",
            "missing[1].channel",
        ),
        (
            "r_rad_s = -4.0\n",
            "r_rad_s = -4.0\n[[outlier]]\nstation = \"S001\"\nchannel = \"pitch\"\noffset = 1.0\n",
            "outlier[1].channel",
        ),
        (
            "seed = 11",
            "seed = 11\nmissing_fraction = 1.5",
            "missing_fraction",
        ),
    ];
    for (n, (from, to, field)) in cases.iter().enumerate() {
        let text = ref_cap_spec_text().replacen(from, to, 1);
        assert_ne!(
            text,
            ref_cap_spec_text(),
            "case {n}: {from:?} not in the spec"
        );
        let name = format!("bad{n}.toml");
        let msg = spec_error(dir.path(), &name, &text);
        assert!(
            msg.contains(&name) && msg.contains(&format!("field '{field}'")),
            "case {n}: {msg}"
        );
    }
}

/// The `[scatter]` table used below: C_mqs's α_t² term relative, C_A0 absolute.
const SCATTER: &str = r#"
[scatter]
"Cmqs.a2" = { relative = 0.10 }
"CA.a0" = { sigma = 0.015 }
"#;

/// The drawn value of `key` in a spec's true terms.
fn drawn(spec: &SimulationSpec, key: &str) -> f64 {
    let (_, population) = spec.true_aero().unwrap();
    population
        .unwrap()
        .draws
        .iter()
        .find(|d| d.key == key)
        .unwrap()
        .value
}

#[test]
fn regress_scatter_draws_are_seeded() {
    let spec = synthetic_spec("", SCATTER);
    let (aero, population) = spec.true_aero().unwrap();
    let population = population.unwrap();
    assert_eq!(spec.true_aero().unwrap().0, aero, "same seed, same draws");
    assert_eq!(population.seed, spec.seed);
    assert_eq!(population.aero, spec.aero);
    let keys: Vec<&str> = population.draws.iter().map(|d| d.key.as_str()).collect();
    assert_eq!(keys, ["CA.a0", "Cmqs.a2"]);
    // The drawn terms replace the stated ones in place; the other terms are untouched.
    assert_eq!(aero["CA"][0][0], population.draws[0].value);
    assert_eq!(aero["Cmqs"][1][0], population.draws[1].value);
    assert_eq!(aero["Cmqs"][0], spec.aero["Cmqs"][0]);
    assert_eq!(aero["Cm"], spec.aero["Cm"]);
    assert_eq!(population.draws[1].sigma, 0.8);
    assert_eq!(population.draws[0].sigma, 0.015);
    for d in &population.draws {
        assert_ne!(d.value, d.stated, "{}", d.key);
    }

    // Another spec seed, other draws; a table seed fixes them whatever the spec's seed.
    let other = reseeded(synthetic_spec("", SCATTER), 6);
    assert_ne!(drawn(&other, "CA.a0"), drawn(&spec, "CA.a0"));
    assert_ne!(drawn(&other, "Cmqs.a2"), drawn(&spec, "Cmqs.a2"));
    let fixed = format!("{SCATTER}seed = 5\n");
    let a = synthetic_spec("", &fixed);
    let b = reseeded(synthetic_spec("", &fixed), 6);
    assert_eq!(a.true_aero().unwrap().0, b.true_aero().unwrap().0);
    assert_eq!(
        drawn(&a, "CA.a0"),
        drawn(&spec, "CA.a0"),
        "table seed 5 = spec seed 5"
    );

    // A term's draw does not depend on the other entries (each has its own stream).
    let alone = synthetic_spec("", "[scatter]\n\"Cmqs.a2\" = { relative = 0.10 }\n");
    assert_eq!(drawn(&alone, "Cmqs.a2"), drawn(&spec, "Cmqs.a2"));
}

/// `spec` with another seed.
fn reseeded(mut spec: SimulationSpec, seed: u64) -> SimulationSpec {
    spec.seed = seed;
    spec
}

/// Measured − true agreement of the same noise draw added to two different true values: the
/// rounding of the sums, a few ulps of values up to 50 m (7e-15 m each) or 180° (3e-14° each).
const SAME_NOISE_TOL_M: f64 = 1e-12;
/// See [`SAME_NOISE_TOL_M`].
const SAME_NOISE_TOL_DEG: f64 = 1e-10;

#[test]
fn regress_scatter_leaves_the_noise_unchanged() {
    let facility = facility_of(40);
    let plain = simulate_shot(&synthetic_spec("", ""), &facility).unwrap();
    let scattered = simulate_shot(&synthetic_spec("", SCATTER), &facility).unwrap();
    assert!(plain.population.is_none());
    assert_eq!(plain.aero, synthetic_spec("", "").aero);
    assert_ne!(
        plain.truth, scattered.truth,
        "the drawn terms change the flight"
    );
    for ((p, pt), (s, st)) in plain
        .rows
        .iter()
        .zip(&plain.truth)
        .zip(scattered.rows.iter().zip(&scattered.truth))
    {
        for c in Channel::ALL {
            let (dp, ds) = (p.get(c).unwrap() - pt.get(c), s.get(c).unwrap() - st.get(c));
            if c.is_angle() {
                let d = wrap_pi((dp - ds).to_radians()).to_degrees();
                assert!(
                    d.abs() < SAME_NOISE_TOL_DEG,
                    "{} {}: {d}",
                    p.station,
                    c.column()
                );
            } else {
                assert!(
                    (dp - ds).abs() < SAME_NOISE_TOL_M,
                    "{} {}",
                    p.station,
                    c.column()
                );
            }
        }
    }
}

#[test]
fn regress_scatter_truth_file_holds_the_draws_and_the_population() {
    let dir = tempfile::tempdir().unwrap();
    let text = ref_cap_spec_text() + SCATTER;
    let spec_path = write_spec(dir.path(), "SIM-CAP.toml", &text);
    let out = dir.path().join("out");
    let written = simulate_spec_file(&spec_path, &out);
    let truth = read_truth(&written.truth);
    let spec = load_spec(&spec_path).unwrap();
    let (drawn_aero, population) = spec.true_aero().unwrap();
    // The case is the shot's own (drawn) terms and no scatter: a spec of exactly this shot.
    assert_eq!(truth.case.aero, drawn_aero);
    assert_eq!(truth.case.scatter, None);
    assert_eq!(truth.population, population);
    assert_eq!(truth.population.as_ref().unwrap().aero, spec.aero);
    let mut case = truth.case.clone();
    case.path = out.join("case.toml");
    let again = simulate_shot(&case, &resolve_facility(&case).unwrap()).unwrap();
    assert_eq!(again.truth, truth.rows);
    // A truth file without scatter has no population field at all (older readers unchanged).
    let plain = write_spec(dir.path(), "plain.toml", &ref_cap_spec_text());
    let written = simulate_spec_file(&plain, &dir.path().join("plain"));
    let json = std::fs::read_to_string(&written.truth).unwrap();
    assert!(!json.contains("population") && !json.contains("scatter"));
}

#[test]
fn regress_scatter_has_the_stated_sigma() {
    // 2000 draws of a relative 10 % scatter of Cmqs.a2 = −8 (σ = 0.8) and an absolute 0.015 of
    // CA.a0, one per spec seed. For n normal draws the sample mean has standard error σ/√n and
    // the sample standard deviation σ/√(2(n − 1)) (1.6 % here); 4 standard errors (6.3 % on σ)
    // makes a false failure a ~6e-5 event per check, and the seeds are fixed anyway.
    let n = 2000;
    let (mut cmqs, mut ca) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let base = synthetic_spec("", SCATTER);
    for seed in 0..n as u64 {
        let spec = reseeded(base.clone(), seed);
        cmqs.push(drawn(&spec, "Cmqs.a2"));
        ca.push(drawn(&spec, "CA.a0"));
    }
    let k = n as f64;
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / k;
        let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0)).sqrt();
        (m, s)
    };
    for (name, v, stated, sigma) in [("Cmqs.a2", &cmqs, -8.0, 0.8), ("CA.a0", &ca, 1.55, 0.015)] {
        let (m, s) = stats(v);
        println!("{name}: mean {m:.5} (stated {stated}), σ {s:.5} (stated {sigma})");
        assert!(
            (m - stated).abs() < 4.0 * sigma / k.sqrt(),
            "{name}: mean {m}"
        );
        assert!(
            (s / sigma - 1.0).abs() < 4.0 / (2.0 * (k - 1.0)).sqrt(),
            "{name}: σ {s}"
        );
    }
    // The two terms' draws are independent: their correlation is ~N(0, 1/n).
    let ((mc, sc), (ma, sa)) = (stats(&cmqs), stats(&ca));
    let r = cmqs
        .iter()
        .zip(&ca)
        .map(|(x, y)| (x - mc) * (y - ma))
        .sum::<f64>()
        / ((k - 1.0) * sc * sa);
    assert!(r.abs() < 4.0 / k.sqrt(), "correlation {r}");
}

#[test]
fn bad_spec_scatter_entries_are_named() {
    let dir = tempfile::tempdir().unwrap();
    // (table body, field named)
    let cases = [
        ("\"Cm.a5\" = { relative = 0.1 }", "scatter.\"Cm.a5\""),
        ("\"Cx.a0\" = { relative = 0.1 }", "scatter.\"Cx.a0\""),
        (
            "\"Cm.a1\" = { relative = 0.1, sigma = 0.5 }",
            "scatter.\"Cm.a1\"",
        ),
        ("\"Cm.a1\" = {}", "scatter.\"Cm.a1\""),
        (
            "\"Cm.a1\" = { relative = -0.1 }",
            "scatter.\"Cm.a1\".relative",
        ),
        ("\"Cm.a1\" = { sigma = nan }", "scatter.\"Cm.a1\".sigma"),
        ("\"Cm.a1\" = { sigma = inf }", "scatter.\"Cm.a1\".sigma"),
        (
            "\"Cm.a1\" = { relative = 0.1 }\n\"Cm.a1m0\" = { relative = 0.1 }",
            "scatter.\"Cm.a1m0\"",
        ),
    ];
    for (n, (body, field)) in cases.iter().enumerate() {
        let text = format!("{}\n[scatter]\n{body}\n", ref_cap_spec_text());
        let name = format!("scatter{n}.toml");
        let msg = spec_error(dir.path(), &name, &text);
        assert!(
            msg.contains(&name) && msg.contains(&format!("field '{field}'")),
            "case {n}: {msg}"
        );
    }
    // Keys the file format does not know are errors at their own line (the one after `[scatter]`).
    let table_line = ref_cap_spec_text().lines().count() + 2;
    for (n, (body, word)) in [
        ("\"Cm.a1\" = { relativ = 0.1 }", "relativ"),
        ("seeed = 7", "expected a table"),
        ("\"Cm.a1\" = 0.1", "expected a table"),
    ]
    .iter()
    .enumerate()
    {
        let text = format!("{}\n[scatter]\n{body}\n", ref_cap_spec_text());
        let name = format!("scatter-key{n}.toml");
        let msg = spec_error(dir.path(), &name, &text);
        assert!(
            msg.contains(&name)
                && msg.contains(word)
                && msg.contains(&format!("line {}", table_line + 1)),
            "case {n}: {msg}"
        );
    }
}

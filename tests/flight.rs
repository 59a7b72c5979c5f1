//! `rangefit flight`: the 6-DoF entry against the linear theory's closed form, the energy-method
//! envelope against the 6-DoF, the sampled spread against the delta method, determinism, and the
//! flight file's errors.

use rangefit::fit::result::group::Uncertainty;
use rangefit::flight::atmosphere::{PlanetAtmosphere, MARS_AIR};
use rangefit::flight::file::{load_flight, parse_flight, AeroSpec};
use rangefit::flight::result::FlightCase;
use rangefit::flight::sim::{fly, fly_with};
use rangefit::flight::{fly_all, Entry, FlightSettings, Planet, Stop, Vehicle};
use rangefit::physics::{AeroModel, Coefficient, Term};
use std::path::Path;
use std::process::Command;

const EXAMPLE: &str = "ranges/flight/mars-entry.flight.toml";

fn vehicle() -> Vehicle {
    Vehicle {
        mass_kg: 3300.0,
        diameter_m: 4.5,
        ixx_kg_m2: 5500.0,
        iyy_kg_m2: 4200.0,
        xcg_m: None,
    }
}

fn term(coefficient: Coefficient, alpha_power: u32, value: f64) -> Term {
    Term {
        coefficient,
        alpha_power,
        mach_power: 0,
        alpha_form: Default::default(),
        value,
    }
}

/// Constant coefficients: `C_A`, `C_Nα`, `C_mα`, `C_mqs`.
fn linear_model(ca: f64, cna: f64, cma: f64, cmqs: f64) -> AeroModel {
    AeroModel {
        mach_ref: 0.0,
        terms: vec![
            term(Coefficient::CA, 0, ca),
            term(Coefficient::CN, 1, cna),
            term(Coefficient::Cm, 1, cma),
            term(Coefficient::Cmqs, 0, cmqs),
        ],
        tables: vec![],
        mach_limits: None,
    }
}

/// The closed form of the planar amplitude of a ballistic entry with constant coefficients in an
/// exponential atmosphere, gravity and the planet's curvature neglected:
///
/// - the speed is Allen & Eggers' (NACA TR-1381, 1958),
///   `V(h) = V_E exp(−(C_D S ρ₀ H)/(2m |sin γ|) (e^{−h/H} − e^{−h_E/H}))`;
/// - the pitch equation `α̈ + c₁ α̇ + ω² α = 0` with `ω² = −ρ V² S D C_mα/(2I)` and
///   `c₁ = (ρVS/2m)[C_Lα − (mD²/2I) C_mqs]`. High up, where V is still V_E, ρ grows as
///   `e^{λt}`, `λ = V_E |sin γ|/H`, and the undamped equation is Bessel's of order 0 in
///   `z = 2ω/λ` (Allen, NACA TR-1326, 1957): from rest at `z_E ≪ 1`, `α = α_E J₀(z)`, whose
///   envelope is `α_E √(2/(π z)) = α_E √(λ/(π ω))`. Below, the WKB continuation
///   `A ω^{1/2} exp(½∫c₁ dt) = const` with `∫c₁ dt = −(C_Lα − (mD²/2I)C_mqs)/C_D · ln(V/V_E)`
///   (Tobak & Allen, NACA TN-4275, 1958) gives
///
/// `A(h) = α_E √(λ/(π ω(h))) (V(h)/V_E)^{(C_Lα − (mD²/2I) C_mqs)/(2 C_D)}`, `C_Lα = C_Nα − C_A`,
/// `C_D = C_A`.
struct ClosedForm {
    ca: f64,
    cna: f64,
    cma: f64,
    cmqs: f64,
    rho0: f64,
    h_scale: f64,
    entry: Entry,
    v: Vehicle,
}

impl ClosedForm {
    fn speed(&self, h: f64) -> f64 {
        let e = &self.entry;
        let s = self.v.area_m2();
        let sin_g = e.flight_path_deg.to_radians().sin().abs();
        let k = self.ca * s * self.rho0 * self.h_scale / (2.0 * self.v.mass_kg * sin_g);
        e.speed_m_s
            * (-k * ((-h / self.h_scale).exp() - (-e.altitude_m / self.h_scale).exp())).exp()
    }
    fn omega(&self, h: f64) -> f64 {
        let rho = self.rho0 * (-h / self.h_scale).exp();
        let v = self.speed(h);
        (-rho * v * v * self.v.area_m2() * self.v.diameter_m * self.cma / (2.0 * self.v.iyy_kg_m2))
            .sqrt()
    }
    fn lambda(&self, h: f64) -> f64 {
        self.speed(h) * self.entry.flight_path_deg.to_radians().sin().abs() / self.h_scale
    }
    fn amplitude_deg(&self, h: f64) -> f64 {
        let e = &self.entry;
        let lambda_e = self.lambda(e.altitude_m);
        let cla = self.cna - self.ca;
        let kappa = (cla - self.v.inertia_factor() * self.cmqs) / (2.0 * self.ca);
        e.alpha_t_deg
            * (lambda_e / (std::f64::consts::PI * self.omega(h))).sqrt()
            * (self.speed(h) / e.speed_m_s).powf(kappa)
    }
}

/// The 6-DoF's peaks against the closed form, where the oscillation is adiabatic (z = 2ω/λ ≥ 10:
/// the Bessel envelope's asymptote is then exact to 1e-4) — the largest relative difference.
fn closed_form_error(cmqs: f64) -> (f64, usize) {
    let (ca, cna, cma) = (1.55, 0.25, -0.12);
    let (rho0, h_scale) = (0.020, 11_100.0);
    let entry = Entry {
        altitude_m: 180_000.0,
        speed_m_s: 5900.0,
        flight_path_deg: -30.0,
        alpha_t_deg: 5.0,
        pitch_rate_deg_s: 0.0,
        yaw_rate_deg_s: 0.0,
        spin_rate_deg_s: 0.0,
    };
    // A flat planet without gravity: the path is straight, the altitude falls linearly along it.
    let planet = Planet {
        radius_m: 1e10,
        mu_m3_s2: 0.0,
        atmosphere: PlanetAtmosphere::Exponential {
            rho0_kg_m3: rho0,
            scale_height_m: h_scale,
            temperature_k: 210.0,
            gas: MARS_AIR,
        },
    };
    let cf = ClosedForm {
        ca,
        cna,
        cma,
        cmqs,
        rho0,
        h_scale,
        entry,
        v: vehicle(),
    };
    let traj = fly(
        &vehicle(),
        &planet,
        &linear_model(ca, cna, cma, cmqs),
        &entry,
        &Stop::AltitudeM(5000.0),
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for p in &traj.peaks {
        // The peak's altitude from the trajectory's time (the path is straight).
        let i = traj
            .points
            .partition_point(|q| q.t_s < p.t_s)
            .min(traj.points.len() - 1);
        let h = traj.points[i].altitude_m;
        if 2.0 * cf.omega(h) / cf.lambda(h) < 10.0 {
            continue;
        }
        let rel = p.alpha_t_rad.to_degrees() / cf.amplitude_deg(h) - 1.0;
        worst = worst.max(rel.abs());
        n += 1;
    }
    (worst, n)
}

#[test]
fn the_6dof_entry_follows_tobak_and_allens_amplitude_within_2_percent() {
    // Damped (C_mqs < 0) and undamped (C_mqs > 0, the amplitude grows as the vehicle slows).
    for cmqs in [-0.2, 0.3] {
        let (worst, n) = closed_form_error(cmqs);
        eprintln!("C_mqs = {cmqs}: {n} peaks, largest |6-DoF/closed form − 1| = {worst:.4}");
        assert!(n > 30, "only {n} adiabatic peaks");
        assert!(worst < 0.02, "C_mqs = {cmqs}: {worst}");
    }
}

fn example_case() -> FlightCase {
    let spec = load_flight(Path::new(EXAMPLE)).unwrap();
    let AeroSpec::Source { uncertainty, .. } = &spec.aero else {
        panic!("the example names a source")
    };
    assert_eq!(*uncertainty, Uncertainty::Total);
    rangefit::app::flight::load_case(Path::new(EXAMPLE), 0, false)
        .unwrap()
        .case
}

#[test]
fn the_energy_method_envelope_follows_the_6dof_peaks_within_3_percent() {
    let case = example_case();
    let r = fly_all(&case, &FlightSettings::default(), &|| {}).unwrap();
    let env = &r.full;
    assert!(r.envelope.len() > 100);
    let start = r.envelope[0].t_s;
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for p in env.peaks.iter().filter(|p| p.t_s > start) {
        let i = r
            .envelope
            .partition_point(|e| e.t_s < p.t_s)
            .min(r.envelope.len() - 1);
        let rel = r.envelope[i].amplitude_deg / p.alpha_t_rad.to_degrees() - 1.0;
        worst = worst.max(rel.abs());
        n += 1;
    }
    eprintln!("{n} peaks after the envelope's start: largest |envelope/6-DoF − 1| = {worst:.4}");
    assert!(n > 100, "{n}");
    assert!(worst < 0.03, "{worst}");
    // The amplitude grows toward the stop (the group's C_mqs is destabilising at small α_t).
    let last = r.stop.amplitude_deg.unwrap();
    assert!(last > 2.0 * env.peaks[env.peaks.len() / 2].alpha_t_rad.to_degrees());
    // Its flags: above the data's Mach range, and the inertia factor differs from the range model's.
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("above the aerodynamic data's Mach range")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn the_flight_converges_in_its_tolerance() {
    let case = example_case();
    let a = fly(
        &case.vehicle,
        &case.planet,
        &case.aero.model,
        &case.entry,
        &case.stop,
    )
    .unwrap();
    let b = fly_with(
        &case.vehicle,
        &case.planet,
        &case.aero.model,
        &case.entry,
        &case.stop,
        1e-11,
    )
    .unwrap();
    let (pa, pb) = (a.last_peak().unwrap(), b.last_peak().unwrap());
    let rel = (pa.alpha_t_rad / pb.alpha_t_rad - 1.0).abs();
    eprintln!(
        "last peak at 1e-9 vs 1e-11: relative {rel:.2e}, Δt {:.2e} s",
        (pa.t_s - pb.t_s).abs()
    );
    assert!(rel < 1e-4, "{rel}");
    assert_eq!(a.peaks.len(), b.peaks.len());
}

#[test]
fn the_sampled_spread_at_the_stop_agrees_with_the_delta_method_within_20_percent() {
    let case = example_case();
    let settings = FlightSettings {
        samples: 200,
        seed: 0,
    };
    let r = fly_all(&case, &settings, &|| {}).unwrap();
    let s = &r.stop;
    assert_eq!(s.samples, Some(200));
    let sampled = s.p95.unwrap() - s.p05.unwrap();
    let delta = s.delta_p95_deg.unwrap() - s.delta_p05_deg.unwrap();
    eprintln!(
        "stop: sampled 5–95 % {:.3}–{:.3}° (width {sampled:.3}), delta {:.3}–{:.3}° (width {delta:.3}), ratio {:.3}",
        s.p05.unwrap(),
        s.p95.unwrap(),
        s.delta_p05_deg.unwrap(),
        s.delta_p95_deg.unwrap(),
        sampled / delta
    );
    assert!((sampled / delta - 1.0).abs() < 0.2, "{sampled} vs {delta}");
    assert!(!r.sampled_band.is_empty());

    // Deterministic whatever the thread count.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let r1 = one.install(|| fly_all(&case, &settings, &|| {})).unwrap();
    assert_eq!(r1.stop, r.stop);
    assert_eq!(r1.sampled_band, r.sampled_band);
}

fn run(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_bundled_example_runs_and_writes_its_outputs() {
    let out = std::env::temp_dir().join(format!("rangefit-flight-{}", std::process::id()));
    let (code, stdout, stderr) = run(&[
        "flight",
        EXAMPLE,
        "--out",
        out.to_str().unwrap(),
        "--samples",
        "100",
        "--jobs",
        "2",
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("amplitude at Mach 1.50"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("flight.json")).unwrap()).unwrap();
    for key in [
        "trajectory",
        "peaks",
        "envelope",
        "stop",
        "similitude",
        "warnings",
    ] {
        assert!(json.get(key).is_some(), "{key}");
    }
    let stop = &json["stop"];
    for key in ["mach", "amplitude_deg", "median", "p05", "p95"] {
        assert!(stop[key].is_number(), "stop.{key}: {stop}");
    }
    let row = &json["trajectory"][0];
    for key in [
        "t_s",
        "altitude_m",
        "speed_m_s",
        "mach",
        "dynamic_pressure_pa",
        "alpha_t_deg",
    ] {
        assert!(row[key].is_number(), "trajectory[0].{key}");
    }
    assert_eq!(
        json["similitude"].as_array().unwrap().len(),
        json["range_shots"].as_array().unwrap().len()
    );
    let csv = std::fs::read_to_string(out.join("flight.csv")).unwrap();
    assert!(csv.starts_with("t_s,altitude_m,speed_m_s,mach,"));
    for png in ["mars-entry-flight-alpha.png", "mars-entry-flight-path.png"] {
        // A blank figure compresses to a few KB; drawn ones with text are far larger.
        let size = std::fs::metadata(out.join(png)).unwrap().len();
        assert!(size > 20_000, "{png}: {size} bytes");
    }
    let text = Command::new("pdftotext")
        .args([out.join("flight.pdf").to_str().unwrap(), "-"])
        .output()
        .expect("pdftotext (poppler-utils) reads the PDF");
    let text = String::from_utf8_lossy(&text.stdout);
    for words in ["Flight: mars-entry", "Answer", "Similitude", "WARNING"] {
        assert!(text.contains(words), "{words} not in the PDF");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// The example with one line replaced.
fn edited(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(EXAMPLE).unwrap();
    assert!(text.contains(from), "{from}");
    text.replace(from, to)
}

#[test]
fn bad_flight_files_name_file_and_field() {
    let path = Path::new(EXAMPLE);
    let cases = [
        (edited("name = \"mars\"", "name = \"venus\""), "planet.name"),
        (
            edited("altitude_m = 125000.0", "altitude_m = -10.0"),
            "entry.altitude_m",
        ),
        (edited("mach = 1.5", "mach = 40.0"), "stop.mach"),
        (
            edited("mass_kg = 3300.0", "mass_kg = 0.0"),
            "vehicle.mass_kg",
        ),
        (
            edited(
                "[stop]\nmach = 1.5",
                "[stop]\nmach = 1.5\naltitude_m = 3000.0",
            ),
            "stop",
        ),
        (
            edited(
                "name = \"mars\"",
                "name = \"mars\"\natmosphere = \"jupiter\"",
            ),
            "planet.atmosphere",
        ),
    ];
    for (text, field) in cases {
        let e = parse_flight(&text, path).unwrap_err().to_string();
        assert!(e.starts_with(EXAMPLE), "{e}");
        assert!(e.contains(&format!("field '{field}'")), "{field}: {e}");
    }
    // A TOML error names the line.
    let e = parse_flight(&edited("mass_kg = 3300.0", "mass_kg = = 3"), path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line"), "{e}");
}

#[test]
fn bad_sources_and_unreachable_stops_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("rangefit-flight-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let abs = std::fs::canonicalize("report/M1.5-2.0.group.json").unwrap();
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(
            &p,
            text.replace("../../report/M1.5-2.0.group.json", abs.to_str().unwrap()),
        )
        .unwrap();
        p
    };
    // Inline terms have no covariance: --samples is refused, naming the field.
    let inline = write(
        "inline.flight.toml",
        edited(
            "source = \"../../report/M1.5-2.0.group.json\"   # a group or fit result written by `rangefit campaign`",
            "mach_ref = 2.0\nCA = [[1.55, 0, 0]]\nCN = [[0.25, 1, 0]]\nCm = [[-0.12, 1, 0]]\nCmqs = [[-0.1, 0, 0]]",
        ),
    );
    let (code, _, stderr) = run(&[
        "flight",
        inline.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--samples",
        "100",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("field 'aero'") && stderr.contains("covariance"),
        "{stderr}"
    );
    // Without --samples the inline flight flies (and, with no Mach interval, is not flagged for Mach).
    let (code, stdout, stderr) = run(&[
        "flight",
        inline.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(!stderr.contains("Mach range"), "{stderr}");
    // A source that is not a result.
    let example = std::fs::canonicalize(EXAMPLE).unwrap();
    let wrong = write(
        "wrong.flight.toml",
        edited(
            "../../report/M1.5-2.0.group.json",
            example.to_str().unwrap(),
        ),
    );
    let (code, _, stderr) = run(&[
        "flight",
        wrong.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("field 'aero.source'") && stderr.contains("mars-entry.flight.toml"),
        "{stderr}"
    );
    // A stop below the ground: the vehicle lands first.
    let low = write("low.flight.toml", edited("mach = 1.5", "mach = 0.2"));
    let (code, _, stderr) = run(&[
        "flight",
        low.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("reached the ground") && stderr.contains("Mach 0.20"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn earth_and_a_table_atmosphere_fly_from_their_files() {
    let dir = std::env::temp_dir().join(format!("rangefit-flight-atm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let abs = std::fs::canonicalize("report/M1.5-2.0.group.json").unwrap();
    let base = edited("../../report/M1.5-2.0.group.json", abs.to_str().unwrap());
    // Earth (US 1976) from orbital speed, stopped by altitude.
    let earth = base
        .replace("name = \"mars\"", "name = \"earth\"")
        .replace("speed_m_s = 5900.0", "speed_m_s = 7500.0")
        .replace("mach = 1.5", "altitude_m = 20000.0");
    let p = dir.join("earth.flight.toml");
    std::fs::write(&p, &earth).unwrap();
    let (code, stdout, stderr) = run(&[
        "flight",
        p.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("amplitude at altitude 20.0 km"), "{stdout}");
    assert!(
        stderr.contains("below the aerodynamic data's Mach range"),
        "{stderr}"
    );
    // A CSV profile, stopped by time; a bad row names its line and column.
    std::fs::write(
        dir.join("profile.csv"),
        "altitude_m,density_kg_m3,temperature_k\n0,0.015,210\n50000,0.0015,160\n150000,1e-7,140\n",
    )
    .unwrap();
    let table = base
        .replace(
            "name = \"mars\"",
            "radius_m = 3389500.0\nmu_m3_s2 = 4.28e13\natmosphere = \"profile.csv\"\ngas_constant_j_kg_k = 192.0\ngamma = 1.29",
        )
        .replace("mach = 1.5", "time_s = 120.0");
    let p = dir.join("table.flight.toml");
    std::fs::write(&p, &table).unwrap();
    let spec = load_flight(&p).unwrap();
    assert!(matches!(spec.planet.atmosphere, PlanetAtmosphere::Table(_)));
    let (code, stdout, stderr) = run(&[
        "flight",
        p.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("amplitude at t = 120.0 s"), "{stdout}");
    std::fs::write(
        dir.join("profile.csv"),
        "altitude_m,density_kg_m3,temperature_k\n0,0.015,210\n50000,-1,160\n",
    )
    .unwrap();
    let e = load_flight(&p).unwrap_err().to_string();
    assert!(
        e.contains("profile.csv") && e.contains("line 3") && e.contains("density_kg_m3"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The bundled fragment flight: FRAG-01's fit flown at ten times the size.
const FRAGMENT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/ranges/flight/fragment-descent.flight.toml"
);

/// A body trimmed at 120° descends oscillating about its trim: the amplitude is `|α_t − α_eq|`
/// (10° at the release, as the file sets it), the energy method follows it about the trim, and a
/// capsule's flight keeps its form.
#[test]
fn a_trimmed_fragment_descends_about_its_trim() {
    let case = rangefit::app::flight::load_case(Path::new(FRAGMENT), 0, false)
        .unwrap()
        .case;
    let fit: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/report/fragment/FRAG-01.fit.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let fit_trim = fit["trim"][0]["alpha_eq_deg"].as_f64().unwrap();
    let r = fly_all(&case, &FlightSettings::default(), &|| {}).unwrap();
    let eq = r.alpha_eq_deg.expect("the flight is about the fitted trim");
    // The source's trim at its mean Mach, found by the stability analysis's scan and Newton's
    // method on the same C_m: equal to rounding (1e-9°).
    assert!((eq - fit_trim).abs() < 1e-9, "{eq} vs {fit_trim}");
    let first = &r.peaks[0];
    assert!(
        (first.about_trim_deg.unwrap() - 10.0).abs() < 0.05,
        "{first:?}"
    );
    for p in &r.peaks {
        let (a, e) = (p.about_trim_deg.unwrap(), p.alpha_eq_deg.unwrap());
        assert!(((p.alpha_t_deg - e).abs() - a).abs() < 1e-9, "{p:?}");
    }
    // Both swings of the oscillation are peaks of |α_t − α_eq|: above and below the trim.
    assert!(r.peaks.iter().any(|p| p.alpha_t_deg > eq + 1.0));
    assert!(r.peaks.iter().any(|p| p.alpha_t_deg < eq - 1.0));
    let s = &r.stop;
    let (a, env) = (s.amplitude_deg.unwrap(), s.envelope_deg.unwrap());
    eprintln!(
        "fragment: α_eq {eq:.3}°, {} peaks, amplitude at the stop {a:.3}° (envelope {env:.3}°)",
        r.peaks.len()
    );
    assert!(a < 2.0 && a > 0.0, "{a}");
    // The energy method averages C_m's asymmetry about the trim over each cycle, and the
    // 6-DoF's upper and lower swings differ by it (7.1° and 6.2° after the first): within 10 %.
    assert!((env / a - 1.0).abs() < 0.10, "{env} vs {a}");
    assert!(
        !r.warnings.iter().any(|w| w.contains("not planar")),
        "{:?}",
        r.warnings
    );
    assert!(
        r.statement().contains("about the trim"),
        "{}",
        r.statement()
    );
    let csv = r.to_csv();
    assert!(csv.lines().next().unwrap().ends_with(",alpha_eq_deg"));
    // A moment without a zero near 120° (C_m = −0.3 α_t: only α_t = 0) loses the trim: an error
    // that says where, which the nominal flight reports as a warning.
    let lost = r
        .full
        .clone()
        .about_trim(&linear_model(0.5, 2.0, -0.3, -5.0), eq.to_radians());
    let Err(e @ rangefit::flight::sim::FlightError::TrimLost { .. }) = lost else {
        panic!("{lost:?}")
    };
    assert!(e.to_string().contains("is lost at t = 0.0 s"), "{e}");
    // A capsule flight keeps its form: no trim anywhere in its JSON or CSV.
    let capsule = fly_all(&example_case(), &FlightSettings::default(), &|| {}).unwrap();
    assert!(capsule.alpha_eq_deg.is_none());
    assert!(!serde_json::to_string(&capsule)
        .unwrap()
        .contains("alpha_eq"));
    assert!(!capsule.to_csv().contains("alpha_eq"));
}

/// With the vehicle's inertia three times lighter in pitch than the range model's (mD²/2I 4.0
/// against 1.71) the oscillation dies out fast and the stop's 6-DoF amplitude is the offset with
/// which the body follows its flight path's turn: said, with the offset's estimate within 25 %
/// of the 6-DoF amplitude.
#[test]
fn a_decayed_oscillation_is_told_from_the_turn_offset() {
    let text = std::fs::read_to_string(FRAGMENT)
        .unwrap()
        .replace("iyy_kg_m2 = 21.0", "iyy_kg_m2 = 9.0")
        .replace(
            "../../report/",
            &format!("{}/report/", env!("CARGO_MANIFEST_DIR")),
        );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("light.flight.toml");
    std::fs::write(&path, text).unwrap();
    let case = rangefit::app::flight::load_case(&path, 0, false)
        .unwrap()
        .case;
    let r = fly_all(&case, &FlightSettings::default(), &|| {}).unwrap();
    let a = r.stop.amplitude_deg.unwrap();
    let w = r
        .warnings
        .iter()
        .find(|w| w.contains("quasi-steady offset"))
        .unwrap_or_else(|| panic!("{:?}", r.warnings));
    let delta: f64 = w
        .split("(≈ ")
        .nth(1)
        .unwrap()
        .split('°')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    eprintln!("6-DoF {a:.4}°, offset estimate {delta:.4}°: {w}");
    assert!((delta / a - 1.0).abs() < 0.25, "{delta} vs {a}");
}

//! The spinner family of `tests/spinner.rs` (a generic 30 mm shell, statically unstable and
//! spun, or stable and twisted), shared with the corpus benchmark (`benches/corpus.rs`).

use super::{initial_state_lines, root};
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::FitConfig;
use rangefit::simulate::spec::InitialStateFile;
use rangefit::simulate::synth::SimulationSpec;
use std::path::Path;

/// Mass of the 30 mm shell, kg.
pub const MASS_KG: f64 = 0.35;
pub const DIAMETER_M: f64 = 0.03;
/// Air of every shot (dry, sea level): ρ = P/(R T).
pub const PRESSURE_PA: f64 = 101_325.0;
pub const TEMPERATURE_K: f64 = 293.15;

/// One flight condition of the spinner family.
#[derive(Debug, Clone, Copy)]
pub struct Flight {
    /// `C_mα` (sign sets static stability).
    pub cma: f64,
    /// Wanted gyroscopic stability factor (statically unstable bodies); else the twist sets p.
    pub sg: f64,
    /// Launch speed, m/s.
    pub speed_m_s: f64,
    /// Clustered (`arf-207m`) or uniform (`spin-uniform-120m`) stations.
    pub clustered: bool,
    /// Roll measured.
    pub roll: bool,
    pub pitch_deg: f64,
    pub yaw_deg: f64,
    pub q_rad_s: f64,
    pub r_rad_s: f64,
    /// Calibre scale (1 = the 30 mm shell; mass ∝ scale³, inertia ∝ scale⁵).
    pub scale: f64,
}

pub fn body(f: &Flight) -> (f64, f64, f64, f64) {
    let d = DIAMETER_M * f.scale;
    let m = MASS_KG * f.scale.powi(3);
    let md2 = m * d * d;
    (m, d, 0.1225 * md2, 0.735 * md2)
}

/// Spin rate for a flight: from `S_g = P²/(4M)` when statically unstable, else a 20-calibre twist.
pub fn spin_rad_s(f: &Flight) -> f64 {
    let (_, d, ixx, iyy) = body(f);
    if f.cma > 0.0 {
        let rho = PRESSURE_PA / (287.05 * TEMPERATURE_K);
        let s = std::f64::consts::PI * d * d / 4.0;
        let m = rho * s * d * f.cma / (2.0 * iyy);
        (4.0 * m * f.sg).sqrt() * iyy * f.speed_m_s / ixx
    } else {
        2.0 * std::f64::consts::PI * f.speed_m_s / (20.0 * d)
    }
}

pub fn spec_for(f: &Flight, id: &str, seed: u64) -> SimulationSpec {
    let (mass, diameter, ixx, iyy) = body(f);
    let facility = if f.clustered {
        root().join("ranges/arf-207m.toml")
    } else {
        root().join("tests/data/spin-uniform-120m.toml")
    };
    let text = format!(
        r#"
id = "{id}"
facility = "{}"
seed = {seed}
mach_ref = {mach_ref:.2}
t_max_s = 1.0
measure_roll = {roll}
[model]
mass_kg = {mass}
diameter_m = {diameter}
ixx_kg_m2 = {ixx:e}
iyy_kg_m2 = {iyy:e}
[atmosphere]
pressure_pa = {PRESSURE_PA}
temperature_k = {TEMPERATURE_K}
[aero]
CA = [[0.30, 0, 0], [2.5, 2, 0]]
CN = [[2.8, 1, 0]]
Cm = [[{cma}, 1, 0]]
Cmqs = [[-10.0, 0, 0]]
Cnp = [[0.3, 1, 0]]
Clp = [[-0.015, 0, 0]]
[initial]
t_s = 0.0
x_m = 0.0
y_m = 0.0
z_m = 0.0
vx_m_s = {v}
vy_m_s = 0.2
vz_m_s = -0.6
pitch_deg = {pitch}
yaw_deg = {yaw}
roll_deg = 0.0
p_rad_s = {p}
q_rad_s = {q}
r_rad_s = {r}
"#,
        facility.display(),
        mach_ref = f.speed_m_s / 343.2 - 0.05,
        roll = f.roll,
        cma = f.cma,
        v = f.speed_m_s,
        pitch = f.pitch_deg,
        yaw = f.yaw_deg,
        p = spin_rad_s(f),
        q = f.q_rad_s,
        r = f.r_rad_s,
    );
    toml::from_str(&text).unwrap()
}

/// The fit configuration: the true terms free (keys only), `C_lp` and the spin held at the truth
/// when roll is not measured.
pub fn config_for(
    spec: &SimulationSpec,
    roll: bool,
    initial: Option<&InitialStateFile>,
) -> FitConfig {
    let mut text = format!(
        "mach_ref = {}\n[terms]\nCA = [\"a0\", \"a2\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\nCnp = [\"a1\"]\n",
        spec.mach_ref
    );
    if roll {
        text.push_str("Clp = [\"a0\"]\n");
    } else {
        text.push_str("[fixed]\n\"Clp.a0\" = -0.015\n");
    }
    text.push_str("[initial]\n");
    match initial {
        Some(s) => {
            text.push_str(&initial_state_lines(s));
        }
        None if !roll => text.push_str(&format!("p_rad_s = {:e}\n", spec.initial.p_rad_s)),
        None => {}
    }
    let file: FitConfigFile = toml::from_str(&text).unwrap();
    FitConfig::from_file(file, Path::new("<spinner config>")).unwrap()
}

/// The twin cases: flight `k mod 8`.
pub fn twin_flight(k: u64) -> Flight {
    let base = Flight {
        cma: 2.0,
        sg: 2.5,
        speed_m_s: 850.0,
        clustered: true,
        roll: false,
        pitch_deg: 1.5,
        yaw_deg: -1.0,
        q_rad_s: 20.0,
        r_rad_s: -15.0,
        scale: 1.0,
    };
    match k % 8 {
        0 => Flight { sg: 4.0, ..base },
        1 => Flight {
            sg: 1.5,
            speed_m_s: 600.0,
            clustered: false,
            ..base
        },
        2 => Flight {
            clustered: false,
            roll: true,
            ..base
        },
        3 => Flight {
            speed_m_s: 600.0,
            roll: true,
            ..base
        },
        4 => Flight { cma: -1.5, ..base },
        5 => Flight {
            cma: -1.5,
            speed_m_s: 600.0,
            clustered: false,
            roll: true,
            ..base
        },
        6 => Flight {
            sg: 1.5,
            roll: true,
            ..base
        },
        _ => Flight {
            sg: 4.0,
            speed_m_s: 600.0,
            clustered: false,
            ..base
        },
    }
}

/// True terms `(key, value)` of a spec.
pub fn true_terms(spec: &SimulationSpec) -> Vec<(String, f64)> {
    let mut out = vec![];
    for (coef, list) in &spec.aero {
        for [v, a, m] in list {
            out.push((
                format!(
                    "{coef}.{}",
                    rangefit::physics::aero::exponent_key(*a as u32, *m as u32)
                ),
                *v,
            ));
        }
    }
    out
}

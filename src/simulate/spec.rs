//! The simulation spec (`rangefit simulate SPEC.toml`): its file format ([`SimulationSpec`] and
//! its parts, the initial state and aerodynamic terms in file units) and [`load_spec`]. The checks
//! of a spec are in [`super::validate`].
//!
//! A spec has the shape of the reference shots' `case` object (`tests/data/reference/*.truth.json`),
//! so the truth file of a simulated shot is its spec plus the noise-free rows.

use super::error::SynthError;
use crate::input::error::read_text;
use crate::input::InputError;
use crate::physics::frames::quat_from_euler;
use crate::physics::{AeroModel, AlphaForm, Coefficient, StateVector, Term};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Default of `t_max_s`, s.
pub const DEFAULT_T_MAX_S: f64 = 5.0;

/// Placeholder shown in messages for a spec built in code (no file).
const IN_MEMORY_SPEC: &str = "<simulation spec>";

fn default_t_max_s() -> f64 {
    DEFAULT_T_MAX_S
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(s: &u64) -> bool {
    *s == 0
}

/// A simulation spec file (`rangefit simulate SPEC.toml`); also the `case` of a truth file.
///
/// Paths inside it (a `facility` ending in `.toml`) are relative to the spec file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Shot identifier; the files written are `<id>.toml`, `<id>.csv`, `<id>.truth.json`.
    pub id: String,
    /// Facility name, or a path ending in `.toml` relative to the spec file (found as a shot
    /// file's facility is, conventions.md §6).
    pub facility: String,
    /// Noise seed (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
    /// Mass properties of the model.
    pub model: ModelSpec,
    /// Still air of the test (the gas is the facility's).
    pub atmosphere: AtmosphereSpec,
    /// Reference Mach number `M_ref` of the aerodynamic terms.
    pub mach_ref: f64,
    /// True aerodynamic coefficients, `{"Cm": [[value, alpha_power, mach_power], …], …}`; with
    /// `[scatter]`, the population's (the shot's own are drawn about them, [`super::scatter`]).
    pub aero: AeroTermsFile,
    /// True coefficient tables (`[tables.Cmqs]`: `alpha_deg`, optional `mach` and
    /// `interpolation`, and `values`, α-fastest), added to `[aero]`'s terms (optional).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tables: BTreeMap<String, crate::physics::table::TableFile>,
    /// Shot-to-shot scatter of the true aerodynamic terms (optional; default none: the shot's
    /// terms are those of `[aero]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scatter: Option<ScatterSpec>,
    /// Measurement precision of the noise; each field defaults to the facility's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<SigmaSpec>,
    /// Initial state, upstream of the first station.
    pub initial: InitialStateFile,
    /// Time limit of the simulation, s (default 5); every station must be reached before it.
    #[serde(default = "default_t_max_s")]
    pub t_max_s: f64,
    /// Whether stations measure roll φ (default false: the roll column is not written).
    #[serde(default, skip_serializing_if = "is_false")]
    pub measure_roll: bool,
    /// Ids of the facility's stations to use (default all), taken in downrange order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stations: Option<Vec<String>>,
    /// Cells to leave empty ("not measured").
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<CellSpec>,
    /// Probability 0..1 with which each other measured cell is dropped (seeded; default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub missing_fraction: Option<f64>,
    /// Gross errors added to single cells after the noise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outlier: Vec<OutlierSpec>,
    /// The file the spec was read from (empty for a spec built in code); not part of the file.
    #[serde(skip)]
    pub path: PathBuf,
}

/// The `[model]` table of a spec (as a shot file's, conventions.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Reference diameter D, m.
    pub diameter_m: f64,
    /// Axial moment of inertia, kg m².
    pub ixx_kg_m2: f64,
    /// Transverse moment of inertia about y, kg m².
    pub iyy_kg_m2: f64,
    /// Transverse moment of inertia about z, kg m² (default `iyy_kg_m2`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub izz_kg_m2: Option<f64>,
    /// CG position aft of the nose, m (optional; for reports).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xcg_m: Option<f64>,
}

/// The `[atmosphere]` table of a spec.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtmosphereSpec {
    /// Static pressure, Pa.
    pub pressure_pa: f64,
    /// Static temperature, K.
    pub temperature_k: f64,
    /// Relative humidity 0..1 (air only; default dry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_humidity: Option<f64>,
}

/// The `[sigma]` table of a spec: 1-σ of the noise added, file units.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigmaSpec {
    /// Position σ, m (default the facility's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_m: Option<f64>,
    /// Angle σ, deg (default the facility's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
}

/// The `[scatter]` table of a spec: the 1σ of the shot-to-shot scatter of some aerodynamic terms.
/// The shot's true value of each listed term is drawn once from `N(value, σ²)` about its `[aero]`
/// value ([`super::scatter`]), so that a series of specs stating the same population gives shots
/// whose true coefficients differ as repeated firings of one design do.
///
/// ```toml
/// [scatter]
/// "Cmqs.a0" = { relative = 0.10 }   # σ = 0.10 · |value|
/// "CA.a0" = { sigma = 0.015 }       # σ in the coefficient's units
/// seed = 7                          # optional (default: the spec's `seed`)
/// ```
///
/// Every key but `seed` is a term key of the fit configuration (`Cm.a1`, `CA.a0`, `Cmqs.a2m1`: the
/// syntax of `TermKey::parse`), read here by the same physics functions since `simulate` sits
/// below `fit`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ScatterSpec {
    /// Seed of the draws (default: the spec's `seed`); the draws have their own random streams
    /// either way, apart from the noise's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The scatter of each term, by term key as written in the file.
    #[serde(flatten)]
    pub terms: BTreeMap<String, ScatterTermSpec>,
}

/// Written with `#[serde(flatten)]`, but read by hand: reading through flatten buffers the table,
/// so an entry's error would point at the `[scatter]` line rather than its own; here `seed` is a
/// whole number and every other key an entry, each error at its own line.
impl<'de> Deserialize<'de> for ScatterSpec {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = ScatterSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a table of term keys (\"Cmqs.a0\" = { relative = 0.10 }) and an optional seed",
                )
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<ScatterSpec, A::Error> {
                let mut out = ScatterSpec::default();
                while let Some(key) = map.next_key::<String>()? {
                    if key == "seed" {
                        if out.seed.is_some() {
                            return Err(serde::de::Error::duplicate_field("seed"));
                        }
                        out.seed = Some(map.next_value()?);
                    } else {
                        let entry = map.next_value()?;
                        if out.terms.insert(key.clone(), entry).is_some() {
                            return Err(serde::de::Error::custom(format!("duplicate key {key:?}")));
                        }
                    }
                }
                Ok(out)
            }
        }
        deserializer.deserialize_map(Visit)
    }
}

/// One entry of `[scatter]`: the 1σ of a term's scatter, exactly one of `relative` and `sigma`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table { relative = … } or { sigma = … } (the keys of [scatter] are term keys and `seed`)"
)]
pub struct ScatterTermSpec {
    /// 1σ as a fraction of the term's stated value: σ = relative · |value| (≥ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative: Option<f64>,
    /// 1σ in the term's own units (coefficients are dimensionless; ≥ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
}

/// One cell of the table: a station and a channel column.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Station id (one of the stations used).
    pub station: String,
    /// Channel column: `x_m`, `y_m`, `z_m`, `pitch_deg`, `yaw_deg` or `roll_deg`.
    pub channel: String,
}

/// A gross error: `offset` (in the channel's unit, m or deg) added to one noisy cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutlierSpec {
    /// Station id (one of the stations used).
    pub station: String,
    /// Channel column, as in [`CellSpec::channel`].
    pub channel: String,
    /// Offset added to the noisy value, m or deg.
    pub offset: f64,
}

impl SimulationSpec {
    /// The path shown in messages: the spec file, or a placeholder for a spec built in code.
    pub fn display_path(&self) -> PathBuf {
        if self.path.as_os_str().is_empty() {
            PathBuf::from(IN_MEMORY_SPEC)
        } else {
            self.path.clone()
        }
    }

    /// The folder paths in the spec are relative to (the spec's folder; `.` when built in code).
    pub fn dir(&self) -> PathBuf {
        match self.path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }
}

/// Read a spec file and check it ([`SimulationSpec::validate`]); errors name the file and field.
pub fn load_spec(path: &Path) -> Result<SimulationSpec, SynthError> {
    let text = read_text(path)?;
    let mut spec: SimulationSpec =
        toml::from_str(&text).map_err(|e| InputError::toml(path, &text, &e))?;
    spec.path = path.to_path_buf();
    spec.resolve_twist()?;
    spec.validate()?;
    Ok(spec)
}

impl SimulationSpec {
    /// `[initial] twist_calibres = n`: the launch spin `p = 2πV/(nD)` (V the launch speed, D the
    /// model's diameter), written into `p_rad_s` (and the twist dropped, so that the spec as
    /// written back holds one spin). Refused beside a nonzero `p_rad_s`.
    pub fn resolve_twist(&mut self) -> Result<(), SynthError> {
        let Some(n) = self.initial.twist_calibres else {
            return Ok(());
        };
        let n = crate::physics::linear_theory::check_twist(n)
            .map_err(|m| self.err("initial.twist_calibres", m))?;
        if self.initial.p_rad_s != 0.0 {
            return Err(self.err(
                "initial.twist_calibres",
                "give the twist or p_rad_s, not both",
            ));
        }
        let i = &self.initial;
        let v = (i.vx_m_s * i.vx_m_s + i.vy_m_s * i.vy_m_s + i.vz_m_s * i.vz_m_s).sqrt();
        self.initial.p_rad_s =
            crate::physics::linear_theory::twist_spin_rad_s(n, v, self.model.diameter_m);
        self.initial.twist_calibres = None;
        Ok(())
    }
}

/// Initial state of a flight in file units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialStateFile {
    /// Time of the state, s.
    #[serde(default)]
    pub t_s: f64,
    /// CG position X, m.
    #[serde(default)]
    pub x_m: f64,
    /// CG position Y, m.
    #[serde(default)]
    pub y_m: f64,
    /// CG position Z, m.
    #[serde(default)]
    pub z_m: f64,
    /// Range-frame velocity X, m/s.
    pub vx_m_s: f64,
    /// Range-frame velocity Y, m/s.
    #[serde(default)]
    pub vy_m_s: f64,
    /// Range-frame velocity Z, m/s.
    #[serde(default)]
    pub vz_m_s: f64,
    /// Pitch θ, deg.
    #[serde(default)]
    pub pitch_deg: f64,
    /// Yaw ψ, deg.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Roll φ, deg.
    #[serde(default)]
    pub roll_deg: f64,
    /// Body roll rate p, rad/s.
    #[serde(default)]
    pub p_rad_s: f64,
    /// Body pitch rate q, rad/s.
    #[serde(default)]
    pub q_rad_s: f64,
    /// Body yaw rate r, rad/s.
    #[serde(default)]
    pub r_rad_s: f64,
    /// Rifling twist, calibres per turn: sets `p_rad_s = 2πV/(nD)` at the launch speed
    /// ([`SimulationSpec::resolve_twist`]); instead of `p_rad_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twist_calibres: Option<f64>,
}

impl InitialStateFile {
    /// The state vector (SI, quaternion) of this initial state.
    pub fn state_vector(&self) -> StateVector<f64> {
        let q = quat_from_euler(
            self.roll_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.yaw_deg.to_radians(),
        );
        [
            self.x_m,
            self.y_m,
            self.z_m,
            self.vx_m_s,
            self.vy_m_s,
            self.vz_m_s,
            q[0],
            q[1],
            q[2],
            q[3],
            self.p_rad_s,
            self.q_rad_s,
            self.r_rad_s,
        ]
    }

    /// From a state vector at time `t_s`.
    pub fn from_state(t_s: f64, y: &StateVector<f64>) -> Self {
        let (roll, pitch, yaw) = crate::physics::frames::euler_from_quat(&[y[6], y[7], y[8], y[9]]);
        InitialStateFile {
            t_s,
            x_m: y[0],
            y_m: y[1],
            z_m: y[2],
            vx_m_s: y[3],
            vy_m_s: y[4],
            vz_m_s: y[5],
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
            roll_deg: roll.to_degrees(),
            p_rad_s: y[10],
            q_rad_s: y[11],
            r_rad_s: y[12],
            twist_calibres: None,
        }
    }
}

/// Aerodynamic terms in file form: `{"Cm": [[value, alpha_power, mach_power], …], …}`; the
/// harmonic terms over the whole circle under `"Cm.s"` (`value · sin Kα_t · (M − M_ref)^J` as
/// `[value, K, J]`, for `CN`, `Cm`, `Cnp`) and `"CA.c"` (`cos Kα_t`, for `CA`, `Cmqs`, `Clp`, `Cl0`).
pub type AeroTermsFile = BTreeMap<String, Vec<[f64; 3]>>;

/// The coefficient and α_t form of an [`AeroTermsFile`] key: `Cm` (powers), `Cm.s`, `CA.c`.
fn term_family(key: &str) -> Result<(Coefficient, AlphaForm), String> {
    let unknown = || {
        format!("unknown coefficient '{key}' (expected CA, CN, Cm, Cmqs, Clp, Cl0, Cnp; harmonics as \"Cm.s\" for CN, Cm, Cnp and \"CA.c\" for CA, Cmqs, Clp, Cl0)")
    };
    let (c, form) = match key.split_once('.') {
        None => (key, AlphaForm::Power),
        Some((c, "s")) => (c, AlphaForm::Sin),
        Some((c, "c")) => (c, AlphaForm::Cos),
        Some(_) => return Err(unknown()),
    };
    let coefficient = Coefficient::from_key(c).ok_or_else(unknown)?;
    if !form.is_power() && form != AlphaForm::harmonic_of(coefficient) {
        let want = AlphaForm::harmonic_of(coefficient);
        return Err(format!(
            "'{key}': {coefficient} takes {} harmonics (\"{coefficient}.{}\")",
            if want == AlphaForm::Sin {
                "sine"
            } else {
                "cosine"
            },
            want.letter()
        ));
    }
    Ok((coefficient, form))
}

/// Convert file-form terms into a model; the error names the bad key or exponent.
pub fn aero_from_file(terms: &AeroTermsFile, mach_ref: f64) -> Result<AeroModel, String> {
    let mut out = Vec::new();
    for (key, list) in terms {
        let (coefficient, alpha_form) = term_family(key)?;
        for [value, a, b] in list {
            let ok = |e: f64| (0.0..=9.0).contains(&e) && e.fract() == 0.0;
            if !ok(*a) || !ok(*b) || !value.is_finite() {
                return Err(format!(
                    "{key}: term [{value}, {a}, {b}]: exponents must be whole numbers 0..9 and the value finite"
                ));
            }
            out.push(Term {
                coefficient,
                alpha_form,
                alpha_power: *a as u32,
                mach_power: *b as u32,
                value: *value,
            });
        }
    }
    Ok(AeroModel {
        mach_ref,
        terms: out,
        tables: vec![],
        mach_limits: None,
    })
}

/// Model to file-form terms.
pub fn aero_to_file(model: &AeroModel) -> AeroTermsFile {
    let mut m = AeroTermsFile::new();
    for t in &model.terms {
        let family = match t.alpha_form {
            AlphaForm::Power => t.coefficient.key().to_string(),
            f => format!("{}.{}", t.coefficient, f.letter()),
        };
        m.entry(family)
            .or_default()
            .push([t.value, t.alpha_power as f64, t.mach_power as f64]);
    }
    m
}

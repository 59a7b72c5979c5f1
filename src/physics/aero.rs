//! The aerodynamic coefficient model (conventions.md §3).
//!
//! Each coefficient is a sum of terms `c_j · f_j(α_t) · (M − M_ref)^(b_j)`, α_t in radians, and
//! of at most one table of knot values over α_t (and Mach) ([`super::table`]). A term absent from a
//! model is zero. The α_t factor `f_j` is a power `α_t^K` ([`AlphaForm::Power`], key `aK`) or a
//! harmonic over the whole circle: `cos Kα_t` for a scalar coefficient (`CA`, `Cmqs`, `Clp`, `Cl0`;
//! key `cK`, `c0` the constant) and `sin Kα_t` for a directional one (`CN`, `Cm`, `Cnp`, which act
//! along the cross-flow and vanish at 0° and 180°; key `sK`). The two-term sine series
//! `C_m = a sin α + b sin 2α` is the classical full-circle restoring moment (Aslanov & Timbai,
//! *Cosmic Research* 35(3), 1997): trims at 0, π and `cos α_eq = −a/(2b)` when `|a| ≤ 2|b|`.

use super::scalar::{c, Scalar};
use super::table::Table;
use serde::{Deserialize, Serialize};

pub use super::coefficient::Coefficient;

/// How a term varies with α_t: `α_t^K`, `cos Kα_t` or `sin Kα_t` (K = `alpha_power`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum AlphaForm {
    /// `α_t^K` (rad), key `aK`.
    #[default]
    Power,
    /// `cos Kα_t`, key `cK`: the harmonic of a scalar coefficient (`CA`, `Cmqs`, `Clp`, `Cl0`).
    Cos,
    /// `sin Kα_t`, key `sK`: the harmonic of a directional coefficient (`CN`, `Cm`, `Cnp`).
    Sin,
}

impl AlphaForm {
    /// Whether this is the power form (the default, left out of files).
    pub fn is_power(&self) -> bool {
        *self == AlphaForm::Power
    }

    /// The key letter: `a`, `c` or `s`.
    pub fn letter(self) -> char {
        match self {
            AlphaForm::Power => 'a',
            AlphaForm::Cos => 'c',
            AlphaForm::Sin => 's',
        }
    }

    /// The harmonic form a coefficient takes: sines for a directional one, cosines for a scalar.
    pub fn harmonic_of(c: Coefficient) -> AlphaForm {
        if c.is_directional() {
            AlphaForm::Sin
        } else {
            AlphaForm::Cos
        }
    }

    /// `f(α_t)` of order `k` at `alpha_t_rad` (f64; `0^0 = 1`).
    pub fn value(self, k: u32, alpha_t_rad: f64) -> f64 {
        match self {
            AlphaForm::Power => {
                if k == 0 {
                    1.0
                } else {
                    alpha_t_rad.powi(k as i32)
                }
            }
            AlphaForm::Cos => (f64::from(k) * alpha_t_rad).cos(),
            AlphaForm::Sin => (f64::from(k) * alpha_t_rad).sin(),
        }
    }

    /// `df/dα_t` of order `k` at `alpha_t_rad`, per rad.
    pub fn slope(self, k: u32, alpha_t_rad: f64) -> f64 {
        let kf = f64::from(k);
        match self {
            AlphaForm::Power => match k {
                0 => 0.0,
                1 => 1.0,
                _ => kf * alpha_t_rad.powi(k as i32 - 1),
            },
            AlphaForm::Cos => -kf * (kf * alpha_t_rad).sin(),
            AlphaForm::Sin => kf * (kf * alpha_t_rad).cos(),
        }
    }
}

/// One term `value · f(α_t) · (M − M_ref)^mach_power` of a coefficient, `f` = `α_t^K`,
/// `cos Kα_t` or `sin Kα_t` by its [`AlphaForm`] (K = `alpha_power`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term<T = f64> {
    /// The coefficient the term belongs to.
    pub coefficient: Coefficient,
    /// How the term varies with α_t (a power unless harmonic).
    pub alpha_form: AlphaForm,
    /// Exponent of α_t (rad), or the harmonic order K.
    pub alpha_power: u32,
    /// Exponent of `(M − M_ref)`.
    pub mach_power: u32,
    /// The term's value.
    pub value: T,
}

/// The exponent key of a term: `aK`, `mJ` or `aKmJ` (`a0` for the constant).
pub fn exponent_key(alpha_power: u32, mach_power: u32) -> String {
    match (alpha_power, mach_power) {
        (a, 0) => format!("a{a}"),
        (0, m) => format!("m{m}"),
        (a, m) => format!("a{a}m{m}"),
    }
}

/// The key of a term's α_t and Mach parts: [`exponent_key`] for a power term, `cK` / `sK` and
/// `cKmJ` / `sKmJ` for a harmonic one.
pub fn form_key(form: AlphaForm, alpha_power: u32, mach_power: u32) -> String {
    match (form, mach_power) {
        (AlphaForm::Power, _) => exponent_key(alpha_power, mach_power),
        (f, 0) => format!("{}{alpha_power}", f.letter()),
        (f, m) => format!("{}{alpha_power}m{m}", f.letter()),
    }
}

/// Highest harmonic order K a key may have: nine harmonics resolve features 20° wide, finer than
/// any range's α_t coverage can hold (the fit flags what its data cannot identify).
pub const MAX_HARMONIC: u32 = 9;

/// Parse a term key's α_t and Mach parts: an exponent key (`aK`, `mJ`, `aKmJ`) or a harmonic
/// one (`cK`, `sK`, `cKmJ`, `sKmJ`) into `(form, K, J)`.
pub fn parse_form_key(s: &str) -> Option<(AlphaForm, u32, u32)> {
    let form = match s.chars().next()? {
        'c' => AlphaForm::Cos,
        's' => AlphaForm::Sin,
        _ => return parse_exponent_key(s).map(|(a, m)| (AlphaForm::Power, a, m)),
    };
    let rest = &s[1..];
    let (k_part, m_part) = match rest.split_once('m') {
        Some((k, m)) => (k, Some(m)),
        None => (rest, None),
    };
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    if !digits(k_part) || m_part.is_some_and(|m| !digits(m)) {
        return None;
    }
    let k = k_part.parse::<u32>().ok()?;
    let m = match m_part {
        Some(m) => m.parse::<u32>().ok()?,
        None => 0,
    };
    if k > MAX_HARMONIC || m > 9 {
        return None;
    }
    Some((form, k, m))
}

/// Parse an exponent key `aK`, `mJ` or `aKmJ` into `(K, J)`.
pub fn parse_exponent_key(s: &str) -> Option<(u32, u32)> {
    let (a_part, m_part) = match s.find('m') {
        Some(i) => (&s[..i], Some(&s[i + 1..])),
        None => (s, None),
    };
    let a = if a_part.is_empty() {
        0
    } else {
        a_part.strip_prefix('a')?.parse::<u32>().ok()?
    };
    let m = match m_part {
        Some(m) => m.parse::<u32>().ok()?,
        None => 0,
    };
    if a_part.is_empty() && m_part.is_none() {
        return None;
    }
    // Exponents above 9 are not physical for this model and would overflow nothing useful.
    if a > 9 || m > 9 {
        return None;
    }
    Some((a, m))
}

impl<T> Term<T> {
    /// Config key, e.g. `Cm.a3`, `CA.m1`, `Cmqs.a2m1`, `Cm.s2`.
    pub fn key(&self) -> String {
        format!(
            "{}.{}",
            self.coefficient,
            form_key(self.alpha_form, self.alpha_power, self.mach_power)
        )
    }

    /// Short name, e.g. `Cma3`, `CAm1`, `Cms2`.
    pub fn name(&self) -> String {
        format!(
            "{}{}",
            self.coefficient,
            form_key(self.alpha_form, self.alpha_power, self.mach_power)
        )
    }
}

/// The seven coefficient values at one flight condition.
#[derive(Debug, Clone, Copy)]
pub struct CoefficientValues<T> {
    /// Values indexed by [`Coefficient::index`].
    pub v: [T; 7],
}

impl<T: Scalar> CoefficientValues<T> {
    /// Value of one coefficient.
    #[inline]
    pub fn get(&self, c: Coefficient) -> T {
        self.v[c.index()]
    }
}

/// An aerodynamic model: a reference Mach number and a list of terms.
#[derive(Debug, Clone, PartialEq)]
pub struct AeroModel<T = f64> {
    /// Reference Mach number `M_ref` of the `(M − M_ref)` terms.
    pub mach_ref: f64,
    /// The terms; several terms of the same exponents add.
    pub terms: Vec<Term<T>>,
    /// Tables, at most one per coefficient; a table adds to its coefficient's terms.
    pub tables: Vec<Table<T>>,
    /// Mach numbers outside `[lo, hi]` are evaluated at the nearer end (the coefficients held
    /// constant beyond the data, as a flight through a range database's Mach interval needs);
    /// `None` evaluates the model at any Mach, as every fit does.
    pub mach_limits: Option<[f64; 2]>,
}

/// `cos Kα` and `sin Kα` for K ≤ [`MAX_HARMONIC`] (`cos(K+1)α = cos Kα cos α − sin Kα sin α`,
/// `sin(K+1)α = sin Kα cos α + cos Kα sin α`): exact derivatives through the dual numbers.
struct Harmonics<T> {
    cos: [T; MAX_HARMONIC as usize + 1],
    sin: [T; MAX_HARMONIC as usize + 1],
}

impl<T: Scalar> Harmonics<T> {
    fn new(alpha: T) -> Self {
        let (s1, c1) = alpha.sin_cos();
        let mut cos = [c::<T>(1.0); MAX_HARMONIC as usize + 1];
        let mut sin = [c::<T>(0.0); MAX_HARMONIC as usize + 1];
        for k in 1..cos.len() {
            cos[k] = cos[k - 1] * c1 - sin[k - 1] * s1;
            sin[k] = sin[k - 1] * c1 + cos[k - 1] * s1;
        }
        Harmonics { cos, sin }
    }

    fn get(&self, form: AlphaForm, k: u32) -> T {
        let k = (k as usize).min(MAX_HARMONIC as usize);
        match form {
            AlphaForm::Sin => self.sin[k],
            _ => self.cos[k],
        }
    }
}

/// Exponents below this come from a table of products in [`AeroModel::evaluate`] (models use
/// α_t and Mach powers up to 5 or so); higher ones fall back to `powi`.
const POWER_TABLE: usize = 6;

impl<T: Scalar> AeroModel<T> {
    /// Evaluate every coefficient at total angle of attack `alpha_t` (rad) and Mach number `mach`.
    #[inline]
    pub fn evaluate(&self, alpha_t: T, mach: T) -> CoefficientValues<T> {
        let zero: T = c(0.0);
        let mut v = [zero; 7];
        let mach = match self.mach_limits {
            Some([lo, _]) if mach.re() < lo => c(lo),
            Some([_, hi]) if mach.re() > hi => c(hi),
            _ => mach,
        };
        let dm = mach - self.mach_ref;
        // Powers by repeated products (a table of the few exponents a model uses): `powi` of a
        // dual number costs two library calls and a product per term.
        let mut pa = [c::<T>(1.0); POWER_TABLE];
        let mut pm = [c::<T>(1.0); POWER_TABLE];
        for k in 1..POWER_TABLE {
            pa[k] = pa[k - 1] * alpha_t;
            pm[k] = pm[k - 1] * dm;
        }
        let power = |table: &[T; POWER_TABLE], base: T, k: u32| -> T {
            match table.get(k as usize) {
                Some(v) => *v,
                None => base.powi(k as i32),
            }
        };
        // cos Kα_t and sin Kα_t by the angle-addition recurrence from one sin_cos, made only
        // when a harmonic term is present.
        let mut harmonics: Option<Harmonics<T>> = None;
        for t in &self.terms {
            let mut x = t.value;
            match t.alpha_form {
                AlphaForm::Power => {
                    if t.alpha_power > 0 {
                        x *= power(&pa, alpha_t, t.alpha_power);
                    }
                }
                form => {
                    let h = harmonics.get_or_insert_with(|| Harmonics::new(alpha_t));
                    x *= h.get(form, t.alpha_power);
                }
            }
            if t.mach_power > 0 {
                x *= power(&pm, dm, t.mach_power);
            }
            v[t.coefficient.index()] += x;
        }
        for t in &self.tables {
            v[t.grid.coefficient.index()] += t.evaluate(alpha_t, mach);
        }
        CoefficientValues { v }
    }

    /// Value of one coefficient.
    pub fn coefficient(&self, which: Coefficient, alpha_t: T, mach: T) -> T {
        self.evaluate(alpha_t, mach).get(which)
    }
}

impl AeroModel<f64> {
    /// Lift the term values into another scalar type.
    pub fn lift<T: Scalar>(&self) -> AeroModel<T> {
        AeroModel {
            mach_ref: self.mach_ref,
            terms: self
                .terms
                .iter()
                .map(|t| Term {
                    coefficient: t.coefficient,
                    alpha_form: t.alpha_form,
                    alpha_power: t.alpha_power,
                    mach_power: t.mach_power,
                    value: c(t.value),
                })
                .collect(),
            tables: self.tables.iter().map(|t| t.lift()).collect(),
            mach_limits: self.mach_limits,
        }
    }

    /// The table of a coefficient, if it has one.
    pub fn table(&self, coefficient: Coefficient) -> Option<&Table> {
        self.tables
            .iter()
            .find(|t| t.grid.coefficient == coefficient)
    }

    /// The value of the power term with these exponents (0 when absent).
    pub fn term_value(&self, coefficient: Coefficient, alpha_power: u32, mach_power: u32) -> f64 {
        self.form_term_value(coefficient, AlphaForm::Power, alpha_power, mach_power)
    }

    /// The value of the term of this form and these exponents (0 when absent).
    pub fn form_term_value(
        &self,
        coefficient: Coefficient,
        form: AlphaForm,
        alpha_power: u32,
        mach_power: u32,
    ) -> f64 {
        self.terms
            .iter()
            .filter(|t| {
                t.coefficient == coefficient
                    && t.alpha_form == form
                    && t.alpha_power == alpha_power
                    && t.mach_power == mach_power
            })
            .map(|t| t.value)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponent_keys_round_trip() {
        for (a, m) in [(0, 0), (1, 0), (3, 0), (0, 1), (0, 2), (2, 1)] {
            assert_eq!(parse_exponent_key(&exponent_key(a, m)), Some((a, m)));
        }
        assert_eq!(parse_exponent_key("x1"), None);
        assert_eq!(parse_exponent_key(""), None);
        assert_eq!(parse_exponent_key("a"), None);
    }

    #[test]
    fn evaluates_sum_of_terms() {
        let m = AeroModel {
            mach_ref: 2.5,
            terms: vec![
                Term {
                    coefficient: Coefficient::CA,
                    alpha_form: AlphaForm::Power,
                    alpha_power: 0,
                    mach_power: 0,
                    value: 1.55,
                },
                Term {
                    coefficient: Coefficient::CA,
                    alpha_form: AlphaForm::Power,
                    alpha_power: 2,
                    mach_power: 0,
                    value: -1.2,
                },
                Term {
                    coefficient: Coefficient::CA,
                    alpha_form: AlphaForm::Power,
                    alpha_power: 0,
                    mach_power: 1,
                    value: 0.04,
                },
            ],
            tables: vec![],
            mach_limits: None,
        };
        let v = m.coefficient(Coefficient::CA, 0.1, 3.0);
        assert!((v - (1.55 - 1.2 * 0.01 + 0.04 * 0.5)).abs() < 1e-15);
        assert_eq!(m.coefficient(Coefficient::Cm, 0.1, 3.0), 0.0);
    }

    #[test]
    fn form_keys_round_trip() {
        for (f, a, m) in [
            (AlphaForm::Power, 1, 0),
            (AlphaForm::Power, 0, 2),
            (AlphaForm::Cos, 0, 0),
            (AlphaForm::Cos, 2, 1),
            (AlphaForm::Sin, 1, 0),
            (AlphaForm::Sin, 9, 3),
        ] {
            assert_eq!(parse_form_key(&form_key(f, a, m)), Some((f, a, m)));
        }
        for bad in ["s", "c", "s1m", "sx", "s10", "c-1", "s+1", "sm1"] {
            assert_eq!(parse_form_key(bad), None, "{bad}");
        }
    }

    #[test]
    fn harmonics_match_sin_cos_and_their_derivative() {
        use num_dual::Dual64;
        let m = AeroModel {
            mach_ref: 0.6,
            terms: (0..=MAX_HARMONIC)
                .flat_map(|k| {
                    [
                        Term {
                            coefficient: Coefficient::Cm,
                            alpha_form: AlphaForm::Sin,
                            alpha_power: k,
                            mach_power: 0,
                            value: 1.0 / f64::from(k + 1),
                        },
                        Term {
                            coefficient: Coefficient::CA,
                            alpha_form: AlphaForm::Cos,
                            alpha_power: k,
                            mach_power: 1,
                            value: 0.5 / f64::from(k + 1),
                        },
                    ]
                })
                .collect(),
            tables: vec![],
            mach_limits: None,
        };
        let a = 2.1_f64;
        let (mut cm, mut dcm, mut ca) = (0.0, 0.0, 0.0);
        for k in 0..=MAX_HARMONIC {
            let w = 1.0 / f64::from(k + 1);
            cm += w * AlphaForm::Sin.value(k, a);
            dcm += w * AlphaForm::Sin.slope(k, a);
            ca += 0.5 * w * AlphaForm::Cos.value(k, a) * (0.7 - 0.6);
        }
        let v = m
            .lift::<Dual64>()
            .evaluate(Dual64::from(a).derivative(), Dual64::from(0.7));
        // Nine steps of the recurrence: a few ulps per step of |sin|, |cos| ≤ 1.
        assert!((v.get(Coefficient::Cm).re - cm).abs() < 1e-13);
        assert!((v.get(Coefficient::Cm).eps - dcm).abs() < 1e-12);
        assert!((v.get(Coefficient::CA).re - ca).abs() < 1e-13);
    }
}

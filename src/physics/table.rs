//! Coefficient tables: a coefficient given by knot values over total angle of attack α_t (deg),
//! optionally × Mach number, as aerodynamic databases are written (conventions.md §3, "Table
//! terms").
//!
//! ## The interpolant
//!
//! Along α_t, between the knots, either piecewise linear or a **cubic spline** (C²; de Boor, *A
//! Practical Guide to Splines*, 1978, ch. IV; natural — zero second derivative — at a directional
//! coefficient's first knot, zero slope at a scalar one's first knot at 0° and at every table's
//! last knot, so that the clamped extension beyond it stays C¹):
//! on [x_i, x_{i+1}], h = x_{i+1} − x_i, t = (x − x_i)/h,
//!
//! s(x) = (1 − t) c_i + t c_{i+1} + h²/6 [((1 − t)³ − (1 − t)) M_i + (t³ − t) M_{i+1}],
//!
//! where the second derivatives M = R c solve the tridiagonal continuity equations
//! h_{i−1} M_{i−1} + 2 (h_{i−1} + h_i) M_i + h_i M_{i+1} = 6 [(c_{i+1} − c_i)/h_i − (c_i − c_{i−1})/h_{i−1}].
//! The interpolating spline was chosen over a monotone (Fritsch–Carlson) Hermite cubic because it is
//! **linear in the knot values**: the coefficient at any α_t is Σ_k w_k(α_t) c_k with weights that
//! do not depend on the values, so the fit's Jacobian is smooth in the knots, a knot's σ propagates
//! to the curve exactly, and the effective damping of a table is an exact linear functional of its
//! knots. The monotone cubic's slope limiter switches with the values (not linear, and its
//! derivative jumps). The price: a spline may overshoot between knots where the data turn sharply;
//! `interpolation = "linear"` never does. The spline is the default: a fit converges on it in
//! far fewer iterations than on the linear table's kinks (`fit::build`, measured there).
//!
//! **Smooth at α_t = 0.** The force and moment must be smooth functions of the cross-flow velocity
//! (v, w), and α_t = |(v, w)|/u near 0 is not. A directional coefficient (`CN`, `Cm`, `Cnp`, applied
//! along e_c = (0, v, w)/|(v, w)|) must be odd in α_t: it vanishes at 0° (a fit holds such a table's
//! 0° knot at 0, `fit::config`) and a natural end (M₀ = 0) makes its odd extension C². A scalar one
//! (`CA`, `Cmqs`, `Clp`, `Cl0`) must be even: a cubic table starting at 0° is clamped there with zero
//! slope (s′(0) = 0), so that it has no cone point at α_t = 0 — one the trajectory passes near on
//! every cycle of a planar oscillation (as the polynomial model's even powers have none). A linear
//! table keeps its slope at 0° (and its kinks at every knot).
//!
//! Across Mach the table is always linear between the Mach knots (the databases are used that
//! way: a coarse Mach grid, the MSL table's 9 Mach numbers). Outside the knots, in α_t and in Mach,
//! the value is clamped: the end knot's value (a constant extension).

use super::coefficient::Coefficient;
use super::scalar::{c, Scalar};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How a table is interpolated along α_t.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Piecewise linear: never overshoots between knots, but its kinks slow the fit.
    Linear,
    /// Natural cubic spline (C², linear in the knot values): the default, the one the fitter
    /// converges on best.
    #[default]
    Cubic,
}

impl Interpolation {
    /// The name in files (`linear`, `cubic`).
    pub fn as_str(self) -> &'static str {
        match self {
            Interpolation::Linear => "linear",
            Interpolation::Cubic => "cubic",
        }
    }

    /// Parse a file name.
    pub fn parse(s: &str) -> Option<Interpolation> {
        match s {
            "linear" => Some(Interpolation::Linear),
            "cubic" => Some(Interpolation::Cubic),
            _ => None,
        }
    }
}

/// The least spacing of two knots (deg or Mach): knots are keyed to 1e-3 (`Cmqs@a10.125`), so
/// two closer than that would share a key.
pub const KNOT_SPACING_MIN: f64 = 1e-3;
/// The largest α_t knot, deg (α_t is in [0°, 180°]).
pub const ALPHA_KNOT_MAX_DEG: f64 = 180.0;

/// The grid of a table: its coefficient, knots and interpolation (no values). Read from a file it
/// is validated and its spline operator computed ([`TableGrid::new`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridFile")]
pub struct TableGrid {
    /// The coefficient the table belongs to.
    pub coefficient: Coefficient,
    /// α_t knots, deg, increasing.
    pub alpha_deg: Vec<f64>,
    /// Mach knots, increasing; empty for a table in α_t alone.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mach: Vec<f64>,
    /// Interpolation along α_t.
    pub interpolation: Interpolation,
    /// The spline's operator R (second derivatives, per deg², at the α knots = R c),
    /// row-major K × K; empty for linear interpolation.
    #[serde(skip)]
    spline: Vec<f64>,
}

/// A table as written in fit configurations (`[tables.Cmqs]`) and simulation specs, field for
/// field.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableFile {
    /// α_t knots, deg.
    pub alpha_deg: Vec<f64>,
    /// Mach knots (absent: a table in α_t alone).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mach: Vec<f64>,
    /// `cubic` (default) or `linear`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interpolation: Option<String>,
    /// Knot values, α-fastest (in a fit configuration: optional starts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
}

impl TableFile {
    /// The validated grid of `[tables.<coef>]`; errors name the field (`tables.Cmqs.mach[1]: …`).
    pub fn grid(&self, coef: &str) -> Result<TableGrid, String> {
        let c = Coefficient::from_key(coef).ok_or_else(|| {
            format!("tables.{coef}: unknown coefficient (expected CA, CN, Cm, Cmqs, Clp, Cl0, Cnp)")
        })?;
        let interpolation = match &self.interpolation {
            None => Interpolation::default(),
            Some(s) => Interpolation::parse(s).ok_or_else(|| {
                format!("tables.{coef}.interpolation: '{s}' is not one of 'linear', 'cubic'")
            })?,
        };
        TableGrid::new(c, self.alpha_deg.clone(), self.mach.clone(), interpolation)
            .map_err(|e| format!("tables.{coef}.{e}"))
    }

    /// Checks knot values against the grid: one finite value per knot.
    pub fn check_values(&self, coef: &str, grid: &TableGrid, v: &[f64]) -> Result<(), String> {
        if v.len() != grid.n_knots() {
            return Err(format!(
                "tables.{coef}.values: {} values for {} knots ({} α_t × {} Mach, α-fastest)",
                v.len(),
                grid.n_knots(),
                grid.n_alpha(),
                grid.n_mach()
            ));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("tables.{coef}.values[{i}]: must be finite"));
        }
        Ok(())
    }

    /// The table with its values (required here: a simulation's truth).
    pub fn table(&self, coef: &str) -> Result<Table, String> {
        let grid = self.grid(coef)?;
        let v = self
            .values
            .as_ref()
            .ok_or_else(|| format!("tables.{coef}.values: missing (the knot values, α-fastest)"))?;
        self.check_values(coef, &grid, v)?;
        Ok(Table::new(Arc::new(grid), v.clone()))
    }
}

/// The tables of a `[tables]` section, in coefficient order.
pub fn tables_from_file(
    tables: &std::collections::BTreeMap<String, TableFile>,
) -> Result<Vec<Table>, String> {
    tables.iter().map(|(c, t)| t.table(c)).collect()
}

/// A grid as written in files.
#[derive(Deserialize)]
struct GridFile {
    coefficient: Coefficient,
    alpha_deg: Vec<f64>,
    #[serde(default)]
    mach: Vec<f64>,
    interpolation: Interpolation,
}

impl TryFrom<GridFile> for TableGrid {
    type Error = String;
    fn try_from(f: GridFile) -> Result<TableGrid, String> {
        TableGrid::new(f.coefficient, f.alpha_deg, f.mach, f.interpolation)
    }
}

/// Checks a knot list: finite, strictly increasing by at least [`KNOT_SPACING_MIN`], within
/// `range`; the error names the field.
fn check_knots(field: &str, knots: &[f64], range: (f64, f64)) -> Result<(), String> {
    for (i, k) in knots.iter().enumerate() {
        if !k.is_finite() || *k < range.0 || *k > range.1 {
            return Err(format!(
                "{field}[{i}]: knot {k} outside [{}, {}]",
                range.0, range.1
            ));
        }
        if i > 0 && *k < knots[i - 1] + KNOT_SPACING_MIN {
            return Err(format!(
                "{field}[{i}]: knots must increase (by ≥ {KNOT_SPACING_MIN}); {k} follows {}",
                knots[i - 1]
            ));
        }
    }
    Ok(())
}

impl TableGrid {
    /// A validated grid. Errors name the field (`alpha_deg[3]: …`).
    pub fn new(
        coefficient: Coefficient,
        alpha_deg: Vec<f64>,
        mach: Vec<f64>,
        interpolation: Interpolation,
    ) -> Result<TableGrid, String> {
        if alpha_deg.len() < 2 {
            return Err(format!(
                "alpha_deg: a table needs at least 2 knots, found {}",
                alpha_deg.len()
            ));
        }
        check_knots("alpha_deg", &alpha_deg, (0.0, ALPHA_KNOT_MAX_DEG))?;
        if mach.len() == 1 {
            return Err(
                "mach: a Mach axis needs at least 2 knots (leave it out for a table in α_t alone)"
                    .into(),
            );
        }
        check_knots("mach", &mach, (0.0, f64::INFINITY))?;
        let spline = match interpolation {
            Interpolation::Linear => vec![],
            Interpolation::Cubic => spline_operator(
                &alpha_deg,
                !coefficient.is_directional() && alpha_deg[0] == 0.0,
                // A directional coefficient is odd about 180° as about 0°: natural there too.
                !(coefficient.is_directional() && alpha_deg.last() == Some(&ALPHA_KNOT_MAX_DEG)),
            ),
        };
        Ok(TableGrid {
            coefficient,
            alpha_deg,
            mach,
            interpolation,
            spline,
        })
    }

    /// Number of α_t knots.
    pub fn n_alpha(&self) -> usize {
        self.alpha_deg.len()
    }

    /// Number of Mach slices (1 for a table in α_t alone).
    pub fn n_mach(&self) -> usize {
        self.mach.len().max(1)
    }

    /// Number of knot values.
    pub fn n_knots(&self) -> usize {
        self.n_alpha() * self.n_mach()
    }

    /// The knot of value index `k` (α-fastest: k = i_mach · n_alpha + i_alpha): (α_t deg, Mach).
    pub fn knot(&self, k: usize) -> (f64, Option<f64>) {
        let (ia, im) = (k % self.n_alpha(), k / self.n_alpha());
        (self.alpha_deg[ia], self.mach.get(im).copied())
    }

    /// The value index of the knot at (α_t deg, Mach) keyed to 1e-3, if it is one of the grid's.
    pub fn knot_index(&self, alpha_milli: i64, mach_milli: Option<i64>) -> Option<usize> {
        let ia = self
            .alpha_deg
            .iter()
            .position(|a| milli(*a) == alpha_milli)?;
        let im = match (mach_milli, self.mach.is_empty()) {
            (None, true) => 0,
            (Some(m), false) => self.mach.iter().position(|x| milli(*x) == m)?,
            _ => return None,
        };
        Some(im * self.n_alpha() + ia)
    }

    /// The weights w_k with value = Σ_k w_k c_k at (α_t deg, Mach): the table as a linear
    /// functional of its knot values (module page).
    pub fn weights(&self, alpha_deg: f64, mach: f64) -> Vec<f64> {
        let mut w = vec![0.0; self.n_knots()];
        let along = self.alpha_weights(alpha_deg);
        for (im, wm) in self.mach_weights(mach) {
            for (ia, wa) in along.iter().enumerate() {
                w[im * self.n_alpha() + ia] += wm * wa;
            }
        }
        w
    }

    /// The hat (linear-interpolation) weight of each knot at (α_t deg, Mach): how much of a knot's
    /// own change the model sees there, used to tell whether data reach a knot.
    pub fn hat_weights(&self, alpha_deg: f64, mach: f64) -> Vec<f64> {
        let mut w = vec![0.0; self.n_knots()];
        let (i, t) = interval(&self.alpha_deg, alpha_deg);
        for (im, wm) in self.mach_weights(mach) {
            w[im * self.n_alpha() + i] += wm * (1.0 - t);
            if t > 0.0 {
                w[im * self.n_alpha() + i + 1] += wm * t;
            }
        }
        w
    }

    /// The Mach slices and weights at `mach` (one slice with weight 1 without a Mach axis).
    fn mach_weights(&self, mach: f64) -> Vec<(usize, f64)> {
        if self.mach.is_empty() {
            return vec![(0, 1.0)];
        }
        let (i, t) = interval(&self.mach, mach);
        if t > 0.0 {
            vec![(i, 1.0 - t), (i + 1, t)]
        } else {
            vec![(i, 1.0)]
        }
    }

    /// The weights along α_t of one Mach slice.
    fn alpha_weights(&self, alpha_deg: f64) -> Vec<f64> {
        let n = self.n_alpha();
        let mut w = vec![0.0; n];
        let (i, t) = interval(&self.alpha_deg, alpha_deg);
        w[i] += 1.0 - t;
        if t > 0.0 {
            w[i + 1] += t;
            if !self.spline.is_empty() {
                let h = self.alpha_deg[i + 1] - self.alpha_deg[i];
                let (a, b) = cubic_parts(t, h);
                for (k, wk) in w.iter_mut().enumerate() {
                    *wk += a * self.spline[i * n + k] + b * self.spline[(i + 1) * n + k];
                }
            }
        }
        w
    }

    /// The value at (α_t rad, Mach) from knot values `values` and their second derivatives
    /// `second` ([`TableGrid::second_derivatives`]), in any scalar type.
    pub fn evaluate<T: Scalar>(&self, values: &[T], second: &[T], alpha_t_rad: T, mach: T) -> T {
        let alpha_deg = alpha_t_rad * c::<T>(180.0 / std::f64::consts::PI);
        let n = self.n_alpha();
        let slice = |im: usize| -> T {
            let (i, t) = interval_scalar(&self.alpha_deg, alpha_deg);
            let base = im * n;
            let Some(t) = t else {
                return values[base + i];
            };
            let one: T = c(1.0);
            let mut v = (one - t) * values[base + i] + t * values[base + i + 1];
            if !second.is_empty() {
                let h = self.alpha_deg[i + 1] - self.alpha_deg[i];
                let u = one - t;
                v += c::<T>(h * h / 6.0)
                    * ((u * u * u - u) * second[base + i] + (t * t * t - t) * second[base + i + 1]);
            }
            v
        };
        if self.mach.is_empty() {
            return slice(0);
        }
        match interval_scalar(&self.mach, mach) {
            (i, None) => slice(i),
            (i, Some(t)) => (c::<T>(1.0) - t) * slice(i) + t * slice(i + 1),
        }
    }

    /// The spline's second derivatives at the knots (per deg², R c slice by slice); empty for
    /// linear interpolation.
    pub fn second_derivatives<T: Scalar>(&self, values: &[T]) -> Vec<T> {
        if self.spline.is_empty() {
            return vec![];
        }
        let n = self.n_alpha();
        let mut out = vec![c::<T>(0.0); values.len()];
        for im in 0..self.n_mach() {
            for i in 0..n {
                let mut s = c::<T>(0.0);
                for k in 0..n {
                    let r = self.spline[i * n + k];
                    if r != 0.0 {
                        s += values[im * n + k] * r;
                    }
                }
                out[im * n + i] = s;
            }
        }
        out
    }
}

/// A value keyed to 1e-3 (the knot keys' resolution, [`KNOT_SPACING_MIN`]).
pub fn milli(v: f64) -> i64 {
    (v * 1000.0).round() as i64
}

/// `10`, `2.5`, `10.125`: a key's number from its 1e-3 units, without trailing zeros.
pub fn milli_text(m: i64) -> String {
    let s = format!("{:.3}", m as f64 / 1000.0);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The interval of `x` among increasing `knots`: (i, t) with x = knots[i] + t (knots[i+1] −
/// knots[i]), t in [0, 1); clamped outside (t = 0 at the end knot).
fn interval(knots: &[f64], x: f64) -> (usize, f64) {
    let last = knots.len() - 1;
    if x.is_nan() || x <= knots[0] {
        return (0, 0.0);
    }
    if x >= knots[last] {
        return (last, 0.0);
    }
    let i = knots.partition_point(|k| *k <= x) - 1;
    (i, (x - knots[i]) / (knots[i + 1] - knots[i]))
}

/// [`interval`] in a scalar type: `None` when clamped to knot i (a constant there).
fn interval_scalar<T: Scalar>(knots: &[f64], x: T) -> (usize, Option<T>) {
    let xr = x.re();
    let last = knots.len() - 1;
    if xr.is_nan() || xr <= knots[0] {
        return (0, None);
    }
    if xr >= knots[last] {
        return (last, None);
    }
    let i = knots.partition_point(|k| *k <= xr) - 1;
    let h = knots[i + 1] - knots[i];
    (i, Some((x - knots[i]) * (1.0 / h)))
}

/// The cubic parts of the spline on an interval of width h at t: h²/6 ((1−t)³ − (1−t)) and
/// h²/6 (t³ − t), the multipliers of M_i and M_{i+1}.
fn cubic_parts(t: f64, h: f64) -> (f64, f64) {
    let u = 1.0 - t;
    let f = h * h / 6.0;
    (f * (u * u * u - u), f * (t * t * t - t))
}

/// The spline's operator R (module page): M = R c, row-major K × K. The far end is clamped with
/// zero slope (s′(x_{K−1}) = 0) when `clamped_end`, so that the constant extension beyond it is
/// C¹, else natural (M_{K−1} = 0: a directional table ending at 180°, odd about it); the first end
/// is clamped the same way when `even`, else natural (M₀ = 0). The clamped rows are de Boor's
/// (1978, ch. IV) "complete" end conditions with zero slope: 2 h₀ M₀ + h₀ M₁ = 6 (c₁ − c₀)/h₀ and
/// h M_{K−2} + 2 h M_{K−1} = −6 (c_{K−1} − c_{K−2})/h.
fn spline_operator(x: &[f64], even: bool, clamped_end: bool) -> Vec<f64> {
    let n = x.len();
    let mut r = vec![0.0; n * n];
    let lo = usize::from(!even);
    let hi = usize::from(!clamped_end && n - lo > 1);
    // Unknowns M_lo … M_{n−1−hi}.
    let m = n - lo - hi;
    if m == 0 {
        // Two knots, both ends natural: the straight line.
        return r;
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let mut a = nalgebra::DMatrix::<f64>::zeros(m, m);
    let mut d = nalgebra::DMatrix::<f64>::zeros(m, n);
    for j in 0..m {
        let i = j + lo;
        // (coefficient of M_{i−1}, of M_i, of M_{i+1}) and the right-hand side's c weights.
        let (left, diag, right) = match i {
            0 => (0.0, 2.0 * h[0], h[0]),
            _ if i == n - 1 => (h[i - 1], 2.0 * h[i - 1], 0.0),
            _ => (h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]),
        };
        a[(j, j)] = diag;
        if j > 0 {
            a[(j, j - 1)] = left;
        }
        if j + 1 < m {
            a[(j, j + 1)] = right;
        }
        if i > 0 {
            d[(j, i - 1)] += 6.0 / h[i - 1];
            d[(j, i)] -= 6.0 / h[i - 1];
        }
        if i + 1 < n {
            d[(j, i)] -= 6.0 / h[i];
            d[(j, i + 1)] += 6.0 / h[i];
        }
    }
    // A is diagonally dominant (2(h₋ + h₊) > h₋ + h₊; the clamped rows 2h > h), so it is regular.
    let inner = a
        .lu()
        .solve(&d)
        .expect("a diagonally dominant matrix is regular");
    for j in 0..m {
        for k in 0..n {
            r[(j + lo) * n + k] = inner[(j, k)];
        }
    }
    r
}

/// A table with its knot values (any scalar type): part of an [`super::AeroModel`].
#[derive(Debug, Clone, PartialEq)]
pub struct Table<T = f64> {
    /// The grid (shared by every model built on it).
    pub grid: Arc<TableGrid>,
    /// Knot values, α-fastest ([`TableGrid::knot`]).
    pub values: Vec<T>,
    /// Second derivatives of the spline at the knots (empty for linear).
    second: Vec<T>,
}

impl<T: Scalar> Table<T> {
    /// A table on `grid` with knot values `values` (α-fastest).
    pub fn new(grid: Arc<TableGrid>, values: Vec<T>) -> Table<T> {
        assert_eq!(values.len(), grid.n_knots(), "one value per knot");
        let second = grid.second_derivatives(&values);
        Table {
            grid,
            values,
            second,
        }
    }

    /// The value at (α_t rad, Mach).
    #[inline]
    pub fn evaluate(&self, alpha_t_rad: T, mach: T) -> T {
        self.grid
            .evaluate(&self.values, &self.second, alpha_t_rad, mach)
    }
}

impl Table<f64> {
    /// The table in another scalar type.
    pub fn lift<T: Scalar>(&self) -> Table<T> {
        Table::new(
            self.grid.clone(),
            self.values.iter().map(|v| c(*v)).collect(),
        )
    }
}

#[cfg(test)]
mod tests;

//! The aerodynamic database: `C_A`, `C_N`, `C_m`, `C_mqs` on an α_t × Mach grid, from the
//! campaign's converged fits, only where the data reached.
//!
//! ## Construction
//!
//! - **Grid.** Mach points are the multiples of `database.mach_step` within the Mach range covered
//!   by the converged fits; α_t points are the multiples of `database.alpha_t_step_deg` from 0 up to
//!   the largest α_t covered plus half a step (the cell rule below).
//! - **Which fit at a Mach point.** The candidates are the converged fits (single shots and groups)
//!   whose Mach range (over their stations) contains the point. Group fits are preferred — they pool
//!   several shots, and their nonlinear terms are the better determined — then the fit whose mean
//!   Mach is nearest the point (where its Mach polynomial is best supported), then the name. A Mach
//!   point no fit covers is left empty: no extrapolation in Mach.
//! - **Cells.** At each α_t point inside the chosen fit's α_t coverage — the range of the model
//!   α_t at its stations, widened by half an α_t step at each end since a grid point stands for the
//!   cell around it — the fit's model is evaluated, `C = Σ c_j α_t^a_j (M − M_ref)^b_j`, with the
//!   delta-method 1σ `√(gᵀΣg)`, `g_j = α_t^a_j (M − M_ref)^b_j`, `Σ_jk = ρ_jk σ_j σ_k` from the fit's
//!   correlation matrix looked up by term key (held terms add no variance), by the one evaluator
//!   [`crate::analysis::coefficients`] — a table knot with its table's weight at the cell, so a
//!   tabled coefficient's cells carry the full covariance of its knots. Other cells are empty.
//!
//! The CSV (`database.csv`) has a row per grid point: `mach, alpha_t_deg, source, C_A, σ, …`, empty
//! fields for empty cells.

use super::file::DatabaseFile;
use super::run::CampaignRun;
use crate::analysis::coefficients::FittedCoefficients;
use crate::fit::result::{CoefficientEstimate, Correlation};
use crate::physics::table::TableGrid;
use crate::physics::Coefficient;
use std::borrow::Cow;
use std::fmt::Write as _;

/// The coefficients the database holds, in column order.
pub const COEFFICIENTS: [Coefficient; 4] = [
    Coefficient::CA,
    Coefficient::CN,
    Coefficient::Cm,
    Coefficient::Cmqs,
];

/// Whether a fit is of one shot or a group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SourceKind {
    /// A multiple fit.
    Group,
    /// A single-shot fit.
    Single,
}

/// A converged fit seen as a source of coefficients: a single shot's or a group's.
#[derive(Debug, Clone)]
pub struct FitSource<'a> {
    /// Shot id or group name.
    pub name: String,
    /// Single or group.
    pub kind: SourceKind,
    /// Mach range over the stations.
    pub mach_range: [f64; 2],
    /// Mean Mach over the stations.
    pub mean_mach: f64,
    /// Model α_t range at the stations, deg.
    pub alpha_t_range_deg: [f64; 2],
    /// Reference Mach of the terms.
    pub mach_ref: f64,
    /// The terms (a group's as the campaign's `uncertainty` takes them:
    /// [`crate::fit::GroupFitResult::shared_terms`]).
    pub coefficients: Cow<'a, [CoefficientEstimate]>,
    /// Their correlation.
    pub correlation: Cow<'a, Correlation>,
    /// The grids of the tables whose knots are among the terms.
    pub tables: &'a [TableGrid],
}

impl FitSource<'_> {
    /// The evaluator of this source's terms ([`FittedCoefficients`]).
    pub fn fitted(&self) -> FittedCoefficients {
        FittedCoefficients::new(self.mach_ref, &self.coefficients, &self.correlation)
            .with_tables(self.tables)
    }

    /// `C(α_t, M)` and its delta-method 1σ (`None` when no term of `which` has a σ).
    pub fn evaluate(&self, which: Coefficient, alpha_t_rad: f64, mach: f64) -> (f64, Option<f64>) {
        let e = self.fitted().evaluate(which, alpha_t_rad, mach);
        (e.value, e.sigma)
    }

    /// The α_t-power-`a` part of `which` at Mach `mach`: `Σ_b c_(a,b) (M − M_ref)^b` with its
    /// delta-method 1σ, or `None` when the fit has no such term.
    pub fn alpha_term_at(
        &self,
        which: Coefficient,
        alpha_power: u32,
        mach: f64,
    ) -> Option<(f64, Option<f64>)> {
        self.fitted()
            .alpha_part(which, alpha_power, mach)
            .map(|e| (e.value, e.sigma))
    }
}

/// The converged fits of a run as coefficient sources: groups first (in run order, their shared
/// terms with the campaign's `uncertainty`), then shots.
pub fn sources(run: &CampaignRun) -> Vec<FitSource<'_>> {
    let mut v = Vec::new();
    for g in &run.groups {
        if let Some(r) = g.converged_fit() {
            let shared = r.shared_terms(run.campaign.uncertainty);
            v.push(FitSource {
                name: g.name.clone(),
                kind: SourceKind::Group,
                mach_range: r.mach_range,
                mean_mach: super::group_mean_mach(r),
                alpha_t_range_deg: r.alpha_t_range_deg,
                mach_ref: r.mach_ref,
                coefficients: shared.coefficients,
                correlation: shared.correlation,
                tables: r.members.first().map_or(&[], |m| &m.tables[..]),
            });
        }
    }
    for s in &run.shots {
        if let Some(f) = s.converged_fit() {
            v.push(FitSource {
                name: f.shot.clone(),
                kind: SourceKind::Single,
                mach_range: f.mach_range,
                mean_mach: super::mean_mach(f),
                alpha_t_range_deg: f.alpha_t_range_deg,
                mach_ref: f.mach_ref,
                coefficients: Cow::Borrowed(&f.coefficients),
                correlation: Cow::Borrowed(&f.correlation),
                tables: &f.tables,
            });
        }
    }
    v
}

/// One cell: value and 1σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatabaseCell {
    /// The coefficient.
    pub value: f64,
    /// Its delta-method 1σ (`None` when all its terms are held).
    pub sigma: Option<f64>,
}

/// The fit chosen at one Mach point.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSource {
    /// Shot id or group name.
    pub name: String,
    /// Single or group.
    pub kind: SourceKind,
    /// Its α_t coverage (widened by half a step), deg.
    pub alpha_t_cover_deg: [f64; 2],
}

/// The database.
#[derive(Debug, Clone, PartialEq)]
pub struct AeroDatabase {
    /// Mach grid.
    pub mach: Vec<f64>,
    /// α_t grid, deg.
    pub alpha_t_deg: Vec<f64>,
    /// The fit used at each Mach point (`None`: no fit covers it).
    pub sources: Vec<Option<ColumnSource>>,
    /// `cells[c][i_alpha][i_mach]` for `c` in [`COEFFICIENTS`] order.
    pub cells: Vec<Vec<Vec<Option<DatabaseCell>>>>,
}

impl AeroDatabase {
    /// Build the database from the converged fits of a run (see the module page).
    pub fn build(run: &CampaignRun, grid: &DatabaseFile) -> AeroDatabase {
        Self::from_sources(&sources(run), grid)
    }

    /// Build the database from coefficient sources.
    pub fn from_sources(src: &[FitSource], grid: &DatabaseFile) -> AeroDatabase {
        let empty = AeroDatabase {
            mach: vec![],
            alpha_t_deg: vec![],
            sources: vec![],
            cells: vec![vec![]; COEFFICIENTS.len()],
        };
        if src.is_empty() {
            return empty;
        }
        let lo = src
            .iter()
            .map(|s| s.mach_range[0])
            .fold(f64::INFINITY, f64::min);
        let hi = src
            .iter()
            .map(|s| s.mach_range[1])
            .fold(f64::NEG_INFINITY, f64::max);
        let a_hi = src
            .iter()
            .map(|s| s.alpha_t_range_deg[1])
            .fold(0.0, f64::max);
        let (ms, astep) = (grid.mach_step, grid.alpha_t_step_deg);
        let k0 = (lo / ms - 1e-9).ceil() as i64;
        let k1 = (hi / ms + 1e-9).floor() as i64;
        let mach: Vec<f64> = (k0..=k1).map(|k| round_grid(k as f64 * ms)).collect();
        let a_n = (a_hi / astep + 0.5).floor() as i64;
        let alpha_t_deg: Vec<f64> = (0..=a_n.max(0))
            .map(|k| round_grid(k as f64 * astep))
            .collect();
        let mut sources = Vec::with_capacity(mach.len());
        let mut cells = vec![vec![vec![None; mach.len()]; alpha_t_deg.len()]; COEFFICIENTS.len()];
        for (im, &m) in mach.iter().enumerate() {
            let chosen = src
                .iter()
                .filter(|s| s.mach_range[0] - 1e-9 <= m && m <= s.mach_range[1] + 1e-9)
                .min_by(|a, b| {
                    a.kind
                        .cmp(&b.kind)
                        .then((a.mean_mach - m).abs().total_cmp(&(b.mean_mach - m).abs()))
                        .then(a.name.cmp(&b.name))
                });
            let Some(s) = chosen else {
                sources.push(None);
                continue;
            };
            let cover = [
                s.alpha_t_range_deg[0] - 0.5 * astep,
                s.alpha_t_range_deg[1] + 0.5 * astep,
            ];
            let fitted = s.fitted();
            for (ia, &a) in alpha_t_deg.iter().enumerate() {
                if a < cover[0] || a > cover[1] {
                    continue;
                }
                for (ic, &c) in COEFFICIENTS.iter().enumerate() {
                    let e = fitted.evaluate(c, a.to_radians(), m);
                    cells[ic][ia][im] = Some(DatabaseCell {
                        value: e.value,
                        sigma: e.sigma,
                    });
                }
            }
            sources.push(Some(ColumnSource {
                name: s.name.clone(),
                kind: s.kind,
                alpha_t_cover_deg: cover,
            }));
        }
        AeroDatabase {
            mach,
            alpha_t_deg,
            sources,
            cells,
        }
    }

    /// The database as CSV: a row per grid point, Mach-major; empty fields for empty cells.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("mach,alpha_t_deg,source,source_kind");
        for c in COEFFICIENTS {
            let _ = write!(s, ",{c},{c}_sigma");
        }
        s.push('\n');
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
        for (im, m) in self.mach.iter().enumerate() {
            for (ia, a) in self.alpha_t_deg.iter().enumerate() {
                let src = &self.sources[im];
                let covered = self.cells[0][ia][im].is_some();
                let (name, kind) = match src {
                    Some(c) if covered => (
                        csv_field(&c.name),
                        match c.kind {
                            SourceKind::Group => "group",
                            SourceKind::Single => "shot",
                        },
                    ),
                    _ => (String::new(), ""),
                };
                let _ = write!(s, "{m},{a},{name},{kind}");
                for ic in 0..COEFFICIENTS.len() {
                    let cell = self.cells[ic][ia][im];
                    let _ = write!(
                        s,
                        ",{},{}",
                        opt(cell.map(|c| c.value)),
                        opt(cell.and_then(|c| c.sigma))
                    );
                }
                s.push('\n');
            }
        }
        s
    }
}

/// A grid value without binary noise (0.1·3 → 0.3).
fn round_grid(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

/// The tables of the converged fits on their own grids (`database-tables.csv`; `None` when no
/// source has a table): a row per source and knot, `source, source_kind, coefficient, knot,
/// alpha_t_deg, mach, value, sigma`. The value is the whole coefficient at the knot — its table plus
/// any polynomial (Mach) terms beside it — at the knot's Mach, or at the source's mean Mach for a
/// table in α_t alone, with the delta-method 1σ over the source's full covariance (the same
/// evaluator as the cells, [`FittedCoefficients`]); a held knot (not reached by the data, or a
/// directional table's 0° knot) has its held value and no σ.
pub fn tables_csv(src: &[FitSource]) -> Option<String> {
    if src.iter().all(|s| s.tables.is_empty()) {
        return None;
    }
    let mut out =
        String::from("source,source_kind,coefficient,knot,alpha_t_deg,mach,value,sigma\n");
    for s in src {
        let fitted = s.fitted();
        let kind = match s.kind {
            SourceKind::Group => "group",
            SourceKind::Single => "shot",
        };
        for g in s.tables {
            for k in 0..g.n_knots() {
                let (alpha_deg, mach) = g.knot(k);
                let mach = mach.unwrap_or(s.mean_mach);
                let e = fitted.evaluate(g.coefficient, alpha_deg.to_radians(), mach);
                let key = crate::fit::config::TermKey::knot_of(g, k).key();
                let held = s.coefficients.iter().any(|c| c.key == key && c.fixed);
                let _ = writeln!(
                    out,
                    "{},{kind},{},{},{alpha_deg},{mach},{},{}",
                    csv_field(&s.name),
                    g.coefficient,
                    csv_field(&key),
                    e.value,
                    e.sigma
                        .filter(|_| !held)
                        .map_or(String::new(), |v| format!("{v}"))
                );
            }
        }
    }
    Some(out)
}

/// One stable trim of a source ([`trims`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SourceTrim {
    /// Shot id or group name.
    pub name: String,
    /// Single or group.
    pub kind: SourceKind,
    /// The source's mean Mach number, where the trim is taken.
    pub mach: f64,
    /// The source's Mach range over its stations.
    pub mach_range: [f64; 2],
    /// The trim and the model there (rad; 1/rad).
    pub at: crate::analysis::stability::trim::TrimQuantities,
    /// A group's: the trim followed over its Mach span, `(mach, quantities)` at
    /// [`TRIM_CURVE_POINTS`] Mach numbers (empty for a shot, whose terms are local in Mach).
    pub curve: Vec<(f64, crate::analysis::stability::trim::TrimQuantities)>,
}

/// Mach points of a group's trim curve over its span.
pub const TRIM_CURVE_POINTS: usize = 21;

/// The statically stable trims of every source's `C_m` inside the α_t range its data covered, at
/// its mean Mach number: `α_eq`, `C_mα` and `C_mqs` there with their delta-method σ over the
/// source's covariance, the trim's movement with the terms included
/// ([`FittedCoefficients::trim_quantities`]; a shot's are its fit's `trim` block).
pub fn trims(src: &[FitSource]) -> Vec<SourceTrim> {
    let mut out = vec![];
    for s in src {
        let fitted = s.fitted();
        let [lo, hi] = s.alpha_t_range_deg;
        for t in fitted.stable_trims_rad(s.mean_mach) {
            if !(lo..=hi).contains(&t.to_degrees()) {
                continue;
            }
            let curve = match s.kind {
                SourceKind::Single => vec![],
                SourceKind::Group => trim_curve(&fitted, t, s.mean_mach, s.mach_range),
            };
            out.push(SourceTrim {
                name: s.name.clone(),
                kind: s.kind,
                mach: s.mean_mach,
                mach_range: s.mach_range,
                at: fitted.trim_quantities(t, s.mean_mach),
                curve,
            });
        }
    }
    out
}

/// The trim `t` at `mach` followed over `range` (continuation from the mean Mach outwards; the
/// curve stops where the trim is lost).
fn trim_curve(
    fitted: &FittedCoefficients,
    t: f64,
    mach: f64,
    range: [f64; 2],
) -> Vec<(f64, crate::analysis::stability::trim::TrimQuantities)> {
    let n = TRIM_CURVE_POINTS;
    let machs: Vec<f64> = (0..n)
        .map(|i| range[0] + (range[1] - range[0]) * i as f64 / (n - 1) as f64)
        .collect();
    let split = machs.partition_point(|m| *m < mach);
    let mut out = vec![];
    for side in [&machs[..split], &machs[split..]] {
        let up = side.first().is_some_and(|m| *m >= mach);
        let order: Vec<f64> = if up {
            side.to_vec()
        } else {
            side.iter().rev().copied().collect()
        };
        let mut a = t;
        for m in order {
            match fitted.follow_trim(a, m) {
                Some(r) => {
                    a = r;
                    out.push((m, fitted.trim_quantities(r, m)));
                }
                None => break,
            }
        }
    }
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}

/// The trims of the sources as CSV (`database-trims.csv`; `None` when no source has a stable
/// trim away from 0° inside its data): a row per source and trim, `source, source_kind, mach,
/// alpha_eq_deg, sigma_deg, cm_alpha, cm_alpha_sigma, cmqs, cmqs_sigma`.
pub fn trims_csv(src: &[FitSource]) -> Option<String> {
    let rows = trims(src);
    if rows.is_empty() {
        return None;
    }
    let o = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    let mut out = String::from(
        "source,source_kind,mach,alpha_eq_deg,sigma_deg,cm_alpha,cm_alpha_sigma,cmqs,cmqs_sigma\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{}",
            csv_field(&r.name),
            match r.kind {
                SourceKind::Group => "group",
                SourceKind::Single => "shot",
            },
            r.mach,
            r.at.alpha_eq.value.to_degrees(),
            o(r.at.alpha_eq.sigma.map(f64::to_degrees)),
            r.at.cm_alpha.value,
            o(r.at.cm_alpha.sigma),
            r.at.cmqs.value,
            o(r.at.cmqs.sigma)
        );
    }
    Some(out)
}

/// Quote a CSV field when it needs it.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(c: Coefficient, a: u32, m: u32, v: f64, s: f64) -> CoefficientEstimate {
        CoefficientEstimate {
            name: format!("{c}{a}{m}"),
            key: format!("{c}.a{a}m{m}"),
            coefficient: c,
            alpha_form: Default::default(),
            alpha_power: a,
            mach_power: m,
            alpha_deg: None,
            mach: None,
            value: v,
            sigma: Some(s),
            sigma_crb: None,
            ci95: None,
            fixed: false,
            at_bound: false,
            sigma_colored: None,
            sigma_data: None,
        }
    }

    #[test]
    fn groups_win_and_cells_stay_within_coverage() {
        let ca = [
            est(Coefficient::CA, 0, 0, 1.5, 0.01),
            est(Coefficient::CA, 0, 1, -0.1, 0.01),
        ];
        let corr = Correlation::default();
        let single = FitSource {
            name: "S".into(),
            kind: SourceKind::Single,
            mach_range: [2.0, 2.6],
            mean_mach: 2.5,
            alpha_t_range_deg: [1.0, 5.0],
            mach_ref: 2.5,
            coefficients: Cow::Borrowed(&ca),
            correlation: Cow::Borrowed(&corr),
            tables: &[],
        };
        let group = FitSource {
            name: "G".into(),
            kind: SourceKind::Group,
            mach_range: [2.2, 3.0],
            mean_mach: 2.8,
            alpha_t_range_deg: [0.5, 9.0],
            ..single.clone()
        };
        let db = AeroDatabase::from_sources(
            &[single, group],
            &DatabaseFile {
                mach_step: 0.25,
                alpha_t_step_deg: 2.0,
            },
        );
        assert_eq!(db.mach, vec![2.0, 2.25, 2.5, 2.75, 3.0]);
        // Up to 9° + half a step.
        assert_eq!(db.alpha_t_deg, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let names: Vec<_> = db
            .sources
            .iter()
            .map(|s| s.as_ref().unwrap().name.as_str())
            .collect();
        assert_eq!(names, ["S", "G", "G", "G", "G"]);
        // At M = 2.0 the single covers α_t ∈ [0, 6]: 0 and 6 are in by the half-step widening, 8 not.
        assert!(db.cells[0][0][0].is_some() && db.cells[0][3][0].is_some());
        assert!(db.cells[0][4][0].is_none());
        assert!(db.cells[0][5][1].is_some());
        // C_A(α, M = 2) = 1.5 − 0.1·(2 − 2.5); σ = √(0.01² + 0.5²·0.01²) (uncorrelated).
        let c = db.cells[0][1][0].unwrap();
        assert!((c.value - 1.55).abs() < 1e-12);
        assert!((c.sigma.unwrap() - (1e-4f64 + 0.25e-4).sqrt()).abs() < 1e-12);
        // No C_m terms: zero with no σ.
        assert_eq!(db.cells[2][1][0].unwrap().sigma, None);
    }
}

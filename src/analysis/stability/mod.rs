//! Dynamic stability of the fitted model: effective (cycle-averaged) pitch damping, the
//! dynamic-stability indicator ξ, amplitude growth, limit cycles and the predicted amplitude
//! envelope — the energy method of Schoenenberger & Queen, "Limit Cycle Analysis Applied to the
//! Oscillations of Decelerating Blunt-Body Entry Vehicles", RTO-MP-AVT-152, 2008, on the linear
//! theory of Murphy (*Free Flight Motion of Symmetric Missiles*, BRL Report 1216, 1963) and McCoy
//! (*Modern Exterior Ballistics*, 1999, ch. 9–10).
//!
//! ## Effective damping
//!
//! For a planar oscillation `α = A sin φ` the damping moment `C_mqs(α_t) q̂` does the work
//! `∮ C_mqs α̇ dα ∝ ∫ C_mqs(A|sin φ|) cos²φ dφ` per cycle; the constant damping that does the same
//! work is
//!
//! `C_mqs,eff(A, M) = ∫₀²ᵖ C_mqs(A|sin φ|, M) cos²φ dφ / ∫₀²ᵖ cos²φ dφ`
//!
//! (α_t = |α| ≥ 0, conventions.md §2). For a term `c α_t^k` it is `c w_k A^k` with
//! `w_k = (4/π) J_k`, `J_k = ∫₀^{π/2} sin^kφ cos²φ dφ`, `J_0 = π/4`, `J_1 = 1/3`,
//! `J_k = (k−1)/(k+2) J_{k−2}` (integration by parts; Gradshteyn & Ryzhik 2.511): `w_0 = 1`,
//! `w_1 = 4/(3π)`, `w_2 = 1/4`, `w_3 = 8/(15π)`, `w_4 = 1/8` — so `c0 + c2 α_t²` gives
//! `c0 + c2 A²/4`. In a circular (coning) motion α_t stays at `A` and the effective value is
//! `C_mqs(A, M)` itself. Both are linear in the terms, so their σ is the delta method of
//! [`super::coefficients`], exact for a linear functional.
//!
//! A table of `C_mqs` ([`crate::physics::table`]) is linear in its knots too: its effective damping
//! is `Σ_k W_k(A, M) c_k` with `W_k(A, M) = ⟨w_k(A|sin φ|, M) cos²φ⟩ / ⟨cos²φ⟩` over the table's
//! weights `w_k`, computed by the midpoint rule on [`PLANAR_QUADRATURE_POINTS`] phases
//! ([`planar_table_weights`]); `∂/∂A` by a central difference of it. A table of `C_A` enters
//! `C_D` by its value at 0°, one of `C_N` enters `C_Nα` by its slope there.
//!
//! The inverse ([`local_from_effective`]) recovers a local polynomial `Σ c_ab α_t^a (M − M_ref)^b`
//! from an effective-damping table (forced oscillation, CFD) by weighted least squares on the
//! same linear map `C_eff = Σ c_ab w_a A^a (M − M_ref)^b`.
//!
//! ## Dynamic-stability indicator
//!
//! In a constant-density range, with arc length `s` (m) as the independent variable, a
//! non-rolling symmetric body's complex angle of attack obeys (McCoy 1999, eq. 9.50 ff., written
//! here per metre and with the project's `q̂ = qD/2V`)
//!
//! `α'' + H α' − M_α α = 0`, `H = (ρS/2m) [C_Lα − C_D − (m D²/2I_y) C_mqs]`, `M_α = (ρSD/2I_y) C_mα`.
//!
//! Each factor: `C_Lα` enters because lift turns the velocity vector (`α = θ − γ`,
//! `m V γ̇ = q∞ S C_Lα α`), which damps α; `C_D` because the time derivatives become distance
//! derivatives on a decelerating body (`d/dt = V d/ds`, `V' = −(ρ S C_D/2m) V`), which leaves a
//! `−C_D` in the α' term; `(m D²/2I_y) C_mqs` is the pitch-damping moment `q∞ S D C_mqs qD/(2V)`
//! divided by `I_y` and by `V²` (the 2 is that of `qD/2V`). The amplitude of either arm then
//! grows per metre as `λ = −H/2`:
//!
//! `ξ(A, M) = C_D − C_Lα + (m D²/2I_y) C_mqs,eff(A, M)`,  `λ = ρ S ξ / (4m)`,  ξ > 0 ⇒ growth,
//!
//! with the cycle-averaged damping of the energy method in place of `C_mqs`. `C_D` and `C_Lα` are
//! the values at α_t → 0 of the fitted body-axis force (conventions.md §3: drag
//! `C_D = C_A cos α_t + C_N sin α_t`, lift `C_L = C_N cos α_t − C_A sin α_t`), i.e.
//! `C_D = C_A0(M)` and `C_Lα = C_Nα(M) − C_A0(M)`: the linear theory is an expansion about zero
//! incidence, and the amplitude dependence of the force terms is of higher order than that of the
//! damping, which changes sign. Hence `ξ = 2 C_A0 − C_Nα + (m D²/2I_y) C_mqs,eff`, linear in the
//! terms (delta-method σ). Per cycle the amplitude grows by the factor `exp(λ L)`, with `L` the
//! pitch wavelength `2π/√(−M_α)` at the linear static slope `C_mα = ∂C_m/∂α_t|₀` (only when
//! `C_mα < 0`). Spin (gyroscopic splitting of the two arms), gravity and the variation of the
//! frequency with Mach are neglected: the form holds for slowly rolling, statically stable bodies
//! such as capsules.
//!
//! ## Limit cycles
//!
//! At each Mach number, every amplitude `A*` in (0, 90°) with `ξ(A*, M) = 0`: the amplitude
//! equation `dA/ds = λ(A, M) A` has a fixed point there, stable when `∂ξ/∂A < 0`. By the implicit
//! function theorem `∂A*/∂c_j = −(∂ξ/∂c_j)/(∂ξ/∂A)`, so `σ(A*) = σ_ξ(A*) / |∂ξ/∂A|`.
//!
//! ## Predicted envelope
//!
//! `dA/ds = λ(A, M(s)) A` integrated (classical RK4 per sample interval, Mach interpolated
//! linearly) along the fitted trajectory from the first fitted peak of α_t.

pub mod answer;
pub mod compare;
pub mod result;
pub mod source;
pub mod trim;

use super::coefficients::{monomial, Estimate, FittedCoefficients, TableWeights};
use super::FlightSample;
use crate::fit::config::TermKey;
use crate::physics::Coefficient;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

pub use answer::{Answer, LimitCycleAnswer, QuestionSettings};
pub use result::{analyse, AnalysisSettings, LimitCycleRow, StabilityResult, StabilityRow};

/// Smallest amplitude of the limit-cycle search, rad (0.01°: below any range's resolution).
pub const SCAN_MIN_RAD: f64 = 0.01 * std::f64::consts::PI / 180.0;
/// Largest amplitude of the limit-cycle search, rad (90°, the interval).
pub const SCAN_MAX_RAD: f64 = std::f64::consts::FRAC_PI_2;
/// Scan points of the limit-cycle search (0.05° apart: roots closer than that are one double root
/// for any purpose of a range analysis).
pub const SCAN_POINTS: usize = 1800;
/// Bisection stops when the bracket is this narrow, rad (1e-13 rad: double-precision resolution
/// of an angle near 1 rad).
pub const ROOT_TOL_RAD: f64 = 1e-13;

pub use crate::physics::effective::{
    planar_table_weights, planar_weight, QUADRATURE_POINTS as PLANAR_QUADRATURE_POINTS,
};

/// Amplitude step of `∂W/∂A` of a table's planar weights, rad (0.01°: the central difference's
/// O(h²) error ~1e-8 of the curvature scale of a table with knots degrees apart).
pub const TABLE_DA_STEP_RAD: f64 = 0.01 * std::f64::consts::PI / 180.0;

/// The knot weights one evaluation of ξ (or ∂ξ/∂A) needs: the tables of `C_A` (at 0°), `C_N`
/// (slope at 0°) and `C_mqs` (planar effective weights, or their derivative in A).
struct KnotWeights {
    ca: TableWeights,
    cn: TableWeights,
    cmqs: TableWeights,
}

/// The body properties the stability analysis needs (the JSON `body`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StabilityBody {
    /// Mass m, kg.
    pub mass_kg: f64,
    /// Reference diameter D, m.
    pub diameter_m: f64,
    /// Transverse moment of inertia I_y about the CG, kg m².
    pub iyy_kg_m2: f64,
}

impl StabilityBody {
    /// Reference area `S = πD²/4`, m².
    pub fn area_m2(&self) -> f64 {
        std::f64::consts::PI * self.diameter_m * self.diameter_m / 4.0
    }

    /// The inertia factor `m D² / (2 I_y)` of the damping term in ξ.
    pub fn inertia_factor(&self) -> f64 {
        self.mass_kg * self.diameter_m * self.diameter_m / (2.0 * self.iyy_kg_m2)
    }
}

/// A limit cycle at one Mach number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitCycle {
    /// Mach number.
    pub mach: f64,
    /// Amplitude `A*`, rad.
    pub amplitude_rad: f64,
    /// Its implicit-function 1σ, rad (`None` without a σ of ξ).
    pub sigma_rad: Option<f64>,
    /// `∂ξ/∂A < 0`: amplitudes nearby return to it.
    pub stable: bool,
}

/// The fitted model seen by the stability analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityModel {
    /// The fitted terms with their covariance.
    pub coefficients: FittedCoefficients,
    /// The body.
    pub body: StabilityBody,
    /// Air density of the range, kg/m³.
    pub density_kg_m3: f64,
    /// The angle the analysis is about ([`trim`]): `None` for the closed forms about α_t = 0 (a
    /// model of α_t powers and tables), `Some(0)` for a model with harmonic terms about 0°,
    /// `Some(α)` for the trim of `C_m` nearest α, followed in Mach.
    pub about_rad: Option<f64>,
}

/// Which quantity a weight vector is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    /// ξ itself.
    Xi,
    /// ∂ξ/∂A.
    DxiDa,
}

impl StabilityModel {
    /// The growth factor `ρ S / (4m)` of λ = factor · ξ, 1/m.
    pub fn growth_factor_per_m(&self) -> f64 {
        self.density_kg_m3 * self.body.area_m2() / (4.0 * self.body.mass_kg)
    }

    /// Planar effective damping `C_mqs,eff(A, M)` with its 1σ.
    pub fn cmqs_planar(&self, amplitude_rad: f64, mach: f64) -> Estimate {
        if self.is_about_trim() {
            return self.cmqs_planar_about(amplitude_rad, mach);
        }
        let dm = mach - self.coefficients.mach_ref;
        let tw = self.coefficients.table_weights(Coefficient::Cmqs, |g| {
            planar_table_weights(g, amplitude_rad, mach)
        });
        self.coefficients.functional(|k| {
            if k.coefficient != Coefficient::Cmqs {
                return None;
            }
            match k.knot {
                None => Some(
                    planar_weight(k.alpha_power)
                        * monomial(amplitude_rad, k.alpha_power)
                        * monomial(dm, k.mach_power),
                ),
                Some(_) => FittedCoefficients::knot_weight(&tw, k),
            }
        })
    }

    /// The knot weights of ξ (`q = Xi`) or ∂ξ/∂A at (A, M); none without tables.
    fn knot_weights(&self, a: f64, mach: f64, q: Quantity) -> KnotWeights {
        let fc = &self.coefficients;
        if fc.tables.is_empty() {
            return KnotWeights {
                ca: None,
                cn: None,
                cmqs: None,
            };
        }
        let at0 = |p: u32| {
            fc.alpha_part_weights(
                match p {
                    0 => Coefficient::CA,
                    _ => Coefficient::CN,
                },
                p,
                mach,
            )
        };
        let cmqs = fc.table_weights(Coefficient::Cmqs, |g| match q {
            Quantity::Xi => planar_table_weights(g, a, mach),
            Quantity::DxiDa => {
                let h = TABLE_DA_STEP_RAD.min(a);
                let hi = planar_table_weights(g, a + h, mach);
                let lo = planar_table_weights(g, a - h, mach);
                hi.iter()
                    .zip(lo)
                    .map(|(u, l)| (u - l) / (2.0 * h))
                    .collect()
            }
        });
        match q {
            Quantity::Xi => KnotWeights {
                ca: at0(0),
                cn: at0(1),
                cmqs,
            },
            Quantity::DxiDa => KnotWeights {
                ca: None,
                cn: None,
                cmqs,
            },
        }
    }

    /// Circular-motion (coning) damping `C_mqs(A, M)` with its 1σ.
    pub fn cmqs_circular(&self, amplitude_rad: f64, mach: f64) -> Estimate {
        if self.is_about_trim() {
            return self.cmqs_local_about(amplitude_rad, mach);
        }
        self.coefficients
            .evaluate(Coefficient::Cmqs, amplitude_rad, mach)
    }

    /// Drag at zero incidence `C_D = C_A0(M)` with its 1σ.
    pub fn drag(&self, mach: f64) -> Estimate {
        if self.is_about_trim() {
            return self.drag_about(mach);
        }
        self.coefficients.evaluate(Coefficient::CA, 0.0, mach)
    }

    /// Lift slope at zero incidence `C_Lα = C_Nα(M) − C_A0(M)`, 1/rad, with its 1σ.
    pub fn lift_slope(&self, mach: f64) -> Estimate {
        if self.is_about_trim() {
            return self.lift_slope_about(mach);
        }
        let dm = mach - self.coefficients.mach_ref;
        let (ca, cn) = (
            self.coefficients
                .alpha_part_weights(Coefficient::CA, 0, mach),
            self.coefficients
                .alpha_part_weights(Coefficient::CN, 1, mach),
        );
        self.coefficients.functional(|k| {
            if k.knot.is_some() {
                let w = |tw: &TableWeights| FittedCoefficients::knot_weight(tw, k);
                return match k.coefficient {
                    Coefficient::CN => w(&cn),
                    Coefficient::CA => w(&ca).map(|v| -v),
                    _ => None,
                };
            }
            match (k.coefficient, k.alpha_power) {
                (Coefficient::CN, 1) => Some(monomial(dm, k.mach_power)),
                (Coefficient::CA, 0) => Some(-monomial(dm, k.mach_power)),
                _ => None,
            }
        })
    }

    /// Static slope `C_mα = ∂C_m/∂α_t` at α_t → 0, 1/rad.
    pub fn static_slope(&self, mach: f64) -> f64 {
        if self.is_about_trim() {
            return self.static_slope_about(mach);
        }
        self.coefficients
            .alpha_part(Coefficient::Cm, 1, mach)
            .map_or(0.0, |e| e.value)
    }

    fn xi_weight(
        &self,
        k: &TermKey,
        a: f64,
        dm: f64,
        q: Quantity,
        kw: &KnotWeights,
    ) -> Option<f64> {
        if k.knot.is_some() {
            let w = |tw: &TableWeights| FittedCoefficients::knot_weight(tw, k);
            return match (q, k.coefficient) {
                (Quantity::Xi, Coefficient::CA) => w(&kw.ca).map(|v| 2.0 * v),
                (Quantity::Xi, Coefficient::CN) => w(&kw.cn).map(|v| -v),
                (Quantity::DxiDa, Coefficient::CA | Coefficient::CN) => Some(0.0),
                (_, Coefficient::Cmqs) => w(&kw.cmqs).map(|v| self.body.inertia_factor() * v),
                _ => None,
            };
        }
        let mp = monomial(dm, k.mach_power);
        match (q, k.coefficient, k.alpha_power) {
            (Quantity::Xi, Coefficient::CA, 0) => Some(2.0 * mp),
            (Quantity::Xi, Coefficient::CN, 1) => Some(-mp),
            (Quantity::DxiDa, Coefficient::CA, 0) | (Quantity::DxiDa, Coefficient::CN, 1) => {
                Some(0.0)
            }
            (Quantity::Xi, Coefficient::Cmqs, p) => {
                Some(self.body.inertia_factor() * planar_weight(p) * monomial(a, p) * mp)
            }
            (Quantity::DxiDa, Coefficient::Cmqs, 0) => Some(0.0),
            (Quantity::DxiDa, Coefficient::Cmqs, p) => Some(
                self.body.inertia_factor()
                    * planar_weight(p)
                    * f64::from(p)
                    * monomial(a, p - 1)
                    * mp,
            ),
            _ => None,
        }
    }

    /// The dynamic-stability indicator `ξ(A, M) = C_D − C_Lα + (m D²/2I_y) C_mqs,eff(A, M)` with
    /// its 1σ (module page).
    pub fn xi(&self, amplitude_rad: f64, mach: f64) -> Estimate {
        if self.is_about_trim() {
            return match self.xi_about(amplitude_rad, mach) {
                Some((value, w)) => Estimate {
                    value,
                    sigma: self.coefficients.sigma_of(&w),
                },
                None => Estimate {
                    value: f64::NAN,
                    sigma: None,
                },
            };
        }
        let dm = mach - self.coefficients.mach_ref;
        let kw = self.knot_weights(amplitude_rad, mach, Quantity::Xi);
        self.coefficients
            .functional(|k| self.xi_weight(k, amplitude_rad, dm, Quantity::Xi, &kw))
    }

    /// The weights `w_j(A, M)` of ξ on the terms, in term order (0 for a term ξ does not
    /// involve): `ξ = Σ_j w_j c_j`, the linear map the sampled answer ([`answer`]) draws through.
    /// About a trim ([`trim`]) they are ξ's total sensitivity `∂ξ/∂c_j` (the trim moving with
    /// the terms), and ξ itself is [`StabilityModel::xi_value`].
    pub fn xi_weights(&self, amplitude_rad: f64, mach: f64) -> Vec<f64> {
        if self.is_about_trim() {
            return self
                .xi_about(amplitude_rad, mach)
                .map_or_else(|| vec![0.0; self.coefficients.terms.len()], |(_, w)| w);
        }
        let dm = mach - self.coefficients.mach_ref;
        let kw = self.knot_weights(amplitude_rad, mach, Quantity::Xi);
        self.coefficients
            .weights(|k| self.xi_weight(k, amplitude_rad, dm, Quantity::Xi, &kw))
            .into_iter()
            .map(|w| w.unwrap_or(0.0))
            .collect()
    }

    /// The value of [`StabilityModel::xi`] alone (same bits, no σ): for scans.
    pub fn xi_value(&self, amplitude_rad: f64, mach: f64) -> f64 {
        if self.is_about_trim() {
            return self.xi_about_value(amplitude_rad, mach);
        }
        let dm = mach - self.coefficients.mach_ref;
        let kw = self.knot_weights(amplitude_rad, mach, Quantity::Xi);
        self.coefficients
            .functional_value(|k| self.xi_weight(k, amplitude_rad, dm, Quantity::Xi, &kw))
    }

    /// `∂ξ/∂A` at `(A, M)`, 1/rad.
    pub fn dxi_da(&self, amplitude_rad: f64, mach: f64) -> f64 {
        if self.is_about_trim() {
            return self.dxi_da_about(amplitude_rad, mach);
        }
        let dm = mach - self.coefficients.mach_ref;
        let kw = self.knot_weights(amplitude_rad, mach, Quantity::DxiDa);
        self.coefficients
            .functional_value(|k| self.xi_weight(k, amplitude_rad, dm, Quantity::DxiDa, &kw))
    }

    /// Amplitude growth per metre `λ = ρ S ξ / (4m)` with its 1σ, 1/m.
    pub fn growth_per_m(&self, amplitude_rad: f64, mach: f64) -> Estimate {
        let f = self.growth_factor_per_m();
        let x = self.xi(amplitude_rad, mach);
        Estimate {
            value: f * x.value,
            sigma: x.sigma.map(|s| f * s),
        }
    }

    /// The pitch wavelength `2π/√(−M_α)`, `M_α = ρSD C_mα/(2I_y)`, m; `None` unless `C_mα < 0`.
    pub fn wavelength_m(&self, mach: f64) -> Option<f64> {
        let cma = self.static_slope(mach);
        let m_alpha = self.density_kg_m3 * self.body.area_m2() * self.body.diameter_m * cma
            / (2.0 * self.body.iyy_kg_m2);
        (m_alpha < 0.0).then(|| 2.0 * std::f64::consts::PI / (-m_alpha).sqrt())
    }

    /// Logarithmic amplitude growth per cycle `λ L` (`None` without a wavelength).
    pub fn growth_per_cycle(&self, amplitude_rad: f64, mach: f64) -> Option<f64> {
        self.wavelength_m(mach)
            .map(|l| self.growth_per_m(amplitude_rad, mach).value * l)
    }

    /// Every limit cycle `ξ(A*, M) = 0` with `A*` in `[SCAN_MIN_RAD, SCAN_MAX_RAD]`, in amplitude
    /// order; empty when there is none in range.
    pub fn limit_cycles(&self, mach: f64) -> Vec<LimitCycle> {
        let f = |a: f64| self.xi_value(a, mach);
        let grid: Vec<f64> = (0..SCAN_POINTS)
            .map(|i| {
                SCAN_MIN_RAD + (SCAN_MAX_RAD - SCAN_MIN_RAD) * i as f64 / (SCAN_POINTS - 1) as f64
            })
            .collect();
        let mut out = vec![];
        let mut prev = (grid[0], f(grid[0]));
        for &a in &grid[1..] {
            let v = f(a);
            let root = if prev.1 == 0.0 {
                Some(prev.0)
            } else if prev.1 * v < 0.0 {
                let (mut lo, mut hi, mut flo) = (prev.0, a, prev.1);
                while hi - lo > ROOT_TOL_RAD {
                    let mid = 0.5 * (lo + hi);
                    let fm = f(mid);
                    if fm == 0.0 {
                        lo = mid;
                        hi = mid;
                        break;
                    }
                    if (fm < 0.0) == (flo < 0.0) {
                        lo = mid;
                        flo = fm;
                    } else {
                        hi = mid;
                    }
                }
                Some(0.5 * (lo + hi))
            } else {
                None
            };
            if let Some(r) = root {
                let slope = self.dxi_da(r, mach);
                let sx = self.xi(r, mach).sigma;
                out.push(LimitCycle {
                    mach,
                    amplitude_rad: r,
                    sigma_rad: sx.filter(|_| slope != 0.0).map(|s| s / slope.abs()),
                    stable: slope < 0.0,
                });
            }
            prev = (a, v);
        }
        out
    }

    /// The predicted amplitude along a path: `dA/ds = λ(A, M(s)) A` from `a0_rad` at `path[0]`,
    /// RK4 on each interval with `M` linear in `s`. `path` is `(s_m, mach)` with `s` increasing;
    /// the result has one amplitude per path point, rad.
    pub fn predicted_envelope(&self, path: &[(f64, f64)], a0_rad: f64) -> Vec<f64> {
        let mut out = Vec::with_capacity(path.len());
        if path.is_empty() {
            return out;
        }
        let mut a = a0_rad;
        out.push(a);
        // The value of `growth_per_m` (same bits) without its σ.
        let g = self.growth_factor_per_m();
        let rate = |a: f64, m: f64| g * self.xi_value(a.abs(), m) * a;
        for w in path.windows(2) {
            let ((s0, m0), (s1, m1)) = (w[0], w[1]);
            let h = s1 - s0;
            let mm = 0.5 * (m0 + m1);
            let k1 = rate(a, m0);
            let k2 = rate(a + 0.5 * h * k1, mm);
            let k3 = rate(a + 0.5 * h * k2, mm);
            let k4 = rate(a + h * k3, m1);
            a += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            out.push(a);
        }
        out
    }

    /// [`StabilityModel::predicted_envelope`] along a sampled flight from the sample nearest
    /// `start_t_s`: returns `(x_m, mach, amplitude_rad)` per sample from there on (`s` is the
    /// integrated path length of the samples' positions).
    pub fn predicted_envelope_along(
        &self,
        samples: &[FlightSample],
        start_t_s: f64,
        a0_rad: f64,
    ) -> Vec<(f64, f64, f64)> {
        let i0 = samples
            .iter()
            .position(|s| s.t_s >= start_t_s)
            .unwrap_or(samples.len());
        let tail = &samples[i0..];
        let mut path = Vec::with_capacity(tail.len());
        let mut s = 0.0;
        for (i, p) in tail.iter().enumerate() {
            if i > 0 {
                let q = tail[i - 1].position_m;
                let d = (0..3)
                    .map(|k| (p.position_m[k] - q[k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                s += d;
            }
            path.push((s, p.mach));
        }
        let amp = self.predicted_envelope(&path, a0_rad);
        tail.iter()
            .zip(amp)
            .map(|(p, a)| (p.position_m[0], p.mach, a))
            .collect()
    }
}

/// One point of an effective-damping table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectivePoint {
    /// Mach number.
    pub mach: f64,
    /// Oscillation amplitude, rad.
    pub amplitude_rad: f64,
    /// Effective (cycle-averaged) damping `C_mqs,eff`.
    pub cmqs_eff: f64,
    /// Its 1σ, if known.
    pub sigma: Option<f64>,
}

/// A local damping polynomial recovered from an effective-damping table.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalFit {
    /// Reference Mach of the `(M − M_ref)` powers.
    pub mach_ref: f64,
    /// The terms `(α power, Mach power, value)` of `C_mqs`.
    pub terms: Vec<(u32, u32, f64)>,
    /// Covariance of the term values: `(AᵀWA)⁻¹`, with `W = 1/σ²` (weight 1 for points without
    /// σ, then scaled by the residual variance when there are more points than terms).
    pub covariance: DMatrix<f64>,
    /// RMS of the table residuals, effective-damping units.
    pub rms: f64,
}

/// Why an inverse could not be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InverseError {
    /// Fewer points than terms, or the points do not determine the terms.
    #[error("the effective-damping table ({points} points) does not determine the {terms} terms: need points at enough distinct amplitudes (and Mach numbers)")]
    Underdetermined {
        /// Table points.
        points: usize,
        /// Terms asked for.
        terms: usize,
    },
}

/// Relative singular value below which the inverse's design matrix counts as rank-deficient
/// (1e-12: well above rounding of a well-posed table, far below any real conditioning).
pub const INVERSE_RANK_TOL: f64 = 1e-12;

/// The inverse of the effective damping: the local `C_mqs = Σ c_ab α_t^a (M − M_ref)^b` with the
/// exponents `powers` whose planar effective damping `Σ c_ab w_a A^a (M − M_ref)^b` best fits the
/// table (weighted least squares, SVD; exact when the points equal the terms in number).
pub fn local_from_effective(
    points: &[EffectivePoint],
    powers: &[(u32, u32)],
    mach_ref: f64,
) -> Result<LocalFit, InverseError> {
    let design = |i: usize, j: usize| {
        let (e, (ka, kb)) = (&points[i], powers[j]);
        planar_weight(ka) * monomial(e.amplitude_rad, ka) * monomial(e.mach - mach_ref, kb)
    };
    let (x, covariance, rms) = effective_least_squares(points, powers.len(), design)?;
    Ok(LocalFit {
        mach_ref,
        terms: powers
            .iter()
            .enumerate()
            .map(|(j, &(ka, kb))| (ka, kb, x[j]))
            .collect(),
        covariance,
        rms,
    })
}

/// A C_mqs table recovered from an effective-damping table.
#[derive(Debug, Clone, PartialEq)]
pub struct TableInverse {
    /// The grid.
    pub grid: crate::physics::table::TableGrid,
    /// Knot values, α-fastest.
    pub values: Vec<f64>,
    /// Their covariance, as [`LocalFit::covariance`].
    pub covariance: DMatrix<f64>,
    /// RMS of the table residuals, effective-damping units.
    pub rms: f64,
}

/// The inverse of the effective damping for a table: the knot values `c_k` of a `C_mqs` table on
/// `grid` whose planar effective damping `Σ_k W_k(A, M) c_k` ([`planar_table_weights`], exact
/// because the table is linear in its knots) best fits the points (weighted least squares, as
/// [`local_from_effective`]). A knot no point's cycle reaches (all amplitudes below its
/// neighbour) leaves the design rank-deficient: [`InverseError::Underdetermined`].
pub fn table_from_effective(
    points: &[EffectivePoint],
    grid: &crate::physics::table::TableGrid,
) -> Result<TableInverse, InverseError> {
    let rows: Vec<Vec<f64>> = points
        .iter()
        .map(|e| planar_table_weights(grid, e.amplitude_rad, e.mach))
        .collect();
    let (values, covariance, rms) =
        effective_least_squares(points, grid.n_knots(), |i, j| rows[i][j])?;
    Ok(TableInverse {
        grid: grid.clone(),
        values,
        covariance,
        rms,
    })
}

/// Weighted least squares of effective-damping points on `p` unknowns with design
/// `design(point index, unknown index)` (SVD, rank-checked at [`INVERSE_RANK_TOL`]): the unknowns, their covariance
/// `(AᵀWA)⁻¹` (scaled by the residual variance when some point has no σ and there are more points
/// than unknowns) and the RMS residual.
fn effective_least_squares(
    points: &[EffectivePoint],
    p: usize,
    design: impl Fn(usize, usize) -> f64,
) -> Result<(Vec<f64>, DMatrix<f64>, f64), InverseError> {
    let n = points.len();
    let under = InverseError::Underdetermined {
        points: n,
        terms: p,
    };
    if n < p || p == 0 {
        return Err(under);
    }
    let weight = |e: &EffectivePoint| e.sigma.filter(|s| *s > 0.0).map_or(1.0, |s| 1.0 / s);
    let a = DMatrix::from_fn(n, p, |i, j| weight(&points[i]) * design(i, j));
    let b = DVector::from_fn(n, |i, _| weight(&points[i]) * points[i].cmqs_eff);
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if svd.singular_values.min() <= INVERSE_RANK_TOL * smax {
        return Err(under);
    }
    let x = svd
        .solve(&b, INVERSE_RANK_TOL * smax)
        .map_err(|_| under.clone())?;
    let ata_inv = (a.transpose() * &a)
        .try_inverse()
        .ok_or_else(|| under.clone())?;
    let resid: Vec<f64> = points
        .iter()
        .enumerate()
        .map(|(i, e)| e.cmqs_eff - (0..p).map(|j| x[j] * design(i, j)).sum::<f64>())
        .collect();
    let rms = (resid.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt();
    let all_sigma = points.iter().all(|e| e.sigma.is_some_and(|s| s > 0.0));
    let covariance = if !all_sigma && n > p {
        let s2 = resid.iter().map(|r| r * r).sum::<f64>() / (n - p) as f64;
        ata_inv * s2
    } else {
        ata_inv
    };
    Ok((x.iter().copied().collect(), covariance, rms))
}

#[cfg(test)]
mod table_tests {
    use super::*;
    use crate::physics::table::{Interpolation, TableGrid};

    /// The planar weights of a table against a direct (Simpson, 20 000 panels) cycle average of
    /// the interpolant itself, for a linear and a cubic table and amplitudes inside and beyond the
    /// knots.
    #[test]
    fn planar_table_weights_are_the_cycle_average_of_the_interpolant() {
        let values = [
            0.72, 0.68, 0.53, 0.28, -0.08, -0.25, -0.22, -0.08, -0.07, -0.07,
        ];
        let alpha = vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 25.0];
        for interp in [Interpolation::Linear, Interpolation::Cubic] {
            let g = TableGrid::new(Coefficient::Cmqs, alpha.clone(), vec![], interp).unwrap();
            let f = |a_deg: f64| -> f64 {
                g.weights(a_deg, 2.5)
                    .iter()
                    .zip(&values)
                    .map(|(w, c)| w * c)
                    .sum()
            };
            for amp_deg in [3.0, 9.5, 17.0, 30.0] {
                let a = f64::to_radians(amp_deg);
                let w = planar_table_weights(&g, a, 2.5);
                let by_weights: f64 = w.iter().zip(&values).map(|(w, c)| w * c).sum();
                let n = 20_000;
                let (mut num, mut den) = (0.0, 0.0);
                for i in 0..=n {
                    let phi = i as f64 / n as f64 * std::f64::consts::FRAC_PI_2;
                    let s = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    let c2 = phi.cos().powi(2);
                    num += s * f((a * phi.sin()).to_degrees()) * c2;
                    den += s * c2;
                }
                let direct = num / den;
                // The midpoint rule's O(h²) at the kinks (PLANAR_QUADRATURE_POINTS).
                assert!(
                    (by_weights - direct).abs() < 2e-4,
                    "{interp:?} A = {amp_deg}°: {by_weights} vs {direct}"
                );
            }
        }
    }
}

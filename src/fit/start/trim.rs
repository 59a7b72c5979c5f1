//! The start about a trim: for a body whose measured attitude is far from nose-first (mean α_t
//! beyond [`TRIM_START_MIN_DEG`]: a fragment, a capsule flying backward), the small-angle
//! (epicyclic) start about α_t = 0 does not describe the motion; the start works about the
//! measured trim instead.
//!
//! 1. **Oscillation about the trim.** The measured total angle of attack at each station,
//!    `α_t = acos(n·v̂)` (n the body axis from pitch and yaw, v̂ the track's direction from the
//!    trajectory polynomials), is fitted in distance by a damped oscillation about a constant,
//!    `α_t(s) = α_eq + e^{λs}(A cos ωs + B sin ωs)`: a scan over ω (the epicyclic start's grid) and
//!    λ with the three linear unknowns solved by least squares (variable projection, Golub & Pereyra
//!    1973), each local minimum refined by a shrinking pattern search; every distinct minimum is a
//!    candidate (clustered stations alias frequencies), the 6-DoF fit decides.
//! 2. **Initial attitude and rates.** The azimuth φ of the body axis about the track (from the
//!    plane of the track and the downward vertical) is fitted with the same oscillation plus a
//!    quadratic drift (a body that cones turns its plane of incidence),
//!    `φ(s) = c + d s + e s² + e^{λs}(A cos ωs + B sin ωs)`; the body axis at the first station is
//!    `n = cos α v̂ + sin α u` (`u` the direction of azimuth φ normal to v̂), its rate
//!    `dn/ds = α'(−sin α v̂ + cos α u) + φ' sin α u⊥`, and the body rates those of `ω_⊥ = n × ṅ`.
//!    (A fit of the axis' three components with a drift instead missed the rates of coning shots:
//!    3 of 300 twin seeds in a wrong basin.)
//! 3. **Coefficients** from linear theory about the trim (seed notes §2; derivatives taken at
//!    α_eq): `ω_t² = −q∞SD C_mα(α_eq)/I_yy` ⇒ `C_mα(α_eq) = −2 I_yy ω²/(ρSD)` (ω per metre);
//!    the two-harmonic moment through the trim with that slope (Aslanov & Timbai 1997),
//!    `C_m = a sin α + b sin 2α`, `b = −C_mα/(2 sin²α_eq)`, `a = −2b cos α_eq`; the damping from
//!    `2λ = −H`, `H = ρS/(2m)(−2C_D) − ρSD² C_mqs/(4I_yy)` (the epicyclic start's relation with
//!    the lift slope about the trim unknown, 0); the axial and normal force at the trim from the
//!    aerodynamic force the trajectory's acceleration implies, `F = m(a − g)`, resolved on the
//!    body axis and the cross-flow direction at mid-range: `C_A = −F·n/(q∞S)`,
//!    `C_N = −F·e_c/(q∞S)`, the normal force carried over the circle as `C_N sin α/sin α_eq`.
//!    These functions of α_t are projected onto the configuration's free terms of each coefficient
//!    by least squares over the measured α_t range widened by [`PROJECTION_MARGIN_DEG`] (a table's
//!    knot takes the function's value at the knot; a Mach term starts at 0).

use super::{polyder, polyval, Trajectory};
use crate::fit::config::{FitConfig, TermKey};
use crate::input::{Channel, Observation};
use crate::physics::{Coefficient, FlightContext};
use nalgebra::{DMatrix, DVector};

/// The start works about the measured trim when the stations' mean α_t exceeds this, deg: the
/// small-angle theory of the epicyclic start is accurate to sin α ≈ α within 2 % up to 20°, and
/// a body oscillating about α_t = 0 with an amplitude beyond that is rare in a range; a mean that
/// large is a trim away from nose-first.
pub const TRIM_START_MIN_DEG: f64 = 20.0;

/// The free terms are fitted to the start's functions over the measured α_t range widened by
/// this on each side, deg: the fitted motion leaves the measured range by a few degrees.
pub const PROJECTION_MARGIN_DEG: f64 = 10.0;

/// Points of the projection over the widened range (≥ 4 per harmonic of the highest K = 9 over
/// the widest range).
const PROJECTION_POINTS: usize = 91;

/// Steps of the pattern search that refines a scan minimum (ω and λ halve their steps on each
/// failed round; 40 rounds shrink them by 2⁻⁴⁰ at most).
const REFINE_ROUNDS: usize = 40;

/// The measured motion about a trim and the aerodynamics it implies at the trim.
#[derive(Debug, Clone, PartialEq)]
pub struct TrimStart {
    /// Trim angle α_eq (the constant of the oscillation), rad.
    pub alpha_eq_rad: f64,
    /// Measured α_t range at the stations, rad.
    pub alpha_range_rad: [f64; 2],
    /// Frequency of the oscillation, rad/m.
    pub frequency_rad_m: f64,
    /// Its damping exponent, 1/m.
    pub damping_per_m: f64,
    /// `C_A` at the trim.
    pub ca: f64,
    /// `C_N` at the trim.
    pub cn: f64,
    /// `C_mα` at the trim, per rad.
    pub cm_alpha: f64,
    /// `C_mqs` at the trim.
    pub cmqs: f64,
}

impl TrimStart {
    /// The start's function of α_t for a coefficient (module page, step 3).
    pub fn value(&self, c: Coefficient, alpha_rad: f64) -> f64 {
        let ae = self.alpha_eq_rad;
        match c {
            Coefficient::CA => self.ca,
            Coefficient::CN => self.cn * alpha_rad.sin() / ae.sin(),
            Coefficient::Cm => {
                let b = -self.cm_alpha / (2.0 * ae.sin().powi(2));
                let a = -2.0 * b * ae.cos();
                a * alpha_rad.sin() + b * (2.0 * alpha_rad).sin()
            }
            Coefficient::Cmqs => self.cmqs,
            _ => 0.0,
        }
    }

    /// The start values of a configuration's free terms: per coefficient, its power and harmonic
    /// terms of Mach power 0 fitted to [`TrimStart::value`] over the widened measured range, its
    /// table knots at the function's value there, every Mach term 0.
    pub fn term_starts(&self, config: &FitConfig) -> Vec<(TermKey, f64)> {
        let lo = (self.alpha_range_rad[0].to_degrees() - PROJECTION_MARGIN_DEG).max(0.0);
        let hi = (self.alpha_range_rad[1].to_degrees() + PROJECTION_MARGIN_DEG).min(180.0);
        let alphas: Vec<f64> = (0..PROJECTION_POINTS)
            .map(|i| (lo + (hi - lo) * i as f64 / (PROJECTION_POINTS - 1) as f64).to_radians())
            .collect();
        let mut out: Vec<(TermKey, f64)> = vec![];
        for c in Coefficient::ALL {
            let keys: Vec<&TermKey> = config
                .free
                .iter()
                .filter(|k| k.coefficient == c && k.knot.is_none() && k.mach_power == 0)
                .collect();
            if !keys.is_empty() {
                let a = DMatrix::from_fn(alphas.len(), keys.len(), |i, j| {
                    keys[j].alpha_factor(alphas[i])
                });
                let b =
                    DVector::from_iterator(alphas.len(), alphas.iter().map(|&x| self.value(c, x)));
                let x = crate::numeric::lstsq(a, &b, 1e-12);
                for (j, k) in keys.iter().enumerate() {
                    let v = x.as_ref().map_or(0.0, |x| x[j]);
                    out.push((**k, if v.is_finite() { v } else { 0.0 }));
                }
            }
        }
        for k in &config.free {
            if let Some(n) = k.knot {
                let v = config
                    .knot_start(k)
                    .unwrap_or_else(|| self.value(k.coefficient, n.alpha_deg().to_radians()));
                out.push((*k, v));
            }
        }
        out
    }
}

/// The stations' distance, and the body axis in polar form about the track: α_t and the azimuth
/// φ of the axis about the track's direction (from the plane through the track and the
/// downward vertical, unwrapped from station to station).
pub(super) struct TrimAngles {
    /// Distance from the first station, m.
    s: Vec<f64>,
    /// The track's direction and the two directions normal to it that φ is measured in
    /// (`e1` toward the downward vertical, `e2 = v̂ × e1`).
    frame: Vec<[[f64; 3]; 3]>,
    /// Total angle of attack against the track, rad.
    alpha: Vec<f64>,
    /// Azimuth of the body axis about the track, rad (unwrapped).
    phi: Vec<f64>,
}

impl TrimAngles {
    pub(super) fn new(obs: &[Observation], traj: &Trajectory) -> Self {
        let (mut s, mut frame, mut alpha, mut phi) = (vec![], vec![], vec![], vec![]);
        for o in obs {
            let (Some(th), Some(ps)) = (o.get(Channel::Pitch), o.get(Channel::Yaw)) else {
                continue;
            };
            let t = o.t_s - traj.t0;
            let v = unit([
                polyval(&traj.dx, t),
                polyval(&traj.dy, t),
                polyval(&traj.dz, t),
            ]);
            let axis = [th.cos() * ps.cos(), th.cos() * ps.sin(), -th.sin()];
            let e1 = unit([-v[2] * v[0], -v[2] * v[1], 1.0 - v[2] * v[2]]);
            let e2 = cross(&v, &e1);
            let f = dot(&axis, &e2).atan2(dot(&axis, &e1));
            let f = match phi.last() {
                Some(prev) => prev + crate::physics::frames::wrap_pi(f - prev),
                None => f,
            };
            s.push(polyval(&traj.px, t) - traj.px[0]);
            frame.push([v, e1, e2]);
            alpha.push(dot(&axis, &v).clamp(-1.0, 1.0).acos());
            phi.push(f);
        }
        TrimAngles {
            s,
            frame,
            alpha,
            phi,
        }
    }

    /// The stations' mean α_t, rad (`None` without angles).
    pub(super) fn mean_alpha(&self) -> Option<f64> {
        (!self.alpha.is_empty()).then(|| self.alpha.iter().sum::<f64>() / self.alpha.len() as f64)
    }
}

/// Least squares of `y` on the columns `basis(s)`: the coefficients and the residual sum of squares.
fn lsq(s: &[f64], y: &[f64], basis: &dyn Fn(f64) -> Vec<f64>) -> Option<(DVector<f64>, f64)> {
    let rows: Vec<Vec<f64>> = s.iter().map(|&x| basis(x)).collect();
    let m = rows.first()?.len();
    if s.len() < m {
        return None;
    }
    let a = DMatrix::from_fn(s.len(), m, |i, j| rows[i][j]);
    let b = DVector::from_column_slice(y);
    let x = crate::numeric::lstsq(a.clone(), &b, 1e-12)?;
    let r = &a * &x - b;
    let ss = r.norm_squared();
    ss.is_finite().then_some((x, ss))
}

/// `[1, e^{λs} cos ωs, e^{λs} sin ωs]`.
fn oscillation(w: f64, l: f64) -> impl Fn(f64) -> Vec<f64> {
    move |s| {
        let e = (l * s).exp();
        vec![1.0, e * (w * s).cos(), e * (w * s).sin()]
    }
}

/// The residual of the α_t oscillation at (ω, λ).
fn alpha_ss(a: &TrimAngles, w: f64, l: f64) -> f64 {
    lsq(&a.s, &a.alpha, &oscillation(w, l)).map_or(f64::INFINITY, |r| r.1)
}

/// Refine a scan minimum by a pattern search over (ω, λ).
fn refine(a: &TrimAngles, mut w: f64, mut l: f64, dw: f64, dl: f64) -> (f64, f64, f64) {
    let (mut sw, mut sl) = (0.5 * dw, 0.5 * dl);
    let mut best = alpha_ss(a, w, l);
    for _ in 0..REFINE_ROUNDS {
        let mut moved = false;
        for (ddw, ddl) in [(sw, 0.0), (-sw, 0.0), (0.0, sl), (0.0, -sl)] {
            let v = alpha_ss(a, w + ddw, l + ddl);
            if v < best && w + ddw > 0.0 {
                best = v;
                w += ddw;
                l += ddl;
                moved = true;
            }
        }
        if !moved {
            sw *= 0.5;
            sl *= 0.5;
        }
    }
    (w, l, best)
}

/// The distinct minima `(ω, λ, residual)` of the α_t oscillation over the frequency grid, best
/// first, at most `n`.
pub(super) fn oscillation_minima(
    a: &TrimAngles,
    grid: &super::Grid,
    n: usize,
) -> Vec<(f64, f64, f64)> {
    let per_w: Vec<(f64, f64, f64)> = (0..grid.n_w)
        .map(|i| {
            let w = grid.frequency(i);
            grid.lambdas
                .iter()
                .map(|&l| (w, l, alpha_ss(a, w, l)))
                .fold(
                    (w, 0.0, f64::INFINITY),
                    |b, c| if c.2 < b.2 { c } else { b },
                )
        })
        .collect();
    let mut minima: Vec<(f64, f64, f64)> = (0..per_w.len())
        .filter(|&i| {
            let v = per_w[i].2;
            v.is_finite()
                && (i == 0 || per_w[i - 1].2 >= v)
                && (i + 1 == per_w.len() || per_w[i + 1].2 > v)
        })
        .map(|i| {
            let dl = grid
                .lambdas
                .get(1)
                .zip(grid.lambdas.first())
                .map_or(1e-3, |(a, b)| a - b);
            refine(a, per_w[i].0, per_w[i].1, grid.dw, dl.abs())
        })
        .collect();
    minima.sort_by(|x, y| x.2.total_cmp(&y.2));
    let mut out: Vec<(f64, f64, f64)> = vec![];
    for m in minima {
        if out.len() >= n {
            break;
        }
        if out.iter().all(|o| (o.0 - m.0).abs() >= 0.5 * grid.dw) {
            out.push(m);
        }
    }
    out
}

/// The body axes of the Z-Y-X attitude (roll φ, pitch θ, yaw ψ) in the range frame.
fn body_axes(phi: f64, theta: f64, psi: f64) -> [[f64; 3]; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    [
        [ct * cp, ct * sp, -st],
        [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
        [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct],
    ]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(&a, &a).sqrt().max(1e-300);
    [a[0] / n, a[1] / n, a[2] / n]
}

/// `C_A` and `C_N` at mid-range from the aerodynamic force the CG's acceleration implies,
/// `F = m(a − g)`, on the body axis `n_mid` and the cross-flow direction (module page, step 3).
fn forces_at_trim(traj: &Trajectory, ctx: &FlightContext, n_mid: &[f64; 3]) -> (f64, f64) {
    let (rho, s_ref, m) = (ctx.density_kg_m3, ctx.area_m2, ctx.mass_kg);
    let n_mid = *n_mid;
    // The aerodynamic force at mid-range from the acceleration of the CG.
    let t_mid = 0.5 * traj.t_span;
    let acc = [
        polyval(&polyder(&traj.dx), t_mid),
        polyval(&polyder(&traj.dy), t_mid),
        polyval(&polyder(&traj.dz), t_mid),
    ];
    let v_mid = [
        polyval(&traj.dx, t_mid),
        polyval(&traj.dy, t_mid),
        polyval(&traj.dz, t_mid),
    ];
    let speed_mid = dot(&v_mid, &v_mid).sqrt().max(1e-6);
    let q_s = 0.5 * rho * speed_mid * speed_mid * s_ref;
    let force = [m * acc[0], m * acc[1], m * (acc[2] - ctx.gravity_m_s2)];
    let ca = -dot(&force, &n_mid) / q_s;
    let cross_flow = {
        let p = dot(&v_mid, &n_mid);
        unit([
            v_mid[0] - p * n_mid[0],
            v_mid[1] - p * n_mid[1],
            v_mid[2] - p * n_mid[2],
        ])
    };
    let cn = -dot(&force, &cross_flow) / q_s;
    (ca, cn)
}

/// The start point of one oscillation `(ω, λ)`: state at the first station and the trim's
/// aerodynamics (module page, steps 2–3).
pub(super) fn trim_candidate(
    a: &TrimAngles,
    traj: &Trajectory,
    ctx: &FlightContext,
    roll: (f64, f64),
    (w, l, ss): (f64, f64, f64),
    config: &FitConfig,
) -> Option<super::StartPoint> {
    let (alpha_fit, _) = lsq(&a.s, &a.alpha, &oscillation(w, l))?;
    let drift = |s: f64| {
        let mut b = oscillation(w, l)(s);
        b.extend([s, s * s]);
        b
    };
    let (phi_fit, _) = lsq(&a.s, &a.phi, &drift)?;
    // Basis [1, e cos, e sin, s, s²]: the value and derivative at s = 0.
    let d0 = [0.0, l, w, 1.0, 0.0];
    let (al0, dal0) = (
        alpha_fit[0] + alpha_fit[1],
        alpha_fit[1] * l + alpha_fit[2] * w,
    );
    let (ph0, dph0) = (
        phi_fit[0] + phi_fit[1],
        (0..5).map(|k| phi_fit[k] * d0[k]).sum::<f64>(),
    );
    let axis = |frame: &[[f64; 3]; 3], al: f64, ph: f64| {
        let [v, e1, e2] = frame;
        let (sa, ca) = al.sin_cos();
        let (sp, cp) = ph.sin_cos();
        std::array::from_fn::<f64, 3, _>(|j| ca * v[j] + sa * (cp * e1[j] + sp * e2[j]))
    };
    let f0 = a.frame.first()?;
    let n0 = axis(f0, al0, ph0);
    // dn/ds = α'(−sin α v̂ + cos α u) + φ' sin α u⊥ (u = cos φ e1 + sin φ e2), per metre → per s.
    let speed0 = traj.speed0;
    let ndot: [f64; 3] = {
        let [v, e1, e2] = f0;
        let (sa, ca) = al0.sin_cos();
        let (sp, cp) = ph0.sin_cos();
        std::array::from_fn(|j| {
            let u = cp * e1[j] + sp * e2[j];
            let u_perp = -sp * e1[j] + cp * e2[j];
            speed0 * (dal0 * (-sa * v[j] + ca * u) + dph0 * sa * u_perp)
        })
    };
    let mid = a.s.len() / 2;
    let n_mid = axis(&a.frame[mid], a.alpha[mid], a.phi[mid]);
    let omega_perp = cross(&n0, &ndot);
    let pitch0 = (-n0[2]).clamp(-1.0, 1.0).asin();
    let yaw0 = n0[1].atan2(n0[0]);
    let (roll0, roll_rate) = roll;
    let axes = body_axes(roll0, pitch0, yaw0);
    let q_body = dot(&omega_perp, &axes[1]);
    let r_body = dot(&omega_perp, &axes[2]);

    let (rho, s_ref, d_ref, m) = (ctx.density_kg_m3, ctx.area_m2, ctx.diameter_m, ctx.mass_kg);
    let iyy = ctx.inertia[1][1];
    let alpha_eq = alpha_fit[0].clamp(1e-3, std::f64::consts::PI - 1e-3);
    let cm_alpha = -2.0 * iyy * w * w / (rho * s_ref * d_ref);
    let cd = traj.ca0;
    let cmqs = 4.0 * iyy / (rho * s_ref * d_ref * d_ref)
        * (rho * s_ref / (2.0 * m) * (-2.0 * cd) + 2.0 * l);
    let (ca, cn) = forces_at_trim(traj, ctx, &n_mid);
    let lo = a.alpha.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = a.alpha.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let trim = TrimStart {
        alpha_eq_rad: alpha_eq,
        alpha_range_rad: [lo, hi],
        frequency_rad_m: w,
        damping_per_m: l,
        ca: finite(ca),
        cn: finite(cn),
        cm_alpha: finite(cm_alpha),
        cmqs: finite(cmqs),
    };
    let wavelength_m = 2.0 * std::f64::consts::PI / w.max(1e-12);
    let [x0, y0, z0] = traj.position0();
    let v0 = traj.v0;
    let terms = trim.term_starts(config);
    Some(super::StartPoint {
        label: format!(
            "about the trim: α_eq {:.1}°, wavelength {wavelength_m:.2} m",
            alpha_eq.to_degrees()
        ),
        wavelength_m,
        state: [
            x0, y0, z0, v0[0], v0[1], v0[2], roll0, pitch0, yaw0, roll_rate, q_body, r_body,
        ],
        ca0: traj.ca0,
        cna: 0.0,
        cma: 0.0,
        cmqs0: 0.0,
        cnpa: 0.0,
        clp: None,
        gyroscopic: false,
        epicyclic_ss: ss,
        trim: Some(trim),
        terms,
        spin: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_harmonic_start_moment_trims_where_measured_with_the_measured_slope() {
        let t = TrimStart {
            alpha_eq_rad: 2.0,
            alpha_range_rad: [1.8, 2.2],
            frequency_rad_m: 0.1,
            damping_per_m: 0.0,
            ca: 0.0,
            cn: 0.0,
            cm_alpha: -0.4,
            cmqs: 0.0,
        };
        let f = |x: f64| t.value(Coefficient::Cm, x);
        assert!(f(2.0).abs() < 1e-14);
        let h = 1e-6;
        let slope = (f(2.0 + h) - f(2.0 - h)) / (2.0 * h);
        assert!((slope + 0.4).abs() < 1e-8, "{slope}");
    }
}

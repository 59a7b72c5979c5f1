//! Automatic start: initial state and linear aerodynamic terms from the data alone.
//!
//! 1. **Trajectory**: least-squares polynomials `X(t)` (cubic), `Y(t)`, `Z(t)` (quadratic) give the
//!    position and velocity at the first station and the deceleration, hence `C_A0 = −2 m Ẍ/(ρ S V²)`.
//! 2. **Angular motion**: the nose direction relative to the velocity, `ξ = (ψ − χ) + i(θ − γ)`
//!    (γ climb and χ heading of the velocity from the polynomials), is turned into linear theory's
//!    cross-flow angle `ξ_b = −conj(ξ)` (see [`crate::physics::linear_theory`] for the mapping of
//!    McCoy's signs to ours) and fitted in distance `s` by the tricyclic solution
//!    (Murphy, *Free Flight Motion of Symmetric Missiles*, BRL Report 1216, 1963, ch. 4; McCoy,
//!    *Modern Exterior Ballistics*, 1999, ch. 10):
//!    `ξ_b(s) = K_F e^{(λ_F+iφ'_F)s} + K_S e^{(λ_S+iφ'_S)s} + K₃` (K₃: trim / yaw of repose).
//!    The arms are parametrised as `φ'_{F,S} = P/2 ± ω` with the gyroscopic term
//!    `P = I_xx p/(I_yy V) = φ'_F + φ'_S` fixed by the known spin (configured `p_rad_s`, or the
//!    measured roll, see [`unwrap_roll`]) or refined when `settings.fit_roll` frees it. A scan over
//!    ω and the dampings with the K's solved linearly (variable projection, Golub & Pereyra 1973)
//!    finds every local minimum: on clustered stations several frequencies alias, so each distinct
//!    minimum becomes a start candidate for the 6-DoF fit, which decides (the staged fit ranks them).
//! 3. **Single arm or tricyclic** is chosen by the gyroscopic parameter, not by guessing: when
//!    `|P|·L` ≥ [`GYROSCOPIC_PHASE_MIN_RAD`] (L the range length) the arms are split by the spin and
//!    damp at their own rates (`λ_F`, `λ_S` scanned separately); below it they form the planar
//!    pitch oscillation `±ω` of a non-spinning body with one damping.
//! 4. **Coefficients** from the modal parameters (per metre of flight, same references), linear
//!    theory: `φ'_F φ'_S = M = ρSD C_mα/(2I_yy)` ⇒ `C_mα = 2 I_yy φ'_F φ'_S/(ρSD)` (a statically
//!    unstable shell has `M > 0` and `S_g = P²/4M > 1`; a non-spinning stable body `φ' = ±ω`, `M < 0`);
//!    `λ_F + λ_S = −H` with `H = ρS/(2m)(C_Nα − 2C_A) − ρSD² C_mqs/(4 I_yy)` (the qD/2V convention)
//!    ⇒ `C_mqs = 4I_yy/(ρSD²) [ρS/(2m)(C_Nα − 2C_A) + λ_F + λ_S]`. Tricyclic starts also take
//!    `C_Nα` from the swerve of the CG (`swerve_lift`) and the Magnus slope from
//!    `λ_F − λ_S = P(2T − H)/(φ'_F − φ'_S)`, `T = ρS/(2m)(C_Nα − C_A) + ρSD² C_npα/(4 I_xx)`
//!    ([`coefficients_from_arms`]), and `C_lp` from the measured spin decay.

use crate::fit::config::{twist_spin_rad_s, FitConfig, StateParam, TermKey};
use crate::fit::result::{SpinSource, SpinStart};
use crate::input::{Channel, Shot};
use crate::physics::frames::wrap_pi;
use crate::physics::linear_theory::{coefficients_from_arms, Arm, LinearFlight};
use crate::physics::FlightContext;
use nalgebra::{Complex, DMatrix, DVector, Matrix3, Vector3};

type C64 = Complex<f64>;

/// A start for the 6-DoF fit.
#[derive(Debug, Clone, PartialEq)]
pub struct StartPoint {
    /// Description, e.g. `λ = 24.8 m`.
    pub label: String,
    /// Pitch wavelength assumed, m (∞ when no oscillation was fitted).
    pub wavelength_m: f64,
    /// Initial state `[x, y, z, vx, vy, vz, φ, θ, ψ, p, q, r]` (SI) at the first station time.
    pub state: [f64; 12],
    /// `C_A0`, `C_Nα`, `C_mα`, `C_mqs0` estimates.
    pub ca0: f64,
    /// Normal-force slope estimate.
    pub cna: f64,
    /// Pitching-moment slope estimate.
    pub cma: f64,
    /// Pitch-damping sum estimate.
    pub cmqs0: f64,
    /// Magnus-moment slope `C_npα` estimate (0 unless the start is gyroscopic).
    pub cnpa: f64,
    /// Roll-damping `C_lp` estimate from the measured spin decay (gyroscopic starts with roll
    /// measured only).
    pub clp: Option<f64>,
    /// Whether the start is tricyclic (fast and slow arms split by the spin, see
    /// [`GYROSCOPIC_PHASE_MIN_RAD`]) rather than the single-arm planar oscillation.
    pub gyroscopic: bool,
    /// Residual of the epicyclic fit, rad² (sum of squares); of the oscillation about the trim
    /// for a start about a trim.
    pub epicyclic_ss: f64,
    /// The measured motion about a trim, for a body far from nose-first ([`trim`]).
    pub trim: Option<TrimStart>,
    /// Start values of the configuration's free terms that this start sets itself (a start about
    /// a trim sets every one; the small-angle start only the linear ones, through its fields).
    pub terms: Vec<(TermKey, f64)>,
    /// A spin the shot does not measure nor the configuration give, estimated by the start (from
    /// the yaw motion or the twist); the fit frees it.
    pub spin: Option<SpinStart>,
}

impl StartPoint {
    /// The start value this start sets for a term, if it sets one.
    pub fn term_start(&self, k: &TermKey) -> Option<f64> {
        self.terms.iter().find(|(t, _)| t == k).map(|(_, v)| *v)
    }
}

/// The start is tricyclic when the gyroscopic term advances the mean phase of the two arms by at
/// least this much over the range, `|P|·L ≥ π/2` with `P = I_xx p/(I_yy V)` (per metre): below a
/// quarter turn the spin-split arms cannot be told from a planar (single-arm) oscillation over
/// the stations (the same resolution as the lowest frequency of the scan).
pub const GYROSCOPIC_PHASE_MIN_RAD: f64 = std::f64::consts::FRAC_PI_2;

/// Start candidates of each alias of an estimated spin beyond the best one (its best pitch
/// frequencies at that spin).
const ALIAS_CANDIDATES: usize = 2;

/// Why no start could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StartError {
    /// A channel the start needs has too few values.
    #[error("channel '{channel}' has {have} measured values; at least {need} are needed")]
    TooFew {
        /// Column name.
        channel: &'static str,
        /// Values present.
        have: usize,
        /// Values needed.
        need: usize,
    },
    /// The stations span no distance or time.
    #[error("the stations span no time")]
    NoSpan,
}

/// Least-squares polynomial fitting lives in [`crate::numeric`]; re-exported for callers here.
pub use crate::numeric::{polyfit, polyval};

mod roll;
pub mod spin;
pub mod trim;
use roll::choose_roll;
pub use roll::{unwrap_roll, RollFit, MAX_SPIN_RATIO};
pub use trim::{TrimStart, TRIM_START_MIN_DEG};

fn polyder(c: &[f64]) -> Vec<f64> {
    c.iter()
        .enumerate()
        .skip(1)
        .map(|(i, &v)| v * i as f64)
        .collect()
}

/// Linear solve of the epicyclic amplitudes for fixed modal parameters; returns (K, sum of squares).
fn epicyclic_linear(
    s: &[f64],
    xi: &[C64],
    l1: f64,
    w1: f64,
    l2: f64,
    w2: f64,
) -> Option<([C64; 3], f64)> {
    let e1 = C64::new(l1, w1);
    let e2 = C64::new(l2, w2);
    let rows: Vec<[C64; 2]> = s
        .iter()
        .map(|&si| [(e1 * si).exp(), (e2 * si).exp()])
        .collect();
    epicyclic_solve(&rows, xi)
}

/// [`epicyclic_linear`] from the mode values `rows[i] = [e^{ε₁ sᵢ}, e^{ε₂ sᵢ}]` at each station.
fn epicyclic_solve(rows: &[[C64; 2]], xi: &[C64]) -> Option<([C64; 3], f64)> {
    let mut ata = Matrix3::<C64>::zeros();
    let mut atb = Vector3::<C64>::zeros();
    for (r2, &x) in rows.iter().zip(xi) {
        let row = [r2[0], r2[1], C64::new(1.0, 0.0)];
        for a in 0..3 {
            for b in 0..3 {
                ata[(a, b)] += row[a].conj() * row[b];
            }
            atb[a] += row[a].conj() * x;
        }
    }
    // Tikhonov floor keeps the 3×3 system solvable when two columns coincide (ω → 0).
    let tr = (ata[(0, 0)].re + ata[(1, 1)].re + ata[(2, 2)].re) * 1e-10;
    for a in 0..3 {
        ata[(a, a)] += C64::new(tr, 0.0);
    }
    let k = ata.lu().solve(&atb)?;
    let mut ss = 0.0;
    for (r2, &x) in rows.iter().zip(xi) {
        let m = k[0] * r2[0] + k[1] * r2[1] + k[2];
        ss += (x - m).norm_sqr();
    }
    ss.is_finite().then_some(([k[0], k[1], k[2]], ss))
}

/// The epicyclic residual over a grid of frequencies `ω` and dampings `λ` at a fixed gyroscopic
/// term `P`, with the exponentials factored per station: `e^{(λ + i(±ω + P/2)) s} = e^{λs} ·
/// e^{±iωs} · e^{iPs/2}`, so a grid point costs one sin/cos per station instead of four complex
/// exponentials (the scan is most of the start's time on a long, finely sampled range).
struct EpicyclicScan<'a> {
    xi: &'a [C64],
    s: &'a [f64],
    /// `e^{λ_k s_i}`, per damping then station.
    decay: Vec<Vec<f64>>,
    /// `e^{iPs_i/2}` per station.
    gyro: Vec<C64>,
}

impl<'a> EpicyclicScan<'a> {
    fn new(s: &'a [f64], xi: &'a [C64], lambdas: &[f64], p_gyro: f64) -> Self {
        EpicyclicScan {
            xi,
            s,
            decay: lambdas
                .iter()
                .map(|l| s.iter().map(|si| (l * si).exp()).collect())
                .collect(),
            gyro: s
                .iter()
                .map(|si| C64::from_polar(1.0, 0.5 * p_gyro * si))
                .collect(),
        }
    }

    /// Residuals at frequency `w` for each pair of damping indices in `pairs`.
    fn at(&self, w: f64, pairs: &[(usize, usize)]) -> Vec<Option<f64>> {
        let turn: Vec<(C64, C64)> = self
            .s
            .iter()
            .zip(&self.gyro)
            .map(|(si, g)| {
                let e = C64::from_polar(1.0, w * si);
                (e * g, e.conj() * g)
            })
            .collect();
        let mut rows = vec![[C64::new(0.0, 0.0); 2]; self.s.len()];
        pairs
            .iter()
            .map(|&(a, b)| {
                for (i, r) in rows.iter_mut().enumerate() {
                    *r = [turn[i].0 * self.decay[a][i], turn[i].1 * self.decay[b][i]];
                }
                epicyclic_solve(&rows, self.xi).map(|(_, ss)| ss)
            })
            .collect()
    }
}

/// Modal frequencies from `(ω, P)`: `ω₁ = ω + P/2`, `ω₂ = −ω + P/2` (symmetric about the
/// gyroscopic term `P = I_xx p/(I_yy V)`, per metre).
fn modes(u: &[f64; 4]) -> [f64; 4] {
    [u[0], u[2] + 0.5 * u[3], u[1], -u[2] + 0.5 * u[3]]
}

/// The variable-projection residual of two arms `u = (λ₁, λ₂, ω, P)` (the modes of [`modes`],
/// amplitudes solved linearly), as real components.
fn vp_residual(s: &[f64], xi: &[C64], u: &[f64; 4]) -> Option<Vec<f64>> {
    let m = modes(u);
    let (k, _) = epicyclic_linear(s, xi, m[0], m[1], m[2], m[3])?;
    let e1 = C64::new(m[0], m[1]);
    let e2 = C64::new(m[2], m[3]);
    let mut r = Vec::with_capacity(2 * s.len());
    for (&si, &x) in s.iter().zip(xi) {
        let d = x - (k[0] * (e1 * si).exp() + k[1] * (e2 * si).exp() + k[2]);
        r.push(d.re);
        r.push(d.im);
    }
    Some(r)
}

/// Refine `u = (λ₁, λ₂, ω, P)` by Levenberg–Marquardt on the variable-projection residual with
/// forward differences; `P` is held unless `free_p` (spin fitted). Returns `(λ₁, ω₁, λ₂, ω₂)`.
/// Holding the modes symmetric about the known spin keeps the refinement from sliding onto an
/// alias of the sampling (a mode pair that only uniform stations cannot tell apart).
fn refine_modes(s: &[f64], xi: &[C64], mut th: [f64; 4], free_p: bool) -> [f64; 4] {
    let resid = |u: &[f64; 4]| vp_residual(s, xi, u);
    let np = if free_p { 4 } else { 3 };
    let Some(mut r) = resid(&th) else {
        return modes(&th);
    };
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let span = s.last().copied().unwrap_or(1.0).max(1e-6);
    for _ in 0..40 {
        let h = 1e-6 / span;
        let mut j = DMatrix::zeros(r.len(), np);
        for k in 0..np {
            let mut t2 = th;
            t2[k] += h;
            let Some(r2) = resid(&t2) else {
                return modes(&th);
            };
            for i in 0..r.len() {
                j[(i, k)] = (r2[i] - r[i]) / h;
            }
        }
        let jtj = j.tr_mul(&j);
        let jtr = j.tr_mul(&DVector::from_column_slice(&r));
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj.clone();
            for k in 0..np {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-30);
            }
            let Some(d) = a.lu().solve(&(-&jtr)) else {
                break;
            };
            let mut t2 = th;
            for k in 0..np {
                t2[k] += d[k];
            }
            if let Some(r2) = resid(&t2) {
                let c2: f64 = r2.iter().map(|v| v * v).sum();
                if c2 < cost {
                    let rel = (cost - c2) / cost.max(1e-300);
                    th = t2;
                    r = r2;
                    cost = c2;
                    lambda = (lambda / 3.0).max(1e-12);
                    improved = true;
                    if rel < 1e-12 {
                        return modes(&th);
                    }
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    modes(&th)
}

/// Values each channel needs for the automatic start: X three (a cubic's worth of speed and
/// deceleration), Y and Z two (a line each), pitch and yaw three (an epicycle's frequency needs
/// more than a line).
pub const START_NEEDS: [(Channel, usize); 5] = [
    (Channel::X, 3),
    (Channel::Y, 2),
    (Channel::Z, 2),
    (Channel::Pitch, 3),
    (Channel::Yaw, 3),
];

/// Whether a shot measures what the automatic start needs ([`START_NEEDS`]) over a time span
/// of X; the one check of it, for the start itself and for `rangefit check`.
pub fn check_channels(shot: &Shot) -> Result<(), StartError> {
    for (c, need) in START_NEEDS {
        let have = shot.count(c);
        if have < need {
            return Err(StartError::TooFew {
                channel: c.column(),
                have,
                need,
            });
        }
    }
    let tx: Vec<f64> = shot
        .observations
        .iter()
        .filter(|o| o.get(Channel::X).is_some())
        .map(|o| o.t_s)
        .collect();
    let span = tx.last().copied().unwrap_or(0.0) - tx.first().copied().unwrap_or(0.0);
    if span.is_nan() || span <= 0.0 {
        return Err(StartError::NoSpan);
    }
    Ok(())
}

/// Build start candidates for a shot (best epicyclic fit first): the trajectory polynomials
/// ([`Trajectory::fit`]), the angles relative to the velocity in distance ([`Angles::new`]), the
/// frequency grid ([`Grid::new`]), the roll ([`Roll::new`]), the scan's local minima
/// ([`scan_minima`]), each refined into a candidate ([`candidate`]); a trajectory-only start when
/// no oscillation is found.
pub fn start_points(
    shot: &Shot,
    ctx: &FlightContext,
    config: &FitConfig,
) -> Result<Vec<StartPoint>, StartError> {
    check_channels(shot)?;
    let obs = &shot.observations;
    let traj = Trajectory::fit(obs, ctx)?;
    let angles = Angles::new(obs, &traj);
    let grid = Grid::new(&angles);
    let about_trim = trim::TrimAngles::new(obs, &traj);
    let trimmed = about_trim
        .mean_alpha()
        .is_some_and(|a| a.to_degrees() > TRIM_START_MIN_DEG);
    // The tricyclic arms (and the spin they imply) describe small angles about the velocity, not
    // an oscillation about a trim far from it.
    let roll = Roll::new(obs, &traj, &angles, &grid, ctx, config, !trimmed);
    if trimmed {
        let n_cand = config.settings.start_candidates.max(1);
        let out: Vec<StartPoint> = trim::oscillation_minima(&about_trim, &grid, n_cand)
            .into_iter()
            .filter_map(|m| {
                trim::trim_candidate(&about_trim, &traj, ctx, (roll.roll0, roll.rate), m, config)
            })
            .collect();
        if !out.is_empty() {
            return Ok(out);
        }
    }
    let n_cand = config.settings.start_candidates.max(1);
    let scale = ctx.inertia[1][1] * traj.speed0 / ctx.inertia[0][0];
    let mut rolls = vec![];
    for a in &roll.aliases {
        rolls.push(roll.alias(a, scale));
    }
    rolls.insert(0, roll);
    // Each spin the arms allow gets its candidates (an alias of the best spin its best
    // ALIAS_CANDIDATES: the spin, not the frequency, is what it stands for).
    let per_roll: Vec<Vec<StartPoint>> = rolls
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let n = if i == 0 {
                n_cand
            } else {
                n_cand.min(ALIAS_CANDIDATES)
            };
            small_angle_candidates(obs, &traj, &angles, &grid, r, ctx, n)
        })
        .collect();
    let mut out = vec![];
    for i in 0..n_cand {
        out.extend(per_roll.iter().filter_map(|c| c.get(i).cloned()));
    }
    if out.is_empty() {
        out.push(no_oscillation_start(&traj, &angles, &rolls[0]));
    }
    Ok(out)
}

/// The small-angle candidates at one roll: the scan's local minima ([`scan_minima`]), refined
/// ([`refine_modes`]), aliases past the Nyquist limit and repeats dropped, each made a start
/// ([`candidate`]); at most `n_cand`.
fn small_angle_candidates(
    obs: &[crate::input::Observation],
    traj: &Trajectory,
    angles: &Angles,
    grid: &Grid,
    roll: &Roll,
    ctx: &FlightContext,
    n_cand: usize,
) -> Vec<StartPoint> {
    let minima = scan_minima(angles, grid, roll);
    let flight = LinearFlight::of(ctx, traj.speed0, roll.rate);
    let mut out = Vec::new();
    for &(w, l, l2, _) in minima.iter() {
        if out.len() >= n_cand {
            break;
        }
        let th = refine_modes(&angles.s, &angles.xi, [l, l2, w, roll.p_gyro], roll.free_p);
        let Some((k, ss)) = epicyclic_linear(&angles.s, &angles.xi, th[0], th[1], th[2], th[3])
        else {
            continue;
        };
        let w_eff = 0.5 * (th[1] - th[3]).abs();
        // A mode pair refined past the Nyquist limit of the closest stations is an alias.
        if w_eff > 1.05 * grid.w_max {
            continue;
        }
        if out.iter().any(|p: &StartPoint| {
            let w2 = 2.0 * std::f64::consts::PI / p.wavelength_m;
            (w2 - w_eff).abs() < 0.5 * grid.dw
        }) {
            continue;
        }
        let modes = Modes { th, k, ss, w_eff };
        out.push(candidate(obs, traj, angles, roll, &flight, &modes));
    }
    out
}

/// The trajectory of the CG from the positions: least-squares polynomials `X(t)` (cubic), `Y(t)`,
/// `Z(t)` (quadratic) from the first station's time, their derivatives, and the drag they imply.
struct Trajectory {
    /// Time of the first station, s.
    t0: f64,
    /// The polynomials of X, Y, Z (m, coefficients from t⁰).
    px: Vec<f64>,
    py: Vec<f64>,
    pz: Vec<f64>,
    /// Their derivatives (m/s).
    dx: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    /// Velocity at the first station, m/s.
    v0: [f64; 3],
    /// Its magnitude (at least 1e-6), m/s.
    speed0: f64,
    /// Axial-force start `C_A0 = −2 m Ẍ/(ρ S V²)` at mid-span (0.1 when not physical).
    ca0: f64,
    /// Time the X measurements span, s.
    t_span: f64,
}

impl Trajectory {
    fn fit(obs: &[crate::input::Observation], ctx: &FlightContext) -> Result<Self, StartError> {
        let t0 = obs.first().map(|o| o.t_s).ok_or(StartError::NoSpan)?;
        let series = |c: Channel| -> (Vec<f64>, Vec<f64>) {
            obs.iter()
                .filter_map(|o| o.get(c).map(|v| (o.t_s - t0, v)))
                .unzip()
        };
        let (tx, xv) = series(Channel::X);
        let (ty, yv) = series(Channel::Y);
        let (tz, zv) = series(Channel::Z);
        // `check_channels` made sure X has a positive span.
        let span = tx.last().copied().unwrap_or(0.0) - tx.first().copied().unwrap_or(0.0);
        let px = polyfit(&tx, &xv, (tx.len() - 1).min(3)).ok_or(StartError::NoSpan)?;
        let py = polyfit(&ty, &yv, (ty.len() - 1).min(2)).ok_or(StartError::NoSpan)?;
        let pz = polyfit(&tz, &zv, (tz.len() - 1).min(2)).ok_or(StartError::NoSpan)?;
        let (dx, dy, dz) = (polyder(&px), polyder(&py), polyder(&pz));
        let ddx = polyder(&dx);
        let vx0 = polyval(&dx, 0.0);
        let v0 = [vx0, polyval(&dy, 0.0), polyval(&dz, 0.0)];
        let speed0 = (v0[0] * v0[0] + v0[1] * v0[1] + v0[2] * v0[2])
            .sqrt()
            .max(1e-6);
        let rho = ctx.density_kg_m3;
        let (s_ref, m) = (ctx.area_m2, ctx.mass_kg);
        // Mean deceleration over the flight (the cubic's second derivative at mid-span).
        let ax_mid = polyval(&ddx, 0.5 * span);
        let v_mid = polyval(&dx, 0.5 * span).max(1e-6);
        let ca0_raw = -2.0 * m * ax_mid / (rho * s_ref * v_mid * v_mid);
        // Drag from noisy positions can come out ≤ 0 over short ranges; a small positive value
        // keeps the start physical and the fit frees it anyway.
        let ca0 = if ca0_raw.is_finite() && ca0_raw > 0.01 {
            ca0_raw
        } else {
            0.1
        };
        Ok(Trajectory {
            t0,
            px,
            py,
            pz,
            dx,
            dy,
            dz,
            v0,
            speed0,
            ca0,
            t_span: span,
        })
    }

    /// The position at the first station (m).
    fn position0(&self) -> [f64; 3] {
        [self.px[0], polyval(&self.py, 0.0), polyval(&self.pz, 0.0)]
    }
}

/// The angular motion against distance: the stations with both angles, their distance from the
/// first, and the cross-flow angle `ξ_b`; the velocity's climb and heading and their rates at the
/// first station.
struct Angles {
    /// Distance flown at each station with both angles, m.
    s: Vec<f64>,
    /// `ξ_b = −conj(ξ) = (−(ψ − χ)) + i(θ − γ)`, rad.
    xi: Vec<C64>,
    /// Climb γ and heading χ of the velocity at the first station, rad.
    gamma0: f64,
    chi0: f64,
    /// Their rates, rad/s.
    gamma_dot: f64,
    chi_dot: f64,
    /// The distance the angles span (at least 1 mm), m.
    length: f64,
}

impl Angles {
    /// Angles relative to the velocity, in distance, as `ξ_b = −conj(ξ)` = (−(ψ − χ)) + i(θ − γ),
    /// the cross-flow angle of linear theory whose arms turn with the spin (see
    /// `physics::linear_theory`).
    fn new(obs: &[crate::input::Observation], traj: &Trajectory) -> Self {
        let Trajectory {
            t0,
            px,
            dx,
            dy,
            dz,
            v0,
            speed0,
            ..
        } = traj;
        let mut s = vec![];
        let mut xi = vec![];
        for o in obs {
            let (Some(th), Some(ps)) = (o.get(Channel::Pitch), o.get(Channel::Yaw)) else {
                continue;
            };
            let t = o.t_s - t0;
            let (vx, vy, vz) = (polyval(dx, t), polyval(dy, t), polyval(dz, t));
            let gamma = (-vz).atan2((vx * vx + vy * vy).sqrt());
            let chi = vy.atan2(vx);
            s.push(polyval(px, t) - px[0]);
            xi.push(C64::new(-wrap_pi(ps - chi), wrap_pi(th - gamma)));
        }
        let gamma0 = (-v0[2]).atan2((v0[0] * v0[0] + v0[1] * v0[1]).sqrt());
        let chi0 = v0[1].atan2(v0[0]);
        let gamma_dot = {
            let az = polyval(&polyder(dz), 0.0);
            -az / speed0
        };
        let chi_dot = polyval(&polyder(dy), 0.0) / speed0;
        let length = s.last().copied().unwrap_or(0.0).max(1e-3);
        Angles {
            s,
            xi,
            gamma0,
            chi0,
            gamma_dot,
            chi_dot,
            length,
        }
    }
}

/// The scan's grid. Frequency: from a quarter cycle over the range to the Nyquist limit of the
/// closest station pair, with ten points per 2π/L (the resolution of the range length). Damping:
/// e^{λL} from 1/8 to 8 (amplitude change over the range).
struct Grid {
    w_min: f64,
    w_max: f64,
    dw: f64,
    n_w: usize,
    lambdas: Vec<f64>,
}

impl Grid {
    fn new(angles: &Angles) -> Self {
        let (s, length) = (&angles.s, angles.length);
        let mut min_gap = f64::INFINITY;
        for w in s.windows(2) {
            let g = w[1] - w[0];
            if g > 1e-6 {
                min_gap = min_gap.min(g);
            }
        }
        if !min_gap.is_finite() {
            min_gap = length;
        }
        let w_min = 0.25 * 2.0 * std::f64::consts::PI / length;
        let w_max = (std::f64::consts::PI / min_gap).max(2.0 * w_min);
        let dw = 2.0 * std::f64::consts::PI / length / 10.0;
        let n_w = (((w_max - w_min) / dw).ceil() as usize).clamp(2, 20_000);
        let lambdas: Vec<f64> = [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0]
            .iter()
            .map(|k: &f64| k / length)
            .collect();
        Grid {
            w_min,
            w_max,
            dw,
            n_w,
            lambdas,
        }
    }

    /// The `i`-th frequency of the grid, rad/m.
    fn frequency(&self, i: usize) -> f64 {
        self.w_min + i as f64 * (self.w_max - self.w_min) / (self.n_w - 1) as f64
    }
}

/// The roll at the first station and what it makes of the angular motion.
struct Roll {
    /// The measured roll's fit (`None`: roll not measured, or fewer than two values).
    fit: Option<RollFit>,
    /// Roll angle, rad.
    roll0: f64,
    /// Roll rate, rad/s.
    rate: f64,
    /// Roll acceleration (spinners, from the quadratic), rad/s².
    accel: f64,
    /// Gyroscopic splitting of the modes per metre, `P = I_xx p/(I_yy V)` (Murphy 1963, ch. 4).
    p_gyro: f64,
    /// Whether the refinement frees `P` (roll not measured, `settings.fit_roll`).
    free_p: bool,
    /// Whether the arms are split by the spin ([`GYROSCOPIC_PHASE_MIN_RAD`]).
    gyroscopic: bool,
    /// A spin neither measured nor given, estimated (the arms, the twist): the fit frees it.
    spin: Option<SpinStart>,
    /// The other spins the arms allow (aliases of clustered stations), for more candidates.
    aliases: Vec<spin::ArmsSpin>,
}

/// The start spin of arms whose gyroscopic term is `a.p_gyro`: `p = P·I_yy V/I_xx` (`scale`).
fn motion_spin(a: &spin::ArmsSpin, scale: f64) -> SpinStart {
    SpinStart {
        source: SpinSource::Motion,
        p_rad_s: a.p_gyro * scale,
        sigma_rad_s: Some(a.sigma * scale.abs()),
        twist_calibres: None,
    }
}

impl Roll {
    /// The same roll with the spin of another alias of the arms.
    fn alias(&self, a: &spin::ArmsSpin, scale: f64) -> Roll {
        let start = motion_spin(a, scale);
        Roll {
            fit: None,
            rate: start.p_rad_s,
            p_gyro: a.p_gyro,
            spin: Some(start),
            aliases: vec![],
            ..*self
        }
    }
}

impl Roll {
    /// Roll: measured → unwrapped with the expected advance between stations; else the configured
    /// or zero value, or (`small_angles`, neither measured nor given) the spin the arms imply.
    fn new(
        obs: &[crate::input::Observation],
        traj: &Trajectory,
        angles: &Angles,
        grid: &Grid,
        ctx: &FlightContext,
        config: &FitConfig,
        small_angles: bool,
    ) -> Self {
        let (speed0, d_ref) = (traj.speed0, ctx.diameter_m);
        let (ixx, iyy) = (ctx.inertia[0][0], ctx.inertia[1][1]);
        let roll_meas: Vec<(f64, f64)> = obs
            .iter()
            .filter_map(|o| o.get(Channel::Roll).map(|v| (o.t_s - traj.t0, v)))
            .collect();
        let twist = config
            .twist_calibres
            .map(|n| twist_spin_rad_s(n, speed0, d_ref));
        let p_hint = config.initial.get(&StateParam::P).copied().or(twist);
        let roll_fit = if roll_meas.len() >= 2 && p_hint.is_none() {
            choose_roll(&roll_meas, speed0, d_ref, ixx / iyy, &|p_gyro: f64| {
                // Best epicyclic residual over the frequency grid with the arms split by p_gyro.
                let scan = EpicyclicScan::new(&angles.s, &angles.xi, &grid.lambdas, p_gyro);
                let pairs: Vec<(usize, usize)> = (0..grid.lambdas.len()).map(|k| (k, k)).collect();
                let mut best = f64::INFINITY;
                for i in 0..grid.n_w {
                    for ss in scan.at(grid.frequency(i), &pairs).into_iter().flatten() {
                        best = best.min(ss);
                    }
                }
                best
            })
        } else {
            unwrap_roll(&roll_meas, p_hint)
        };
        let (roll0, roll_rate) = match &roll_fit {
            Some(r) => (wrap_pi(r.roll0_rad), r.rate_rad_s),
            None => (
                config
                    .initial
                    .get(&StateParam::Roll)
                    .map(|v| v.to_radians())
                    .unwrap_or(0.0),
                p_hint.unwrap_or(0.0),
            ),
        };
        let mut p_gyro = ixx * roll_rate / (iyy * speed0);
        // Neither measured nor given: the spin the yaw motion's arms imply, when they say the
        // body spins (spin::ArmsSpin::is_spin); the roll angle stays at its configured value.
        let unknown = roll_meas.len() < 2 && p_hint.is_none() && small_angles;
        let mut arms: Vec<spin::ArmsSpin> = match unknown {
            true => spin::spin_from_arms(angles, grid),
            false => vec![],
        };
        if !arms.first().is_some_and(|a| a.is_spin(angles.length)) {
            arms.clear();
        }
        arms.retain(|a| a.is_spin(angles.length));
        let (roll_rate, spin) = match (arms.first(), config.twist_calibres) {
            (Some(a), _) => {
                p_gyro = a.p_gyro;
                let start = motion_spin(a, iyy * speed0 / ixx);
                (start.p_rad_s, Some(start))
            }
            (None, Some(n)) if roll_meas.len() < 2 => (
                roll_rate,
                Some(SpinStart {
                    source: SpinSource::Twist,
                    p_rad_s: roll_rate,
                    sigma_rad_s: None,
                    twist_calibres: Some(n),
                }),
            ),
            _ => (roll_rate, None),
        };
        let free_p = roll_meas.len() < 2 && (config.settings.fit_roll || spin.is_some());
        let gyroscopic = p_gyro.abs() * angles.length >= GYROSCOPIC_PHASE_MIN_RAD;
        // A spinner's measured roll decays visibly: take the angle and rate at the first station
        // from the quadratic (the line gives the mean rate over the flight).
        let (roll0, rate, accel) = match roll_fit.as_ref().and_then(|r| r.quadratic) {
            Some(q) if gyroscopic => {
                p_gyro = ixx * q[1] / (iyy * speed0);
                (wrap_pi(q[0]), q[1], q[2])
            }
            _ => (roll0, roll_rate, 0.0),
        };
        Roll {
            fit: roll_fit,
            roll0,
            rate,
            accel,
            p_gyro,
            free_p,
            gyroscopic,
            spin,
            aliases: arms.into_iter().skip(1).collect(),
        }
    }
}

/// The scan over the grid (tricyclic: the fast and slow arms damp at their own rates, Magnus
/// moment) and its local minima `(ω, λ_a, λ_b, residual)`, best first, at least a grid
/// resolution apart.
fn scan_minima(angles: &Angles, grid: &Grid, roll: &Roll) -> Vec<(f64, f64, f64, f64)> {
    let lambdas = &grid.lambdas;
    let gyroscopic = roll.gyroscopic;
    let pairs: Vec<(usize, usize)> = (0..lambdas.len())
        .flat_map(|a| {
            (0..lambdas.len())
                .filter(move |&b| gyroscopic || b == a)
                .map(move |b| (a, b))
        })
        .collect();
    let epicyclic = EpicyclicScan::new(&angles.s, &angles.xi, lambdas, roll.p_gyro);
    let mut scan = Vec::with_capacity(grid.n_w);
    for i in 0..grid.n_w {
        let w = grid.frequency(i);
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for (&(a, b), ss) in pairs.iter().zip(epicyclic.at(w, &pairs)) {
            if let Some(ss) = ss {
                if ss < best.0 {
                    best = (ss, lambdas[a], lambdas[b]);
                }
            }
        }
        scan.push((w, best.1, best.2, best.0));
    }
    let mut minima: Vec<(f64, f64, f64, f64)> = (0..scan.len())
        .filter(|&i| {
            let c = scan[i].3;
            (i == 0 || scan[i - 1].3 >= c)
                && (i + 1 == scan.len() || scan[i + 1].3 >= c)
                && c.is_finite()
        })
        .map(|i| scan[i])
        .collect();
    minima.sort_by(|a, b| a.3.total_cmp(&b.3));
    minima
}

/// A refined mode pair: `th = [λ₁, φ'₁, λ₂, φ'₂]`, the complex amplitudes `k` (two arms and the
/// trim), the residual, and the effective frequency `|φ'₁ − φ'₂|/2`.
struct Modes {
    th: [f64; 4],
    k: [C64; 3],
    ss: f64,
    w_eff: f64,
}

/// The start point of one refined mode pair: the initial state from the modes at the first
/// station, and the linear coefficients from linear theory (tricyclic for a spinner, the planar
/// pair otherwise).
fn candidate(
    obs: &[crate::input::Observation],
    traj: &Trajectory,
    angles: &Angles,
    roll: &Roll,
    flight: &LinearFlight,
    modes: &Modes,
) -> StartPoint {
    let Modes { th, k, ss, w_eff } = *modes;
    let (rho, s_ref, d_ref, m) = (
        flight.density_kg_m3,
        flight.area_m2,
        flight.diameter_m,
        flight.mass_kg,
    );
    let (ixx, iyy) = (flight.ixx_kg_m2, flight.iyy_kg_m2);
    let (speed0, ca0) = (traj.speed0, traj.ca0);
    let (roll0, roll_rate, roll_accel, p_gyro) = (roll.roll0, roll.rate, roll.accel, roll.p_gyro);
    let gyroscopic = roll.gyroscopic;
    let e1 = C64::new(th[0], th[1]);
    let e2 = C64::new(th[2], th[3]);
    // Back from ξ_b to the nose-vs-velocity angle ξ = −conj(ξ_b).
    let xi0 = -(k[0] + k[1] + k[2]).conj();
    let dxi0 = -(k[0] * e1 + k[1] * e2).conj();
    let (alpha0, b0) = (xi0.im, xi0.re);
    let pitch0 = alpha0 + angles.gamma0;
    let yaw0 = b0 + angles.chi0;
    let theta_dot = dxi0.im * speed0 + angles.gamma_dot;
    let psi_dot = dxi0.re * speed0 + angles.chi_dot;
    let (sph, cph) = roll0.sin_cos();
    // Roll measured: p from the Euler-rate relation; else p is the held (or configured) spin.
    let p_body = if roll.fit.is_some() {
        roll_rate - psi_dot * pitch0.sin()
    } else {
        roll_rate
    };
    let q_body = theta_dot * cph + psi_dot * pitch0.cos() * sph;
    let r_body = -theta_dot * sph + psi_dot * pitch0.cos() * cph;
    let wavelength_m = 2.0 * std::f64::consts::PI / w_eff.max(1e-12);
    let (cma, cna, cmqs0, cnpa, label) = if gyroscopic {
        // Tricyclic: fast arm = the larger |turning rate|; C_Nα from the swerve of the CG
        // driven by the fitted angular motion, then McCoy's inverse relations.
        let (fast, slow) = {
            let a = Arm {
                frequency_rad_m: th[1],
                damping_per_m: th[0],
            };
            let b = Arm {
                frequency_rad_m: th[3],
                damping_per_m: th[2],
            };
            if a.frequency_rad_m.abs() >= b.frequency_rad_m.abs() {
                (a, b)
            } else {
                (b, a)
            }
        };
        let lift = swerve_lift(obs, traj.t0, &traj.px, &k, e1, e2);
        let cna = lift
            .map(|a| 2.0 * m * a / (rho * s_ref) + ca0)
            .filter(|v| v.is_finite() && *v > 0.0)
            .unwrap_or(0.0);
        let (cma, cmqs, cnpa) = coefficients_from_arms(fast, slow, cna, ca0, flight);
        let sg = p_gyro * p_gyro / (4.0 * fast.frequency_rad_m * slow.frequency_rad_m);
        let label = format!(
            "tricyclic: fast arm {:.2} m, slow arm {:.2} m (S_g {:.2})",
            2.0 * std::f64::consts::PI / fast.frequency_rad_m.abs().max(1e-12),
            2.0 * std::f64::consts::PI / slow.frequency_rad_m.abs().max(1e-12),
            sg
        );
        (cma, cna, cmqs, cnpa, label)
    } else {
        let cma = 2.0 * iyy * th[1] * th[3] / (rho * s_ref * d_ref);
        let cna = 0.0;
        let cmqs0 = 4.0 * iyy / (rho * s_ref * d_ref * d_ref)
            * (rho * s_ref / (2.0 * m) * (cna - 2.0 * ca0) + th[0] + th[2]);
        (
            cma,
            cna,
            cmqs0,
            0.0,
            format!("pitch wavelength {wavelength_m:.2} m"),
        )
    };
    let clp = if gyroscopic && roll_accel != 0.0 && roll_rate.abs() > 0.0 {
        // ṗ = ρVSD² C_lp p/(4 I_xx) (conventions.md §3 with p̂ = pD/2V).
        let v = 4.0 * ixx * roll_accel / (rho * speed0 * s_ref * d_ref * d_ref * roll_rate);
        v.is_finite().then_some(v.min(0.0))
    } else {
        None
    };
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let [x0, y0, z0] = traj.position0();
    let v0 = traj.v0;
    StartPoint {
        label,
        wavelength_m,
        state: [
            x0, y0, z0, v0[0], v0[1], v0[2], roll0, pitch0, yaw0, p_body, q_body, r_body,
        ],
        ca0,
        cna: finite(cna),
        cma: finite(cma),
        cmqs0: finite(cmqs0),
        cnpa: finite(cnpa),
        clp,
        gyroscopic,
        epicyclic_ss: ss,
        trim: None,
        terms: vec![],
        spin: roll.spin.clone(),
    }
}

/// No oscillation could be fitted: start from the trajectory alone at zero incidence, the angles
/// from the first station.
fn no_oscillation_start(traj: &Trajectory, angles: &Angles, roll: &Roll) -> StartPoint {
    let b0 = angles.xi.first().map(|x| -x.conj()).unwrap_or_default();
    let [x0, y0, z0] = traj.position0();
    let v0 = traj.v0;
    StartPoint {
        label: "no oscillation fitted; angles from the first station".into(),
        wavelength_m: f64::INFINITY,
        state: [
            x0,
            y0,
            z0,
            v0[0],
            v0[1],
            v0[2],
            roll.roll0,
            b0.im + angles.gamma0,
            b0.re + angles.chi0,
            roll.rate,
            0.0,
            0.0,
        ],
        ca0: traj.ca0,
        cna: 0.0,
        cma: 0.0,
        cmqs0: 0.0,
        cnpa: 0.0,
        clp: None,
        gyroscopic: roll.gyroscopic,
        epicyclic_ss: f64::INFINITY,
        trim: None,
        terms: vec![],
        spin: roll.spin.clone(),
    }
}

/// Lift parameter `a = ρS(C_Nα − C_A)/(2m)` (1/m) from the swerve: in distance, the lateral and
/// vertical positions obey `W'' = a·ξ + gravity/drag terms` with `W = Y − iZ` and `ξ` the
/// nose-vs-velocity angle (McCoy 1999, ch. 10, the swerve of the CG, eqs. 10.60ff.). With the
/// fitted modal model `ξ = −conj(Σ K_j e^{z_j s} + K₃)`, `W = c₀ + c₁s + c₂s² + a·F(s)` where
/// `F = −conj(Σ K_j (e^{z_j s} − 1 − z_j s)/z_j²)` (the trim and gravity parts go into `c₂`);
/// the seven real unknowns are solved by linear least squares.
fn swerve_lift(
    obs: &[crate::input::Observation],
    t0: f64,
    px: &[f64],
    k: &[C64; 3],
    e1: C64,
    e2: C64,
) -> Option<f64> {
    let x0 = px[0];
    let mut rows = vec![];
    for o in obs {
        let (Some(x), Some(y), Some(z)) = (o.get(Channel::X), o.get(Channel::Y), o.get(Channel::Z))
        else {
            continue;
        };
        let _ = o.t_s - t0;
        let s = x - x0;
        let f = |kk: C64, e: C64| {
            if e.norm() < 1e-9 {
                kk * s * s * 0.5
            } else {
                kk * ((e * s).exp() - 1.0 - e * s) / (e * e)
            }
        };
        let fs = -(f(k[0], e1) + f(k[1], e2)).conj();
        rows.push((s, y, -z, fs));
    }
    if rows.len() < 6 {
        return None;
    }
    let n = rows.len();
    let mut a = DMatrix::zeros(2 * n, 7);
    let mut b = DVector::zeros(2 * n);
    for (i, &(s, y, mz, fs)) in rows.iter().enumerate() {
        a[(2 * i, 0)] = 1.0;
        a[(2 * i, 2)] = s;
        a[(2 * i, 4)] = s * s;
        a[(2 * i, 6)] = fs.re;
        b[2 * i] = y;
        a[(2 * i + 1, 1)] = 1.0;
        a[(2 * i + 1, 3)] = s;
        a[(2 * i + 1, 5)] = s * s;
        a[(2 * i + 1, 6)] = fs.im;
        b[2 * i + 1] = mz;
    }
    let x = crate::numeric::lstsq(a, &b, 1e-12)?;
    x[6].is_finite().then_some(x[6])
}

//! Roll of a spinning body: unwrapping measured roll with the advance predicted between stations
//! (many turns between stations are normal for a spin-stabilised shell), and choosing the spin
//! among the aliases the roll data allow when no spin is configured.

use crate::numeric::{polyfit, polyval};
use crate::physics::frames::wrap_pi;

/// Largest spin considered when the roll data alone must set it, as `pD/V` (spin-stabilised shells
/// fly at 0.1–0.3; 0.5 leaves margin).
pub const MAX_SPIN_RATIO: f64 = 0.5;
/// Most spin candidates tried on each side of the closest pair's wrapped rate.
const MAX_SPIN_ALIASES: i64 = 60;
/// A spin candidate is kept when its roll residual is within this factor of the best one's (plus
/// a floor of 0.01 rad per station, for noise-free data).
const ROLL_SS_KEEP: f64 = 4.0;
/// Another candidate replaces the closest pair's (wrapped) spin only if it describes the angular
/// motion this much better (epicyclic residual ratio).
const ALIAS_PREFERENCE: f64 = 0.5;

/// Measured roll without a configured spin: the closest pair of stations gives the spin only
/// modulo `2π/Δt`. Every alias `p_k = wrap(Δφ)/Δt + 2πk/Δt` with `|p_k| D/V ≤` [`MAX_SPIN_RATIO`]
/// is unwrapped ([`unwrap_roll`]); those whose roll residual is within [`ROLL_SS_KEEP`] of the best
/// are compared by how well the arms split by their gyroscopic term `P = (I_xx/I_yy) p/V` describe
/// the pitch and yaw (`angle_ss(P)`), which separates aliases that uniform stations leave equal
/// in roll.
pub(super) fn choose_roll(
    meas: &[(f64, f64)],
    speed_m_s: f64,
    diameter_m: f64,
    inertia_ratio: f64,
    angle_ss: &dyn Fn(f64) -> f64,
) -> Option<RollFit> {
    let mut dt_min = (f64::INFINITY, 0.0);
    for w in meas.windows(2) {
        let dt = w[1].0 - w[0].0;
        if dt > 0.0 && dt < dt_min.0 {
            dt_min = (dt, wrap_pi(w[1].1 - w[0].1) / dt);
        }
    }
    if !dt_min.0.is_finite() {
        return unwrap_roll(meas, None);
    }
    let step = 2.0 * std::f64::consts::PI / dt_min.0;
    let p_max = MAX_SPIN_RATIO * speed_m_s / diameter_m.max(1e-9);
    let k_max = ((p_max / step).ceil() as i64).clamp(0, MAX_SPIN_ALIASES);
    let roll_ss = |f: &RollFit| -> f64 {
        let c = f
            .quadratic
            .map(|q| vec![q[0], q[1], 0.5 * q[2]])
            .unwrap_or_else(|| vec![f.roll0_rad, f.rate_rad_s]);
        // Residual of the fit to the unwrapped angles, wrapped (a wrong alias leaves jumps).
        meas.iter()
            .map(|&(t, v)| wrap_pi(v - polyval(&c, t)).powi(2))
            .sum()
    };
    let mut cands = vec![];
    for k in -k_max..=k_max {
        let p = dt_min.1 + k as f64 * step;
        if p.abs() > p_max && k != 0 {
            continue;
        }
        if let Some(f) = unwrap_roll(meas, Some(p)) {
            let ss = roll_ss(&f);
            cands.push((k, f, ss));
        }
    }
    let best_roll = cands.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    let floor = meas.len() as f64 * 1e-4;
    let kept: Vec<(i64, RollFit, f64)> = cands
        .into_iter()
        .filter(|c| c.2 <= ROLL_SS_KEEP * best_roll + floor)
        .map(|(k, f, _)| {
            let rate = f.quadratic.map(|q| q[1]).unwrap_or(f.rate_rad_s);
            (k, f, angle_ss(inertia_ratio * rate / speed_m_s))
        })
        .collect();
    let best = kept
        .iter()
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .map(|c| (c.1, c.2))?;
    match kept.iter().find(|c| c.0 == 0) {
        Some(c0) if best.1 >= ALIAS_PREFERENCE * c0.2 => Some(c0.1),
        _ => Some(best.0),
    }
}

/// Roll angle, rate and acceleration from the measured roll (see [`unwrap_roll`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollFit {
    /// Roll angle at the first station, rad (not wrapped).
    pub roll0_rad: f64,
    /// Roll rate at the first station, rad/s.
    pub rate_rad_s: f64,
    /// The quadratic fit `[φ₀ rad, p₀ rad/s, ṗ rad/s²]` (spin decay), with six or more stations.
    pub quadratic: Option<[f64; 3]>,
}

/// Stations used for the local roll rate that predicts the advance to the next station.
const ROLL_RATE_WINDOW: usize = 6;

/// Unwrap measured roll angles `(t − t₀, φ)` (rad, each in (−π, π]) with fast spin: the advance to
/// the next station is predicted from the current spin estimate (the local slope of the last
/// [`ROLL_RATE_WINDOW`] unwrapped stations, or `p_hint`, e.g. the configured `p_rad_s`, or the
/// closest pair's wrapped difference before that), and the measurement is placed at the turn
/// nearest the prediction, so many turns between stations are normal. Then `φ(t)` is fitted by a
/// line, and by a quadratic (spin decay) with six or more stations. `None` with fewer than two.
pub fn unwrap_roll(meas: &[(f64, f64)], p_hint: Option<f64>) -> Option<RollFit> {
    if meas.len() < 2 {
        return None;
    }
    let mut rate = match p_hint {
        Some(p) if p.is_finite() => p,
        _ => {
            // The closest pair, assumed less than half a turn apart.
            let mut best = (f64::INFINITY, 0.0);
            for w in meas.windows(2) {
                let dt = w[1].0 - w[0].0;
                if dt > 0.0 && dt < best.0 {
                    best = (dt, wrap_pi(w[1].1 - w[0].1) / dt);
                }
            }
            if best.0.is_finite() {
                best.1
            } else {
                0.0
            }
        }
    };
    let mut un = vec![meas[0].1];
    for i in 1..meas.len() {
        let dt = meas[i].0 - meas[i - 1].0;
        let pred = un[i - 1] + rate * dt;
        un.push(pred + wrap_pi(meas[i].1 - pred));
        let lo = (i + 1).saturating_sub(ROLL_RATE_WINDOW);
        let tt: Vec<f64> = meas[lo..=i].iter().map(|r| r.0).collect();
        if let Some(c) = polyfit(&tt, &un[lo..=i], 1) {
            if c[1].is_finite() {
                rate = c[1];
            }
        }
    }
    let tt: Vec<f64> = meas.iter().map(|r| r.0).collect();
    let lin = polyfit(&tt, &un, 1)?;
    let quad = if meas.len() >= 6 {
        polyfit(&tt, &un, 2)
    } else {
        None
    };
    Some(RollFit {
        roll0_rad: lin[0],
        rate_rad_s: lin[1],
        quadratic: quad.map(|c| [c[0], c[1], 2.0 * c[2]]),
    })
}

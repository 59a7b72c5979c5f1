//! Dormand–Prince 5(4) integration of the equations of motion.
//!
//! Tableau: Dormand & Prince (1980), *J. Comput. Appl. Math.* 6(1), 19–26; step control as in
//! Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed., §II.4 (eq. 4.11, 4.13). The f64 run chooses
//! the steps adaptively and records them; the same steps replayed with dual numbers give the exact
//! derivative of the discretised model (the fit Jacobian). Outputs are hit exactly by clamping steps.

use crate::physics::eom::{derivative, FlightContext, StateVector, STATE_LEN};
use crate::physics::scalar::Scalar;
use crate::physics::AeroModel;

/// Integrator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorSettings {
    /// Relative and absolute local error tolerance (per component, in SI units of the state).
    /// 1e-10 keeps the global error of a 300-m flight near 1e-7 m and 1e-6° (measured in
    /// `val_reference_model`), far below shadowgraph precision (~1e-4 m, ~0.1°).
    pub tolerance: f64,
    /// Largest step, s.
    pub max_step_s: f64,
    /// Most steps before giving up.
    pub max_steps: usize,
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        IntegratorSettings {
            tolerance: 1e-10,
            max_step_s: 0.01,
            max_steps: 500_000,
        }
    }
}

/// Why a simulation could not be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The state became non-finite (NaN/∞), e.g. a diverging model.
    #[error("the state became non-finite at t = {t_s:.6} s (diverging model or bad parameters)")]
    NonFinite {
        /// Time of the failure, s.
        t_s: f64,
    },
    /// The step size fell below what floating point can resolve.
    #[error("step size underflow at t = {t_s:.6} s (stiff or singular motion)")]
    StepUnderflow {
        /// Time of the failure, s.
        t_s: f64,
    },
    /// More than `max_steps` steps were needed.
    #[error("more than {max_steps} integration steps needed (t = {t_s:.6} s)")]
    TooManySteps {
        /// Time reached, s.
        t_s: f64,
        /// The limit.
        max_steps: usize,
    },
    /// Output times must be ≥ the start time and non-decreasing.
    #[error("output times must not decrease and must not precede the start time")]
    BadTimes,
    /// The model never reached a station (slowed, fell or left the range).
    #[error("station at x = {x_m} m not reached by t = {t_s} s")]
    StationNotReached {
        /// Station position, m.
        x_m: f64,
        /// Time limit, s.
        t_s: f64,
    },
}

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// The C_i are implicit in an autonomous system; kept for the dense output and documentation.
const _: [f64; 4] = [C2, C3, C4, C5];

#[inline(always)]
fn axpy<T: Scalar>(y: &StateVector<T>, h: f64, terms: &[(f64, &StateVector<T>)]) -> StateVector<T> {
    let mut o = *y;
    for (a, k) in terms {
        let ah = a * h;
        for i in 0..STATE_LEN {
            o[i] += k[i] * ah;
        }
    }
    o
}

/// One Dormand–Prince step of size `h` from `y` whose derivative is `k1`.
/// Returns `(y_new, k7 = f(y_new), error estimate vector)`.
#[inline]
pub fn dp5_step<T: Scalar>(
    y: &StateVector<T>,
    k1: &StateVector<T>,
    h: f64,
    ctx: &FlightContext,
    aero: &AeroModel<T>,
) -> (StateVector<T>, StateVector<T>, StateVector<T>) {
    let f = |s: &StateVector<T>| derivative(s, ctx, aero);
    let k2 = f(&axpy(y, h, &[(A21, k1)]));
    let k3 = f(&axpy(y, h, &[(A31, k1), (A32, &k2)]));
    let k4 = f(&axpy(y, h, &[(A41, k1), (A42, &k2), (A43, &k3)]));
    let k5 = f(&axpy(
        y,
        h,
        &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)],
    ));
    let k6 = f(&axpy(
        y,
        h,
        &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
    ));
    let y_new = axpy(
        y,
        h,
        &[(B1, k1), (B3, &k3), (B4, &k4), (B5, &k5), (B6, &k6)],
    );
    let k7 = f(&y_new);
    let zero = axpy(&[T::from(0.0); STATE_LEN], 0.0, &[]);
    let err = axpy(
        &zero,
        h,
        &[
            (E1, k1),
            (E3, &k3),
            (E4, &k4),
            (E5, &k5),
            (E6, &k6),
            (E7, &k7),
        ],
    );
    (y_new, k7, err)
}

/// The recorded step sequence of a run: for each output, the steps taken since the previous one.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepRecord {
    /// `steps[i]` are the step sizes (s) leading from output `i − 1` (or the start) to output `i`.
    pub steps: Vec<Vec<f64>>,
}

impl StepRecord {
    /// Total number of steps.
    pub fn len(&self) -> usize {
        self.steps.iter().map(|s| s.len()).sum()
    }

    /// Whether no step was taken.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn error_norm(
    y: &StateVector<f64>,
    y_new: &StateVector<f64>,
    e: &StateVector<f64>,
    tol: f64,
) -> f64 {
    let mut s = 0.0;
    for i in 0..STATE_LEN {
        let sc = tol + tol * y[i].abs().max(y_new[i].abs());
        let r = e[i] / sc;
        s += r * r;
    }
    (s / STATE_LEN as f64).sqrt()
}

fn finite(y: &StateVector<f64>) -> bool {
    y.iter().all(|v| v.is_finite())
}

/// Adaptive integrator state, shared by [`propagate`] and [`crossings`].
struct Stepper<'a> {
    ctx: &'a FlightContext,
    aero: &'a AeroModel<f64>,
    settings: IntegratorSettings,
    t: f64,
    y: StateVector<f64>,
    k1: StateVector<f64>,
    h: f64,
    n_steps: usize,
}

impl<'a> Stepper<'a> {
    fn new(
        ctx: &'a FlightContext,
        aero: &'a AeroModel<f64>,
        t0: f64,
        y0: StateVector<f64>,
        settings: IntegratorSettings,
    ) -> Result<Self, SimError> {
        if !finite(&y0) {
            return Err(SimError::NonFinite { t_s: t0 });
        }
        let k1 = derivative(&y0, ctx, aero);
        if !finite(&k1) {
            return Err(SimError::NonFinite { t_s: t0 });
        }
        // Starting step (Hairer et al. §II.4): h ≈ 0.01 ‖y‖/‖f‖ bounded by max_step.
        let (mut ny, mut nf) = (0.0, 0.0);
        for i in 0..STATE_LEN {
            let sc = settings.tolerance * (1.0 + y0[i].abs());
            ny += (y0[i] / sc).powi(2);
            nf += (k1[i] / sc).powi(2);
        }
        let h0 = if nf > 0.0 {
            0.01 * (ny / nf).sqrt()
        } else {
            1e-4
        };
        let h = h0.clamp(1e-9, settings.max_step_s).min(1e-3);
        Ok(Stepper {
            ctx,
            aero,
            settings,
            t: t0,
            y: y0,
            k1,
            h,
            n_steps: 0,
        })
    }

    /// Take one accepted step no longer than `h_max`; returns (h taken, y_old, k1_old).
    fn step(&mut self, h_max: f64) -> Result<(f64, StateVector<f64>, StateVector<f64>), SimError> {
        let tol = self.settings.tolerance;
        loop {
            if self.n_steps >= self.settings.max_steps {
                return Err(SimError::TooManySteps {
                    t_s: self.t,
                    max_steps: self.settings.max_steps,
                });
            }
            let h = self.h.min(h_max).min(self.settings.max_step_s);
            if h <= 1e-14 * self.t.abs().max(1e-3) {
                return Err(SimError::StepUnderflow { t_s: self.t });
            }
            let (y_new, k7, e) = dp5_step(&self.y, &self.k1, h, self.ctx, self.aero);
            self.n_steps += 1;
            let err = if finite(&y_new) && finite(&k7) {
                error_norm(&self.y, &y_new, &e, tol)
            } else {
                f64::INFINITY
            };
            if err <= 1.0 {
                // Accept; grow by at most 5× (HNW eq. 4.13 with safety 0.9, exponent 1/5).
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                let y_old = self.y;
                let k_old = self.k1;
                self.y = y_new;
                self.k1 = k7;
                self.t += h;
                if h >= self.h * 0.999 || fac < 1.0 {
                    self.h = h * fac;
                }
                return Ok((h, y_old, k_old));
            }
            if !err.is_finite() {
                self.h = h * 0.1;
                if self.h < 1e-12 {
                    return Err(SimError::NonFinite { t_s: self.t });
                }
            } else {
                self.h = h * (0.9 * err.powf(-0.2)).clamp(0.1, 1.0);
            }
        }
    }
}

/// Result of [`propagate`]: the state at each output time and the steps taken.
#[derive(Debug, Clone)]
pub struct Propagation {
    /// State at each requested output time.
    pub states: Vec<StateVector<f64>>,
    /// The steps, for replay with dual numbers.
    pub record: StepRecord,
}

/// Integrate from `(t0, y0)` to each of `out_times_s` (non-decreasing, ≥ t0), adaptively.
pub fn propagate(
    ctx: &FlightContext,
    aero: &AeroModel<f64>,
    t0_s: f64,
    y0: StateVector<f64>,
    out_times_s: &[f64],
    settings: IntegratorSettings,
) -> Result<Propagation, SimError> {
    let mut st = Stepper::new(ctx, aero, t0_s, y0, settings)?;
    let mut states = Vec::with_capacity(out_times_s.len());
    let mut record = StepRecord {
        steps: Vec::with_capacity(out_times_s.len()),
    };
    let mut prev = t0_s;
    for &t_out in out_times_s {
        if t_out.is_nan() || t_out < prev {
            return Err(SimError::BadTimes);
        }
        prev = t_out;
        let mut seg = Vec::new();
        while st.t < t_out {
            let remaining = t_out - st.t;
            // Snap to the output when the remainder is within rounding of it.
            let saved_h = st.h;
            let (h, _, _) = st.step(remaining)?;
            seg.push(h);
            if (h - remaining).abs() <= f64::EPSILON * t_out.abs().max(1.0) * 4.0 || h == remaining
            {
                st.t = t_out;
                // A step clamped to hit an output must not shrink the controller's next step.
                st.h = st.h.max(saved_h.min(st.h * 5.0));
                break;
            }
        }
        states.push(st.y);
        record.steps.push(seg);
    }
    Ok(Propagation { states, record })
}

/// Replay a recorded step sequence in any scalar type (e.g. dual numbers for the Jacobian).
pub fn replay<T: Scalar>(
    ctx: &FlightContext,
    aero: &AeroModel<T>,
    y0: StateVector<T>,
    record: &StepRecord,
) -> Vec<StateVector<T>> {
    let mut y = y0;
    let mut k1 = derivative(&y, ctx, aero);
    let mut out = Vec::with_capacity(record.steps.len());
    for seg in &record.steps {
        for &h in seg {
            let (y_new, k7, _) = dp5_step(&y, &k1, h, ctx, aero);
            y = y_new;
            k1 = k7;
        }
        out.push(y);
    }
    out
}

/// Cubic Hermite interpolation of component `i` at fraction `s ∈ [0, 1]` of a step of size `h`.
fn hermite(y0: f64, f0: f64, y1: f64, f1: f64, h: f64, s: f64) -> f64 {
    let h00 = 2.0 * s.powi(3) - 3.0 * s * s + 1.0;
    let h10 = s.powi(3) - 2.0 * s * s + s;
    let h01 = -2.0 * s.powi(3) + 3.0 * s * s;
    let h11 = s.powi(3) - s * s;
    h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1
}

/// Tolerance on a station crossing: |X(t*) − x_station| below 1e-10 m, i.e. a timing error of
/// ~1e-13 s at 1 km/s — far below any station's timing precision.
pub const CROSSING_TOLERANCE_M: f64 = 1e-10;

/// Find the times at which the CG crosses each downrange position in `x_targets_m` (increasing)
/// and the state there, integrating from `(t0, y0)` up to `t_max_s`.
///
/// Each crossing is first bracketed within an accepted step, located by Hermite interpolation, then
/// refined by Newton iteration on `X(t*) − x` with `Ẋ` as slope, re-integrating the exact partial
/// step each time so the state is the integrator's own, not the interpolant's.
pub fn crossings(
    ctx: &FlightContext,
    aero: &AeroModel<f64>,
    t0_s: f64,
    y0: StateVector<f64>,
    x_targets_m: &[f64],
    t_max_s: f64,
    settings: IntegratorSettings,
) -> Result<Vec<(f64, StateVector<f64>)>, SimError> {
    let mut st = Stepper::new(ctx, aero, t0_s, y0, settings)?;
    let mut out = Vec::with_capacity(x_targets_m.len());
    let mut next = 0;
    while next < x_targets_m.len() && x_targets_m[next] <= y0[0] {
        // Targets behind the start: crossed at t0 only if exactly there.
        if x_targets_m[next] == y0[0] {
            out.push((t0_s, y0));
            next += 1;
        } else {
            return Err(SimError::StationNotReached {
                x_m: x_targets_m[next],
                t_s: t0_s,
            });
        }
    }
    while next < x_targets_m.len() {
        if st.t >= t_max_s {
            return Err(SimError::StationNotReached {
                x_m: x_targets_m[next],
                t_s: t_max_s,
            });
        }
        let t_before = st.t;
        let (h, y_old, k_old) = st.step(t_max_s - st.t)?;
        while next < x_targets_m.len() && st.y[0] >= x_targets_m[next] {
            let xt = x_targets_m[next];
            // Bisection on the Hermite interpolant for a start value.
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if hermite(y_old[0], k_old[0], st.y[0], st.k1[0], h, mid) < xt {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let mut dt = 0.5 * (lo + hi) * h;
            let mut ys = y_old;
            for _ in 0..8 {
                ys = if dt > 0.0 {
                    dp5_step(&y_old, &k_old, dt, ctx, aero).0
                } else {
                    y_old
                };
                let dx = ys[0] - xt;
                if dx.abs() < CROSSING_TOLERANCE_M || ys[3] <= 0.0 {
                    break;
                }
                dt -= dx / ys[3];
            }
            out.push((t_before + dt, ys));
            next += 1;
        }
    }
    Ok(out)
}

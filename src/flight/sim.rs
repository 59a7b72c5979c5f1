//! The 6-DoF flight over the planet (module page of [`super`]): the project's non-rolling equations
//! of motion with the air of the altitude and the point mass's gravity.

use std::f64::consts::PI;

use super::{Entry, Planet, Stop, Vehicle};
use crate::analysis::envelope::{envelope, Extremum};
use crate::analysis::stability::trim::TRIM_FOLLOW_MAX_RAD;
use crate::analysis::FlightSample;
use crate::physics::eom::StateVector;
use crate::physics::eom::{
    body_from_nonrolling, derivative_nonrolling, nonrolling_from_body, FlightContext,
    NonRollingState, NONROLLING_STATE_LEN,
};
use crate::physics::frames::{dcm, mat_t_vec, normalize, quat_from_euler};
use crate::physics::trim::{cm, cm_slope, refine};
use crate::physics::Formulation;
use crate::physics::{AeroModel, Scalar};
use crate::simulate::integrator::{
    nonrolling_error_scale, Equations, IntegratorSettings, SimError, Stepper,
};

/// Local error tolerance of the flight's steps (relative and absolute, SI state units): 1e-9 keeps
/// the phase error over the ~10³ oscillation cycles of an entry below 1e-4 rad (measured against
/// 1e-11 in `tests/flight.rs`), far below any amplitude read from it.
pub const FLIGHT_TOLERANCE: f64 = 1e-9;

/// Largest step, s: at least ~20 samples in the fastest pitch cycle of a full-scale capsule
/// (periods ≥ 1 s), so that the peaks of α_t are resolved by the envelope's parabola.
pub const FLIGHT_MAX_STEP_S: f64 = 0.05;

/// Most steps of one flight (a 2000-s entry at the largest step is 40 000).
pub const FLIGHT_MAX_STEPS: usize = 2_000_000;

/// Longest flight without a stop, s (a stop never reached within it is an error).
pub const FLIGHT_MAX_TIME_S: f64 = 20_000.0;

/// One recorded point of the flight (every accepted step).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrajectoryPoint {
    /// Time from entry, s.
    pub t_s: f64,
    /// Altitude, m.
    pub altitude_m: f64,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// Mach number.
    pub mach: f64,
    /// Dynamic pressure ½ρV², Pa.
    pub dynamic_pressure_pa: f64,
    /// Total angle of attack, deg.
    pub alpha_t_deg: f64,
    /// Flight-path angle, deg (negative descending).
    pub flight_path_deg: f64,
    /// Air density, kg/m³.
    pub density_kg_m3: f64,
    /// Ground range from the entry point (great-circle arc), m.
    pub range_m: f64,
    /// Component of gravity along the velocity, m/s² (positive when it speeds the vehicle).
    #[serde(skip)]
    pub gravity_along_m_s2: f64,
    /// Rate of change of ln ρ, 1/s.
    #[serde(skip)]
    pub dln_rho_dt: f64,
    /// Speed of sound, m/s.
    #[serde(skip)]
    pub speed_of_sound_m_s: f64,
    /// Dynamic viscosity, Pa s.
    #[serde(skip)]
    pub viscosity_pa_s: f64,
    /// The trim the amplitude is measured from, deg: set by [`Trajectory::about_trim`] for a
    /// body trimmed away from nose-first, `None` otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_eq_deg: Option<f64>,
}

impl TrajectoryPoint {
    /// The angle the amplitude is measured by, rad: `|α_t − α_eq|` about a trim, α_t otherwise.
    pub fn amplitude_rad(&self) -> f64 {
        (self.alpha_t_deg - self.alpha_eq_deg.unwrap_or(0.0))
            .abs()
            .to_radians()
    }
}

/// A flown entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Every accepted step, the last at the stop.
    pub points: Vec<TrajectoryPoint>,
    /// The local maxima of the amplitude angle ([`TrajectoryPoint::amplitude_rad`]: α_t, or
    /// `|α_t − α_eq|` about a trim).
    pub peaks: Vec<Extremum>,
    /// Its local minima (near zero for a planar oscillation, near the peaks for coning).
    pub troughs: Vec<Extremum>,
}

impl Trajectory {
    /// The last point (the stop).
    pub fn end(&self) -> &TrajectoryPoint {
        self.points
            .last()
            .expect("a trajectory has its entry point")
    }

    /// The last α_t peak at or before the stop (the amplitude at the stop), if the flight
    /// oscillated at all.
    pub fn last_peak(&self) -> Option<&Extremum> {
        self.peaks.last()
    }

    /// Whether the amplitude is about a trim ([`Trajectory::about_trim`]).
    pub fn is_about_trim(&self) -> bool {
        self.points
            .first()
            .is_some_and(|p| p.alpha_eq_deg.is_some())
    }

    /// The flight at time `t_s` (linear between the recorded points around it; the first or last
    /// point outside them).
    pub fn point_at(&self, t_s: f64) -> TrajectoryPoint {
        let pts = &self.points;
        let i = pts.partition_point(|p| p.t_s < t_s);
        match (i.checked_sub(1).and_then(|j| pts.get(j)), pts.get(i)) {
            (Some(a), Some(b)) if b.t_s > a.t_s => lerp(a, b, (t_s - a.t_s) / (b.t_s - a.t_s)),
            (_, Some(b)) => *b,
            _ => *self.end(),
        }
    }

    /// The flight of a body trimmed away from nose-first, its amplitude measured about the trim:
    /// `α_eq(M)`, the zero of the flown `C_m` followed from `start_rad` point by point (Newton's
    /// method from the previous point's trim, [`refine`]), is recorded in every point, and the
    /// peaks and troughs become those of `|α_t − α_eq|` — the amplitude the energy method
    /// predicts about the trim (seed notes §2; [`crate::analysis::stability`]).
    ///
    /// Fails where the trim is lost: Newton's method does not settle, the zero leaves (0°, 180°),
    /// is not statically stable (`C_mα ≥ 0`) or leaps further than [`TRIM_FOLLOW_MAX_RAD`] (a
    /// different zero).
    pub fn about_trim(mut self, aero: &AeroModel, start_rad: f64) -> Result<Self, FlightError> {
        let mut prev = start_rad;
        for p in &mut self.points {
            let a = refine(aero, prev, p.mach);
            let slope = cm_slope(aero, a, p.mach);
            let settled = (cm(aero, a, p.mach) / slope).abs() <= TRIM_SETTLED_RAD;
            let ok = a.is_finite()
                && a > 0.0
                && a < PI
                && slope < 0.0
                && settled
                && (a - prev).abs() <= TRIM_FOLLOW_MAX_RAD;
            if !ok {
                return Err(FlightError::TrimLost {
                    from_deg: start_rad.to_degrees(),
                    t_s: p.t_s,
                    mach: p.mach,
                });
            }
            p.alpha_eq_deg = Some(a.to_degrees());
            prev = a;
        }
        let samples: Vec<FlightSample> = self.points.iter().map(as_sample).collect();
        let e = envelope(&samples);
        self.peaks = e.peaks;
        self.troughs = e.troughs;
        Ok(self)
    }
}

/// Largest Newton step left at a followed trim, rad: a settled root moves by rounding (~1e-13);
/// 1e-9 rad is far below any amplitude and above that.
const TRIM_SETTLED_RAD: f64 = 1e-9;

/// The equations of the flight: the body's non-rolling equations with the air of the altitude and
/// the point mass's gravity.
#[derive(Clone, Copy)]
struct PlanetEquations<'a> {
    base: &'a FlightContext,
    planet: &'a Planet,
}

impl PlanetEquations<'_> {
    /// The context at a position (the air of its altitude, no uniform gravity).
    fn context_at(&self, r: [f64; 3]) -> FlightContext {
        let h = norm(r) - self.planet.radius_m;
        let air = self.planet.atmosphere.at(h);
        FlightContext {
            density_kg_m3: air.density_kg_m3,
            speed_of_sound_m_s: air.speed_of_sound_m_s,
            viscosity_pa_s: air.viscosity_pa_s,
            ..*self.base
        }
    }
}

impl Equations<NONROLLING_STATE_LEN> for PlanetEquations<'_> {
    const FORMULATION: Formulation = Formulation::NonRolling;
    /// The flight is integrated in f64 only: the air is taken at the value of the position (a dual
    /// number's derivative does not pass through the atmosphere).
    #[inline]
    fn rhs<T: Scalar>(
        &self,
        y: &[T; NONROLLING_STATE_LEN],
        aero: &AeroModel<T>,
    ) -> [T; NONROLLING_STATE_LEN] {
        let r = [y[0].re(), y[1].re(), y[2].re()];
        let ctx = self.context_at(r);
        let mut d = derivative_nonrolling(y, &ctx, aero);
        let rn = norm(r);
        if self.planet.mu_m3_s2 != 0.0 && rn > 0.0 {
            let k = -self.planet.mu_m3_s2 / (rn * rn * rn);
            for i in 0..3 {
                d[3 + i] += y[i] * k;
            }
        }
        d
    }
    fn from_body<T: Scalar>(y: &StateVector<T>) -> [T; NONROLLING_STATE_LEN] {
        nonrolling_from_body(y)
    }
    fn to_body<T: Scalar>(z: &[T; NONROLLING_STATE_LEN]) -> StateVector<T> {
        body_from_nonrolling(z)
    }
    fn scale(i: usize, tol: f64, a: f64, b: f64) -> f64 {
        nonrolling_error_scale(i, tol, a, b)
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The body's flight context without air (filled in per altitude) and without uniform gravity.
pub fn vehicle_context(v: &Vehicle) -> FlightContext {
    let (ix, it) = (v.ixx_kg_m2, v.iyy_kg_m2);
    FlightContext {
        density_kg_m3: 0.0,
        speed_of_sound_m_s: 1.0,
        viscosity_pa_s: 1.0,
        diameter_m: v.diameter_m,
        area_m2: v.area_m2(),
        mass_kg: v.mass_kg,
        inertia: [[ix, 0.0, 0.0], [0.0, it, 0.0], [0.0, 0.0, it]],
        inertia_inv: [
            [1.0 / ix, 0.0, 0.0],
            [0.0, 1.0 / it, 0.0],
            [0.0, 0.0, 1.0 / it],
        ],
        gravity_m_s2: 0.0,
    }
}

/// The body-frame state at entry: at `(0, 0, −(R + h))`, velocity at the flight-path angle in the
/// X–Z plane, the body pitched by α_t above it (Z-Y-X pitch `γ + α_t`), rates as given.
pub fn entry_state(planet: &Planet, e: &Entry) -> StateVector<f64> {
    let g = e.flight_path_deg.to_radians();
    let theta = g + e.alpha_t_deg.to_radians();
    let q = quat_from_euler(0.0, theta, 0.0);
    [
        0.0,
        0.0,
        -(planet.radius_m + e.altitude_m),
        e.speed_m_s * g.cos(),
        0.0,
        -e.speed_m_s * g.sin(),
        q[0],
        q[1],
        q[2],
        q[3],
        e.spin_rate_deg_s.to_radians(),
        e.pitch_rate_deg_s.to_radians(),
        e.yaw_rate_deg_s.to_radians(),
    ]
}

/// Why a flight could not be flown to its stop.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlightError {
    /// The integration failed.
    #[error("{0}")]
    Integration(#[from] SimError),
    /// The vehicle reached the ground before the stop.
    #[error("the vehicle reached the ground at t = {t_s:.1} s (Mach {mach:.2}) before the stop ({stop})")]
    Ground {
        /// Time, s.
        t_s: f64,
        /// Mach number there.
        mach: f64,
        /// The stop in words.
        stop: String,
    },
    /// No stop within the longest flight.
    #[error("the stop ({stop}) was not reached within {t_s:.0} s of flight (Mach {mach:.2} at altitude {alt_km:.1} km)")]
    NotReached {
        /// The stop in words.
        stop: String,
        /// The time limit, s.
        t_s: f64,
        /// Mach number reached.
        mach: f64,
        /// Altitude reached, km.
        alt_km: f64,
    },
    /// The trim followed along the flight was lost ([`Trajectory::about_trim`]).
    #[error("the trim followed from α_eq = {from_deg:.1}° is lost at t = {t_s:.1} s (Mach {mach:.2}): C_m has no statically stable zero near it there")]
    TrimLost {
        /// The trim it was followed from, deg.
        from_deg: f64,
        /// Time, s.
        t_s: f64,
        /// Mach number there.
        mach: f64,
    },
}

/// How far past the stop a point is: negative before it, zero at it.
fn past_stop(stop: &Stop, p: &TrajectoryPoint) -> f64 {
    match *stop {
        Stop::Mach(m) => m - p.mach,
        Stop::AltitudeM(h) => h - p.altitude_m,
        Stop::TimeS(t) => p.t_s - t,
    }
}

/// Fly the entry to its stop, recording every accepted step ([`FLIGHT_TOLERANCE`]).
pub fn fly(
    vehicle: &Vehicle,
    planet: &Planet,
    aero: &AeroModel,
    entry: &Entry,
    stop: &Stop,
) -> Result<Trajectory, FlightError> {
    fly_with(vehicle, planet, aero, entry, stop, FLIGHT_TOLERANCE)
}

/// [`fly`] at another local error tolerance (for convergence checks).
pub fn fly_with(
    vehicle: &Vehicle,
    planet: &Planet,
    aero: &AeroModel,
    entry: &Entry,
    stop: &Stop,
    tolerance: f64,
) -> Result<Trajectory, FlightError> {
    let base = vehicle_context(vehicle);
    let eq = PlanetEquations {
        base: &base,
        planet,
    };
    let settings = IntegratorSettings {
        tolerance,
        max_step_s: FLIGHT_MAX_STEP_S,
        max_steps: FLIGHT_MAX_STEPS,
        ..Default::default()
    };
    let y0 = nonrolling_from_body(&entry_state(planet, entry));
    let r0 = [y0[0], y0[1], y0[2]];
    let mut st = Stepper::new(eq, aero, 0.0, y0, settings)?;
    let mut points = vec![point(&eq, 0.0, &y0, r0)];
    loop {
        let prev = *points.last().expect("entry point");
        if st.t >= FLIGHT_MAX_TIME_S {
            return Err(FlightError::NotReached {
                stop: stop.words(),
                t_s: FLIGHT_MAX_TIME_S,
                mach: prev.mach,
                alt_km: prev.altitude_m / 1000.0,
            });
        }
        st.step(f64::INFINITY)?;
        let p = point(&eq, st.t, &st.y, r0);
        let over = past_stop(stop, &p);
        if over >= 0.0 {
            // Linear interpolation to the stop within the last step.
            let before = past_stop(stop, &prev);
            let f = if over - before > 0.0 {
                -before / (over - before)
            } else {
                1.0
            };
            points.push(lerp(&prev, &p, f));
            break;
        }
        if p.altitude_m <= 0.0 {
            return Err(FlightError::Ground {
                t_s: p.t_s,
                mach: p.mach,
                stop: stop.words(),
            });
        }
        points.push(p);
    }
    let samples: Vec<FlightSample> = points.iter().map(as_sample).collect();
    let e = envelope(&samples);
    Ok(Trajectory {
        points,
        peaks: e.peaks,
        troughs: e.troughs,
    })
}

fn lerp(a: &TrajectoryPoint, b: &TrajectoryPoint, f: f64) -> TrajectoryPoint {
    let l = |x: f64, y: f64| x + (y - x) * f;
    TrajectoryPoint {
        t_s: l(a.t_s, b.t_s),
        altitude_m: l(a.altitude_m, b.altitude_m),
        speed_m_s: l(a.speed_m_s, b.speed_m_s),
        mach: l(a.mach, b.mach),
        dynamic_pressure_pa: l(a.dynamic_pressure_pa, b.dynamic_pressure_pa),
        alpha_t_deg: l(a.alpha_t_deg, b.alpha_t_deg),
        flight_path_deg: l(a.flight_path_deg, b.flight_path_deg),
        density_kg_m3: l(a.density_kg_m3, b.density_kg_m3),
        range_m: l(a.range_m, b.range_m),
        gravity_along_m_s2: l(a.gravity_along_m_s2, b.gravity_along_m_s2),
        dln_rho_dt: l(a.dln_rho_dt, b.dln_rho_dt),
        speed_of_sound_m_s: l(a.speed_of_sound_m_s, b.speed_of_sound_m_s),
        viscosity_pa_s: l(a.viscosity_pa_s, b.viscosity_pa_s),
        alpha_eq_deg: a.alpha_eq_deg.zip(b.alpha_eq_deg).map(|(x, y)| l(x, y)),
    }
}

/// Altitude step of the density's logarithmic derivative, m: a central difference over ±1 m is
/// exact to O(1 m²/H²) ≈ 1e-8 for any scale height above 10 km, and inside one row of a table.
const DENSITY_SLOPE_STEP_M: f64 = 1.0;

fn point(
    eq: &PlanetEquations<'_>,
    t_s: f64,
    y: &NonRollingState<f64>,
    r0: [f64; 3],
) -> TrajectoryPoint {
    let r = [y[0], y[1], y[2]];
    let v = [y[3], y[4], y[5]];
    let rn = norm(r);
    let h = rn - eq.planet.radius_m;
    let air = eq.planet.atmosphere.at(h);
    let speed = norm(v);
    let q = normalize([y[6], y[7], y[8], y[9]]);
    let [u, vb, w] = mat_t_vec(&dcm(&q), &v);
    let alpha_t = (vb * vb + w * w).sqrt().atan2(u);
    let up = [r[0] / rn, r[1] / rn, r[2] / rn];
    let climb = dot(v, up);
    let gamma = (climb / speed).clamp(-1.0, 1.0).asin();
    let cosang = (dot(r, r0) / (rn * norm(r0))).clamp(-1.0, 1.0);
    let mu = eq.planet.mu_m3_s2;
    let g_along = if rn > 0.0 && speed > 0.0 {
        -mu * dot(r, v) / (rn * rn * rn * speed)
    } else {
        0.0
    };
    let atm = &eq.planet.atmosphere;
    let d = DENSITY_SLOPE_STEP_M;
    let dln_rho_dh =
        (atm.at(h + d).density_kg_m3.ln() - atm.at(h - d).density_kg_m3.ln()) / (2.0 * d);
    TrajectoryPoint {
        t_s,
        altitude_m: h,
        speed_m_s: speed,
        mach: speed / air.speed_of_sound_m_s,
        dynamic_pressure_pa: 0.5 * air.density_kg_m3 * speed * speed,
        alpha_t_deg: alpha_t.to_degrees(),
        flight_path_deg: gamma.to_degrees(),
        density_kg_m3: air.density_kg_m3,
        range_m: eq.planet.radius_m * cosang.acos(),
        gravity_along_m_s2: g_along,
        dln_rho_dt: dln_rho_dh * climb,
        speed_of_sound_m_s: air.speed_of_sound_m_s,
        viscosity_pa_s: air.viscosity_pa_s,
        alpha_eq_deg: None,
    }
}

/// A trajectory point as the envelope finder's sample (position: range and altitude; the angle
/// its amplitude angle).
fn as_sample(p: &TrajectoryPoint) -> FlightSample {
    FlightSample {
        t_s: p.t_s,
        position_m: [p.range_m, 0.0, -p.altitude_m],
        euler_rad: (0.0, 0.0, 0.0),
        speed_m_s: p.speed_m_s,
        mach: p.mach,
        alpha_t_rad: p.amplitude_rad(),
        alpha_rad: 0.0,
        beta_rad: 0.0,
        alpha_fp_rad: 0.0,
        beta_fp_rad: 0.0,
    }
}

//! Slender-body estimate of a body of revolution (`rangefit estimate GEOMETRY.toml`): the static
//! and damping derivatives at α_t → 0 from the radius profile alone, the kind of estimate MISSILE
//! DATCOM makes for a body, to stand beside a range fit or to be its prior.
//!
//! ## Equations
//!
//! Body of length L, cross-section `S(x) = π r(x)²` (x from the nose), base area `S_b = S(L)`,
//! volume `V_b = ∫ S dx`, centroid of volume `x_c = ∫ x S dx / V_b`, moment reference (CG) `x_m`;
//! reference area `S_ref = π D²/4`. In potential flow at small α the normal force per length is
//! Munk's `dN/dx = ρV ∂(S w)/∂x + ρ S ∂w/∂t` with `w` the local normal velocity of the flow
//! relative to the body (M. M. Munk, NACA Report 184, 1924; H. S. Tsien, *J. Aeronaut. Sci.* 5,
//! 1938, 480–483; the DATCOM body method). For incidence `w = Vα`, for a pitch rate q about `x_m`
//! `w = −q(x_m − x)`, for `α̇` the apparent-mass term `ρ S V α̇`. Integrating the force and its
//! moment about `x_m` (nose-up positive, `M = ∫(x_m − x) dN`) by parts, with `h = x_m/L`,
//! `c = x_c/L`, `v = V_b/(S_ref L)`, `β_b = S_b/S_ref`, reference length L and rates `qL/2V`:
//!
//! - `C_Nα = 2 β_b` (per rad)
//! - `C_mα = 2 [β_b (h − 1) + v]`
//! - `C_mq = −4 [β_b (1 − h)² − v (c − h)]`
//! - `C_mα̇ = −4 v (c − h)`, so `C_mq + C_mα̇ = −4 β_b (1 − h)²`
//!
//! With `β_b = 1` these are the forms of the seed notes (§3): `C_mα = 2[x_m/L + V_b/(S_ref L) − 1]`,
//! `C_mq = 2 C_mα [(1 − h)² − v(c − h)]/[(1 − h) − v]`, `C_mα̇ = 2 C_mα v(c − h)/[(1 − h) − v]`
//! (identical after cancelling `(1 − h) − v`). In this tool's conventions (conventions.md §3:
//! moments on the diameter D, rates `qD/2V`) the moments scale by `L/D` and the damping by
//! `(L/D)²`: `C_mα,D = C_mα (L/D)`, `C_mq,D = C_mq (L/D)²`.
//!
//! ## Closed forms (the tests' references)
//!
//! A cone of length L about its apex: `V_b = S_b L/3`, `x_c = 3L/4`, so `C_Nα = 2`, the centre
//! of pressure `x_cp = x_m − C_mα L/C_Nα = 2L/3` — the classical slender-cone values (Munk 1924;
//! J. N. Nielsen, *Missile Aerodynamics*, McGraw-Hill 1960, ch. 3). A cone–cylinder (nose length
//! `l_n`, cylinder `l_c`, radius R, `S_b = S_ref`): `V_b = πR²(l_n/3 + l_c)`,
//! `∫xS dx = πR²[l_n²/4 + (L² − l_n²)/2]`.
//!
//! ## Validity
//!
//! Slender bodies (`L/D ≫ 1`; warned below [`SLENDER_MIN_FINENESS`]), small α_t (warned beyond
//! [`SMALL_ALPHA_MAX_DEG`] in the shots compared), slow motions (reduced frequency below
//! [`SLOW_MOTION_K_MAX`]), supersonic only while the body lies inside its Mach cone
//! (`√(M² − 1)·r_max/L` below [`MACH_CONE_MAX`]). No viscous cross-flow (Allen's term, of order
//! α²), no fins, no base-pressure or compressibility corrections: the estimate does not depend on
//! α nor on the frequency — at a fragment's 120° trim it is off by ~96 % (VEGA-C CFD study).

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Fineness ratio L/D below which the body is not slender: 5, a moderate missile body; the
/// slender-body damping of blunter bodies is a rough guide only.
pub const SLENDER_MIN_FINENESS: f64 = 5.0;
/// Largest α_t of the small-angle theory, deg (the seed notes' "< ~10°").
pub const SMALL_ALPHA_MAX_DEG: f64 = 10.0;
/// Largest reduced frequency `ωD/2V` of a "slow" motion: 0.12, the highest at which the VEGA-C
/// study found the slender-body damping within 7 % of CFD (k = 0.119).
pub const SLOW_MOTION_K_MAX: f64 = 0.12;
/// Largest `√(M² − 1)·r_max/L`: the body's half-angle well inside the Mach cone (a half of it).
pub const MACH_CONE_MAX: f64 = 0.5;
/// Tolerance of `profile`'s last station against `length_m`, relative (a typed-in length).
const LENGTH_MATCH_REL: f64 = 1e-9;

/// The geometry file, field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryFile {
    /// The body's name (optional).
    #[serde(default)]
    pub name: Option<String>,
    /// Radius profile `[x_m, r_m]` from the nose (x = 0) to the base, x non-decreasing (a repeated
    /// x is a step), linear between points.
    pub profile: Vec<[f64; 2]>,
    /// Length, m (default: the last x of the profile; when given, it must equal it).
    #[serde(default)]
    pub length_m: Option<f64>,
    /// Reference diameter D, m (default: twice the largest radius).
    #[serde(default)]
    pub reference_diameter_m: Option<f64>,
    /// Moment reference (CG) aft of the nose, m.
    pub xcg_m: f64,
}

/// A slender-body estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlenderEstimate {
    /// The body's name.
    pub name: String,
    /// Length L, m.
    pub length_m: f64,
    /// Reference diameter D, m.
    pub reference_diameter_m: f64,
    /// CG aft of the nose, m.
    pub xcg_m: f64,
    /// Volume, m³.
    pub volume_m3: f64,
    /// Centroid of volume aft of the nose, m.
    pub centroid_m: f64,
    /// Base area over reference area.
    pub base_area_ratio: f64,
    /// Fineness ratio L/D.
    pub fineness: f64,
    /// The derivatives in this tool's conventions (reference length D, rates qD/2V), per rad.
    pub coefficients: SlenderCoefficients,
    /// The same on reference length L and rates qL/2V (the DATCOM forms).
    pub coefficients_length_based: SlenderCoefficients,
    /// Centre of pressure aft of the nose, m (`x_m − C_mα L/C_Nα`; absent when C_Nα = 0).
    pub xcp_m: Option<f64>,
    /// Where the theory holds, in words.
    pub validity: String,
    /// What of the body (or of the shots compared) is outside it.
    pub warnings: Vec<String>,
}

/// The derivatives of a slender-body estimate, per rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlenderCoefficients {
    /// Normal-force slope.
    pub cn_alpha: f64,
    /// Pitching-moment slope about the CG.
    pub cm_alpha: f64,
    /// Pitch damping `C_mq`.
    pub cmq: f64,
    /// `C_mα̇`.
    pub cm_alphadot: f64,
    /// The damping sum `C_mq + C_mα̇` (this tool's `Cmqs`).
    pub cmqs: f64,
}

/// What the validity statement says.
pub const VALIDITY: &str = "slender-body theory (Munk, Tsien; the DATCOM body forms): potential flow about a slender body of revolution, α_t → 0 (small angles, ≲ 10°), slow motion (reduced frequency ωD/2V ≲ 0.12), subsonic or inside the Mach cone; no viscous cross-flow, fins, base or compressibility corrections";

/// Resolve and check a geometry; errors name the field.
pub fn estimate(g: &GeometryFile, default_name: &str) -> Result<SlenderEstimate, String> {
    let p = &g.profile;
    if p.len() < 2 {
        return Err("profile: needs at least two points [x_m, r_m], nose to base".into());
    }
    for (i, [x, r]) in p.iter().enumerate() {
        if !x.is_finite() || !r.is_finite() {
            return Err(format!("profile[{i}]: x and r must be finite"));
        }
        if *r < 0.0 {
            return Err(format!(
                "profile[{i}]: radius {r} m < 0 — the profile is the radius r(x) of a body of revolution, r ≥ 0"
            ));
        }
        if i == 0 && *x != 0.0 {
            return Err(format!(
                "profile[0]: the first point is the nose, x = 0 (found {x})"
            ));
        }
        if i > 0 && *x < p[i - 1][0] {
            return Err(format!(
                "profile[{i}]: x = {x} m goes back from {} m: x runs from the nose to the base",
                p[i - 1][0]
            ));
        }
    }
    let length = p[p.len() - 1][0];
    if length <= 0.0 {
        return Err("profile: the body has no length (every x is 0)".into());
    }
    if let Some(l) = g.length_m {
        if l.is_nan() || (l - length).abs() > LENGTH_MATCH_REL * length {
            return Err(format!(
                "length_m: {l} m, but the profile ends at x = {length} m"
            ));
        }
    }
    let r_max = p.iter().map(|q| q[1]).fold(0.0, f64::max);
    if r_max <= 0.0 {
        return Err("profile: every radius is 0 — no body".into());
    }
    let d = g.reference_diameter_m.unwrap_or(2.0 * r_max);
    if !(d.is_finite() && d > 0.0) {
        return Err(format!("reference_diameter_m: must be > 0, found {d}"));
    }
    if !(g.xcg_m.is_finite() && (0.0..=length).contains(&g.xcg_m)) {
        return Err(format!(
            "xcg_m: the CG must lie on the body, 0 ≤ xcg_m ≤ {length} m, found {}",
            g.xcg_m
        ));
    }
    let (volume, first_moment) = volume_and_moment(p);
    let s_ref = std::f64::consts::PI * d * d / 4.0;
    let r_b = p[p.len() - 1][1];
    let beta_b = std::f64::consts::PI * r_b * r_b / s_ref;
    let centroid = first_moment / volume;
    let (h, c, v) = (
        g.xcg_m / length,
        centroid / length,
        volume / (s_ref * length),
    );
    let on_length = SlenderCoefficients {
        cn_alpha: 2.0 * beta_b,
        cm_alpha: 2.0 * (beta_b * (h - 1.0) + v),
        cmq: -4.0 * (beta_b * (1.0 - h).powi(2) - v * (c - h)),
        cm_alphadot: -4.0 * v * (c - h),
        cmqs: -4.0 * beta_b * (1.0 - h).powi(2),
    };
    let k = length / d;
    let on_diameter = SlenderCoefficients {
        cn_alpha: on_length.cn_alpha,
        cm_alpha: on_length.cm_alpha * k,
        cmq: on_length.cmq * k * k,
        cm_alphadot: on_length.cm_alphadot * k * k,
        cmqs: on_length.cmqs * k * k,
    };
    let mut warnings = vec![];
    if k < SLENDER_MIN_FINENESS {
        warnings.push(format!(
            "L/D = {k:.2} < {SLENDER_MIN_FINENESS}: the body is not slender, and slender-body theory is a rough guide for it"
        ));
    }
    Ok(SlenderEstimate {
        name: g.name.clone().unwrap_or_else(|| default_name.to_string()),
        length_m: length,
        reference_diameter_m: d,
        xcg_m: g.xcg_m,
        volume_m3: volume,
        centroid_m: centroid,
        base_area_ratio: beta_b,
        fineness: k,
        coefficients: on_diameter,
        coefficients_length_based: on_length,
        xcp_m: (on_length.cn_alpha != 0.0)
            .then(|| g.xcg_m - on_length.cm_alpha * length / on_length.cn_alpha),
        validity: VALIDITY.into(),
        warnings,
    })
}

/// `V_b = ∫ π r² dx` and `∫ x π r² dx` of a piecewise-linear profile, exact: on a segment `r` is
/// linear, `r²` quadratic and `x r²` cubic, which Simpson's rule integrates exactly.
fn volume_and_moment(p: &[[f64; 2]]) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let (mut vol, mut mom) = (0.0, 0.0);
    for w in p.windows(2) {
        let ([x0, r0], [x1, r1]) = (w[0], w[1]);
        let dx = x1 - x0;
        if dx == 0.0 {
            continue;
        }
        let (xm, rm) = (0.5 * (x0 + x1), 0.5 * (r0 + r1));
        vol += pi * dx * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
        mom += pi * dx / 6.0 * (x0 * r0 * r0 + 4.0 * xm * rm * rm + x1 * r1 * r1);
    }
    (vol, mom)
}

/// The shots' conditions the estimate is compared with: warnings where they leave its validity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotConditions {
    /// Largest α_t of the fitted motion, deg.
    pub alpha_t_max_deg: f64,
    /// Largest Mach number.
    pub mach_max: f64,
    /// Reduced frequency `ωD/2V` of the pitch oscillation, when known.
    pub reduced_frequency: Option<f64>,
    /// A trim far from nose-first, deg, when the fit found one.
    pub trim_deg: Option<f64>,
}

impl ShotConditions {
    /// The conditions of a fit's shot that bear on the estimate's validity (`d_m`: the estimate's
    /// reference diameter, for the reduced frequency).
    pub fn of_fit(fit: &crate::fit::FitResult, d_m: f64) -> Self {
        ShotConditions {
            alpha_t_max_deg: fit.alpha_t_range_deg[1],
            mach_max: fit.mach_range[1],
            reduced_frequency: fit
                .stability
                .as_ref()
                .and_then(|s| s.planar_frequency_rad_m.as_ref())
                .map(|f| f.value * d_m / 2.0),
            trim_deg: fit.trim.iter().find(|t| t.stable).map(|t| t.alpha_eq_deg),
        }
    }
}

impl SlenderEstimate {
    /// Add the warnings of the shots' conditions `c` (named `what`).
    pub fn check_against(&mut self, c: &ShotConditions, what: &str) {
        if c.alpha_t_max_deg > SMALL_ALPHA_MAX_DEG {
            self.warnings.push(format!(
                "{what} reaches α_t = {:.1}°, beyond the small angles of the theory (≲ {SMALL_ALPHA_MAX_DEG}°): compare its linear terms only",
                c.alpha_t_max_deg
            ));
        }
        if let Some(k) = c.reduced_frequency.filter(|k| *k > SLOW_MOTION_K_MAX) {
            self.warnings.push(format!(
                "{what} oscillates at ωD/2V = {k:.3}, faster than the slow motion of the theory (≲ {SLOW_MOTION_K_MAX})"
            ));
        }
        let r_max = self.reference_diameter_m / 2.0;
        let cone = (c.mach_max * c.mach_max - 1.0).max(0.0).sqrt() * r_max / self.length_m;
        if cone > MACH_CONE_MAX {
            self.warnings.push(format!(
                "{what} flies at Mach {:.2}: √(M²−1)·r/L = {cone:.2} > {MACH_CONE_MAX}, the body is not well inside its Mach cone",
                c.mach_max
            ));
        }
        if let Some(t) = c.trim_deg {
            self.warnings.push(format!(
                "{what} trims at α_t = {t:.1}°: the estimate is about α_t = 0 and does not apply there (off by ~96 % at a fragment's 120° trim)"
            ));
        }
    }

    /// The estimate as a `[priors]` block of a fit configuration with relative σ `sigma_rel`:
    /// `CN.a1`, `Cm.a1`, `Cmqs.a0` (this tool's conventions).
    pub fn priors_toml(&self, sigma_rel: f64, source: &str) -> String {
        let c = &self.coefficients;
        let mut s = format!(
            "# Slender-body estimate of {} ({source}, rangefit estimate), σ = {:.0} % of each value.\n# Valid for {}.\n[priors]\n",
            self.name,
            100.0 * sigma_rel,
            VALIDITY
        );
        for (key, v) in [
            ("CN.a1", c.cn_alpha),
            ("Cm.a1", c.cm_alpha),
            ("Cmqs.a0", c.cmqs),
        ] {
            let sigma = sigma_rel * v.abs();
            if sigma > 0.0 {
                s.push_str(&format!(
                    "\"{key}\" = {{ value = {v:.6e}, sigma = {sigma:.6e} }}\n"
                ));
            }
        }
        s
    }
}

/// Read and estimate a geometry file; errors name the file and field.
pub fn load_estimate(path: &Path) -> Result<SlenderEstimate, crate::input::InputError> {
    let text = crate::input::error::read_text(path)?;
    let g: GeometryFile =
        toml::from_str(&text).map_err(|e| crate::input::InputError::toml(path, &text, &e))?;
    let stem = path
        .file_stem()
        .map(|s| {
            s.to_string_lossy()
                .trim_end_matches(".geometry")
                .to_string()
        })
        .unwrap_or_default();
    estimate(&g, &stem).map_err(|m| match m.split_once(": ") {
        Some((field, msg)) => crate::input::InputError::field(path, field, msg.to_string()),
        None => crate::input::InputError::field(path, "profile", m),
    })
}

//! Linear theory of the angular motion of a symmetric projectile (pure functions of coefficients,
//! body, air density, speed and spin).
//!
//! References: C. H. Murphy, *Free Flight Motion of Symmetric Missiles*, BRL Report 1216, 1963,
//! ch. 4; R. L. McCoy, *Modern Exterior Ballistics*, Schiffer, 1999, ch. 9–10 (eqs. 10.12–10.40).
//!
//! ## Mapping of McCoy's notation to ours (conventions.md §3)
//!
//! Let `ξ_b = (v + i w)/V` be the complex cross-flow angle in body-aligned, non-rolling axes
//! (`v`, `w` the body-axis air-relative velocity components). The project's nose-vs-velocity angle
//! `ξ = (ψ − χ) + i(θ − γ)` is `ξ = −conj(ξ_b)` (nose right of the velocity means `v < 0`, nose above
//! it means `w > 0`), so its modal frequencies are the negatives of the ones below.
//!
//! From our moment `q∞SD[C_m(0, c_z, −c_y) + C_np p̂ e_c + C_mqs(0, q̂, r̂)]`, `p̂ = pD/(2V)`, and
//! the transverse force `−q∞S C_N e_c`, the transverse momentum equations in non-rolling axes,
//! written in distance `s` (m) and linearised, give McCoy's eq. 10.12 in per-metre units,
//! `ξ_b'' + (H − iP)ξ_b' − (M + iPT)ξ_b = 0`, with
//!
//! - `P = I_xx p/(I_yy V)` (McCoy's `P = (I_x/I_y)(pD/V)` per calibre, divided by `D`);
//! - `M = ρSD C_mα/(2 I_yy)` (McCoy's `M = k_y⁻² (ρSD/2m) C_Mα` per calibre²; his `C_Mα` is our
//!   `C_mα`: positive is statically unstable in both);
//! - `H = ρS/(2m)(C_Nα − 2C_A) − ρSD² C_mqs/(4 I_yy)` (McCoy's `C_Lα − C_D` with `C_Lα = C_Nα − C_A`,
//!   `C_D = C_A` at small yaw; his `C_Mq + C_Mα̇` uses `qD/V`, so it is our `C_mqs/2`);
//! - `T = ρS/(2m)(C_Nα − C_A) + ρSD² C_npα/(4 I_xx)` (McCoy's `k_x⁻² C_Mpα` uses `pD/V`, so his
//!   `C_Mpα` is our `C_npα/2`, same sign).
//!
//! The solution is `ξ_b = K_F e^{(λ_F + iφ'_F)s} + K_S e^{(λ_S + iφ'_S)s}` (+ the yaw of repose),
//! `φ'_{F,S} = ½[P ± √(P² − 4M)]`, `λ_{F,S} = −½[H ∓ P(2T − H)/√(P² − 4M)]` (McCoy eqs. 10.29–10.30),
//! hence `φ'_F + φ'_S = P`, `φ'_F φ'_S = M`, `λ_F + λ_S = −H`. Gyroscopic stability factor
//! `S_g = P²/(4M)`, dynamic stability factor `S_d = 2T/H`; both arms damp when
//! `1/S_g < S_d(2 − S_d)` (McCoy eq. 10.40).

/// Linear aerodynamic coefficients at one Mach number (the small-yaw slopes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearCoefficients {
    /// Axial force at zero yaw `C_A0`.
    pub ca: f64,
    /// Normal-force slope `C_Nα`, per rad.
    pub cna: f64,
    /// Pitching-moment slope `C_mα`, per rad (our sign: < 0 statically stable).
    pub cma: f64,
    /// Pitch-damping sum `C_mqs` (qD/2V convention).
    pub cmqs: f64,
    /// Magnus-moment slope `C_npα`, per rad (pD/2V convention).
    pub cnpa: f64,
}

/// Body, air and flight quantities of the linear theory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFlight {
    /// Air density, kg/m³.
    pub density_kg_m3: f64,
    /// Reference area, m².
    pub area_m2: f64,
    /// Reference diameter, m.
    pub diameter_m: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Axial moment of inertia, kg m².
    pub ixx_kg_m2: f64,
    /// Transverse moment of inertia, kg m².
    pub iyy_kg_m2: f64,
    /// Flight speed, m/s.
    pub speed_m_s: f64,
    /// Spin rate, rad/s.
    pub spin_rad_s: f64,
}

impl LinearFlight {
    /// The body and air of a flight context, at `speed_m_s` and `spin_rad_s`.
    pub fn of(ctx: &super::eom::FlightContext, speed_m_s: f64, spin_rad_s: f64) -> Self {
        LinearFlight {
            density_kg_m3: ctx.density_kg_m3,
            area_m2: ctx.area_m2,
            diameter_m: ctx.diameter_m,
            mass_kg: ctx.mass_kg,
            ixx_kg_m2: ctx.inertia[0][0],
            iyy_kg_m2: ctx.inertia[1][1],
            speed_m_s,
            spin_rad_s,
        }
    }
}

/// McCoy's per-metre coefficients of the linearised equation (see the module page).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McCoyTerms {
    /// Gyroscopic term `P`, 1/m.
    pub p_per_m: f64,
    /// Static-moment term `M`, 1/m².
    pub m_per_m2: f64,
    /// Damping term `H`, 1/m.
    pub h_per_m: f64,
    /// Magnus term `T`, 1/m.
    pub t_per_m: f64,
}

/// McCoy's `P`, `M`, `H`, `T` (per metre) from coefficients and flight.
pub fn mccoy_terms(c: &LinearCoefficients, f: &LinearFlight) -> McCoyTerms {
    let rs = f.density_kg_m3 * f.area_m2;
    let d = f.diameter_m;
    McCoyTerms {
        p_per_m: f.ixx_kg_m2 * f.spin_rad_s / (f.iyy_kg_m2 * f.speed_m_s),
        m_per_m2: rs * d * c.cma / (2.0 * f.iyy_kg_m2),
        h_per_m: rs / (2.0 * f.mass_kg) * (c.cna - 2.0 * c.ca)
            - rs * d * d * c.cmqs / (4.0 * f.iyy_kg_m2),
        t_per_m: rs / (2.0 * f.mass_kg) * (c.cna - c.ca)
            + rs * d * d * c.cnpa / (4.0 * f.ixx_kg_m2),
    }
}

/// One modal arm of the angular motion, in `ξ_b` (McCoy's sign; see the module page).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    /// Turning rate `φ'`, rad/m.
    pub frequency_rad_m: f64,
    /// Damping exponent `λ`, 1/m (< 0 damped).
    pub damping_per_m: f64,
}

/// The two arms and the stability factors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modes {
    /// Fast (nutation) arm.
    pub fast: Arm,
    /// Slow (precession) arm.
    pub slow: Arm,
    /// Gyroscopic stability factor `S_g = P²/(4M)` (negative for a statically stable body).
    pub gyroscopic_sg: f64,
    /// Dynamic stability factor `S_d = 2T/H`.
    pub dynamic_sd: f64,
    /// Whether `P² > 4M` (real, distinct frequencies: gyroscopically stable or statically stable).
    pub gyroscopically_stable: bool,
}

/// Modal frequencies and dampings (McCoy eqs. 10.29–10.30, 10.38–10.40), from the exact roots of
/// the characteristic equation `z² + (H − iP)z − (M + iPT) = 0`, `z = λ + iφ'`. The roots are
/// ordered fast (larger |φ'|) first. For a gyroscopically unstable body (`P² < 4M`) the two roots
/// share a frequency and one arm grows.
pub fn modes(t: &McCoyTerms) -> Modes {
    use nalgebra::Complex;
    let b = Complex::new(t.h_per_m, -t.p_per_m);
    let c = Complex::new(-t.m_per_m2, -t.p_per_m * t.t_per_m);
    let disc = (b * b - 4.0 * c).sqrt();
    let z1 = 0.5 * (-b + disc);
    let z2 = 0.5 * (-b - disc);
    let (f, s) = if z1.im.abs() >= z2.im.abs() {
        (z1, z2)
    } else {
        (z2, z1)
    };
    let gyroscopic_sg = t.p_per_m * t.p_per_m / (4.0 * t.m_per_m2);
    Modes {
        fast: Arm {
            frequency_rad_m: f.im,
            damping_per_m: f.re,
        },
        slow: Arm {
            frequency_rad_m: s.im,
            damping_per_m: s.re,
        },
        gyroscopic_sg,
        dynamic_sd: 2.0 * t.t_per_m / t.h_per_m,
        gyroscopically_stable: t.p_per_m * t.p_per_m > 4.0 * t.m_per_m2,
    }
}

/// McCoy's stability condition `1/S_g < S_d(2 − S_d)` (eq. 10.40).
pub fn stability_condition_met(sg: f64, sd: f64) -> bool {
    1.0 / sg < sd * (2.0 - sd)
}

/// Planar (non-spinning) damping exponent of the pitch oscillation, 1/m: `λ = −H/2` (both arms
/// equal when `P = 0`, Murphy 1963 ch. 4), and its frequency `√(−M)` (rad/m, NaN when `M > 0`).
pub fn planar(t: &McCoyTerms) -> Arm {
    Arm {
        frequency_rad_m: (-t.m_per_m2).sqrt(),
        damping_per_m: -0.5 * t.h_per_m,
    }
}

/// Inverse relations for the start (McCoy eqs. 10.29–10.30 solved for the coefficients):
/// given the arms (in `ξ_b`), the known spin term `P` and `C_Nα`, `C_A`, return
/// `(C_mα, C_mqs, C_npα)` from `M = φ'_F φ'_S`, `H = −(λ_F + λ_S)`,
/// `T = ½[H + (λ_F − λ_S)(φ'_F − φ'_S)/P]`.
pub fn coefficients_from_arms(
    fast: Arm,
    slow: Arm,
    cna: f64,
    ca: f64,
    f: &LinearFlight,
) -> (f64, f64, f64) {
    let rs = f.density_kg_m3 * f.area_m2;
    let d = f.diameter_m;
    let p = f.ixx_kg_m2 * f.spin_rad_s / (f.iyy_kg_m2 * f.speed_m_s);
    let m = fast.frequency_rad_m * slow.frequency_rad_m;
    let h = -(fast.damping_per_m + slow.damping_per_m);
    let cma = 2.0 * f.iyy_kg_m2 * m / (rs * d);
    let cmqs = 4.0 * f.iyy_kg_m2 / (rs * d * d) * (rs / (2.0 * f.mass_kg) * (cna - 2.0 * ca) - h);
    let cnpa = if p.abs() > 0.0 {
        let t = 0.5
            * (h + (fast.damping_per_m - slow.damping_per_m)
                * (fast.frequency_rad_m - slow.frequency_rad_m)
                / p);
        (t - rs / (2.0 * f.mass_kg) * (cna - ca)) * 4.0 * f.ixx_kg_m2 / (rs * d * d)
    } else {
        0.0
    };
    (cma, cmqs, cnpa)
}

/// Shortest twist accepted, calibres per turn: guns are rifled at 15–50 calibres per turn
/// (McCoy 1999, ch. 11); one calibre per turn would spin a shell at `pD/V = 2π`, far beyond any
/// that flies.
pub const MIN_TWIST_CALIBRES: f64 = 1.0;

/// A twist as written: finite and at least [`MIN_TWIST_CALIBRES`] in magnitude (negative: a
/// left-hand twist).
pub fn check_twist(n: f64) -> Result<f64, String> {
    match n.is_finite() && n.abs() >= MIN_TWIST_CALIBRES {
        true => Ok(n),
        false => Err(format!(
            "initial.twist_calibres: {n} calibres per turn; must be finite and at least {MIN_TWIST_CALIBRES} in magnitude (negative for a left-hand twist)"
        )),
    }
}

/// The spin a twist of `n` calibres per turn gives at speed `v` (m/s) for reference diameter
/// `d` (m): `p = 2πV/(nD)`, rad/s (one turn per `nD` of travel).
pub fn twist_spin_rad_s(n: f64, v_m_s: f64, d_m: f64) -> f64 {
    2.0 * std::f64::consts::PI * v_m_s / (n * d_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shell() -> (LinearCoefficients, LinearFlight) {
        (
            LinearCoefficients {
                ca: 0.32,
                cna: 2.9,
                cma: 2.2,
                cmqs: -8.0,
                cnpa: 0.4,
            },
            LinearFlight {
                density_kg_m3: 1.2041,
                area_m2: std::f64::consts::PI * 1e-4,
                diameter_m: 0.02,
                mass_kg: 0.102,
                ixx_kg_m2: 5e-6,
                iyy_kg_m2: 3e-5,
                speed_m_s: 840.0,
                spin_rad_s: 10_700.0,
            },
        )
    }

    /// Round-trip tolerance: the exact roots differ from McCoy's first-order λ formulas by terms of
    /// order `(H, T)²/P` (here ~1e-3 relative); the frequencies' sum and product are exact up to
    /// `H·T`-order corrections.
    const ROUND_TRIP_REL: f64 = 2e-2;

    #[test]
    fn sums_and_products_and_inverse() {
        let (c, f) = shell();
        let t = mccoy_terms(&c, &f);
        let m = modes(&t);
        assert!((m.fast.frequency_rad_m + m.slow.frequency_rad_m - t.p_per_m).abs() < 1e-9);
        assert!((m.fast.damping_per_m + m.slow.damping_per_m + t.h_per_m).abs() < 1e-9);
        assert!(m.gyroscopic_sg > 3.0 && m.gyroscopic_sg < 5.0);
        let (cma, cmqs, cnpa) = coefficients_from_arms(m.fast, m.slow, c.cna, c.ca, &f);
        assert!(((cma - c.cma) / c.cma).abs() < ROUND_TRIP_REL, "{cma}");
        assert!(((cmqs - c.cmqs) / c.cmqs).abs() < ROUND_TRIP_REL, "{cmqs}");
        assert!(((cnpa - c.cnpa) / c.cnpa).abs() < ROUND_TRIP_REL, "{cnpa}");
    }
}

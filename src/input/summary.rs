//! The text summary of a loaded shot printed by `rangefit check`.
//!
//! The speed comes from least-squares fits of the measured `x(t)`: a straight line over all rows
//! (mean speed) and over each half (the change between halves shows the deceleration), and, with
//! three or more rows, a parabola `x = a + bτ + cτ²` (τ = t − mean t) whose slope `b + 2cτ` gives
//! the speed at the first and last station. Mach is `V/a` and the Reynolds number `ρVD/μ` is based
//! on the model diameter, with the shot's air (conventions.md §2).

use super::{Channel, Shot};
use std::fmt::Write as _;

/// A short multi-line summary of a shot: ids and files, stations used and missing, missing cells per
/// channel, time span, speed (mean, per half, start and end), Mach and Reynolds number, warnings.
/// Quantities that need more rows than the shot has are printed as `n/a`.
pub fn check_summary(shot: &Shot) -> String {
    let mut s = String::new();
    // Writing to a String cannot fail; the results are ignored on purpose.
    let _ = write_summary(&mut s, shot);
    s
}

fn write_summary(s: &mut String, shot: &Shot) -> std::fmt::Result {
    let f = &shot.facility;
    writeln!(
        s,
        "shot {} ({}), table {}",
        shot.id,
        shot.path.display(),
        shot.table_path.display()
    )?;
    writeln!(
        s,
        "facility {}: {} stations ({})",
        f.name,
        f.stations.len(),
        f.path().display()
    )?;

    rows_lines(s, shot)?;
    speed_lines(s, shot)?;
    writeln!(s, "{}", attitude_line(shot))?;

    if shot.warnings.is_empty() {
        writeln!(s, "warnings: none")?;
    } else {
        writeln!(s, "warnings: {}", shot.warnings.len())?;
        for w in &shot.warnings {
            writeln!(s, "  {w}")?;
        }
    }
    Ok(())
}

/// The rows against the facility's stations, the missing cells per channel, the time span.
fn rows_lines(s: &mut String, shot: &Shot) -> std::fmt::Result {
    let f = &shot.facility;
    let known = shot
        .observations
        .iter()
        .filter(|o| f.station(&o.station).is_some())
        .count();
    let unused: Vec<&str> = f
        .stations
        .iter()
        .filter(|st| !shot.observations.iter().any(|o| o.station == st.id))
        .map(|st| st.id.as_str())
        .collect();
    writeln!(
        s,
        "rows: {} ({} at stations of the facility); facility stations without a row: {}",
        shot.observations.len(),
        known,
        if unused.is_empty() {
            "none".to_string()
        } else {
            unused.join(", ")
        }
    )?;

    let n = shot.observations.len();
    let missing: Vec<String> = Channel::ALL
        .iter()
        .map(|&c| {
            let m = n - shot.count(c);
            if m == n && n > 0 {
                format!("{} {m} (not measured)", c.column())
            } else {
                format!("{} {m}", c.column())
            }
        })
        .collect();
    writeln!(s, "missing cells: {}", missing.join(", "))?;

    match (shot.observations.first(), shot.observations.last()) {
        (Some(a), Some(b)) => writeln!(
            s,
            "time: {} s to {} s, duration {} s",
            a.t_s,
            b.t_s,
            sig6(b.t_s - a.t_s)
        )?,
        _ => writeln!(s, "time: n/a (no rows)")?,
    }
    Ok(())
}

/// The speed from x(t) (line and cubic fits), the air, and the Mach and Reynolds numbers.
fn speed_lines(s: &mut String, shot: &Shot) -> std::fmt::Result {
    let pts: Vec<(f64, f64)> = shot
        .observations
        .iter()
        .filter_map(|o| o.get(Channel::X).map(|x| (o.t_s, x)))
        .collect();
    let half = pts.len() / 2;
    let v_mean = line_slope(&pts);
    let v_first = pts.get(..half).and_then(line_slope);
    let v_last = pts.get(half..).and_then(line_slope);
    let quad = quadratic_speeds(&pts);
    let (v_start, v_end, decel) = match quad {
        Some((a, b, d)) => (Some(a), Some(b), Some(d)),
        None => (None, None, None),
    };
    writeln!(
        s,
        "speed from x(t), line fit: mean {}; first half {}, last half {}",
        fmt(v_mean, 1, " m/s"),
        fmt(v_first, 1, " m/s"),
        fmt(v_last, 1, " m/s")
    )?;
    writeln!(
        s,
        "speed from x(t), cubic fit: start {}, end {}, mean deceleration {}",
        fmt(v_start, 1, " m/s"),
        fmt(v_end, 1, " m/s"),
        fmt(decel, 1, " m/s²")
    )?;

    let air = shot.atmosphere.properties();
    let mach = |v: Option<f64>| v.map(|v| v / air.speed_of_sound_m_s);
    let reynolds = |v: Option<f64>| {
        v.map(|v| air.density_kg_m3 * v * shot.body.diameter_m / air.viscosity_pa_s)
    };
    writeln!(
        s,
        "air: {} Pa, {} K, ρ = {:.4} kg/m³, a = {:.2} m/s, μ = {:.4e} Pa s",
        shot.atmosphere.pressure_pa,
        shot.atmosphere.temperature_k,
        air.density_kg_m3,
        air.speed_of_sound_m_s,
        air.viscosity_pa_s
    )?;
    writeln!(
        s,
        "Mach: mean {}, start {}, end {}",
        fmt(mach(v_mean), 3, ""),
        fmt(mach(v_start), 3, ""),
        fmt(mach(v_end), 3, "")
    )?;
    writeln!(
        s,
        "Reynolds number (diameter {} m): mean {}, start {}, end {}",
        shot.body.diameter_m,
        fmt_e(reynolds(v_mean)),
        fmt_e(reynolds(v_start)),
        fmt_e(reynolds(v_end))
    )?;
    Ok(())
}

/// The Z-Y-X branch the table writes its attitude in, and the measured total angle of attack:
/// the angle between the nose `(cos θ cos ψ, cos θ sin ψ, −sin θ)` and the mean velocity of the
/// track (the line-fit slopes of x, y, z against t; conventions.md §1–2), over the rows with
/// pitch and yaw.
fn attitude_line(shot: &Shot) -> String {
    let obs = &shot.observations;
    let with_pitch = obs.iter().filter(|o| o.get(Channel::Pitch).is_some());
    let alternate = with_pitch.clone().filter(|o| o.alternate_branch).count();
    let branch = match (with_pitch.count(), alternate) {
        (0, _) => "no pitch measured".to_string(),
        (_, 0) => "principal Z-Y-X branch (|pitch| ≤ 90°)".to_string(),
        (n, a) if a == n => "the other Z-Y-X branch (|pitch| > 90°, yaw and roll turned by 180°; read as the same rotations)".to_string(),
        (n, a) => format!("both Z-Y-X branches ({a} of {n} rows with |pitch| > 90°; read as the same rotations)"),
    };
    let slope = |c: Channel| {
        let pts: Vec<(f64, f64)> = obs
            .iter()
            .filter_map(|o| o.get(c).map(|v| (o.t_s, v)))
            .collect();
        line_slope(&pts)
    };
    let alpha = match (slope(Channel::X), slope(Channel::Y), slope(Channel::Z)) {
        (Some(vx), Some(vy), Some(vz)) => {
            let v = (vx * vx + vy * vy + vz * vz).sqrt();
            let range = obs
                .iter()
                .filter_map(|o| {
                    let (theta, psi) = (o.get(Channel::Pitch)?, o.get(Channel::Yaw)?);
                    let n = [
                        theta.cos() * psi.cos(),
                        theta.cos() * psi.sin(),
                        -theta.sin(),
                    ];
                    let c = (n[0] * vx + n[1] * vy + n[2] * vz) / v;
                    Some(c.clamp(-1.0, 1.0).acos().to_degrees())
                })
                .fold(None, |r: Option<(f64, f64)>, a| match r {
                    None => Some((a, a)),
                    Some((lo, hi)) => Some((lo.min(a), hi.max(a))),
                });
            match range {
                Some((lo, hi)) if v > 0.0 => format!("{lo:.1}–{hi:.1}°"),
                _ => "n/a".to_string(),
            }
        }
        _ => "n/a".to_string(),
    };
    format!("attitude: {branch}; measured α_t {alpha} (body axis to the track's mean velocity)")
}

/// `v` with `decimals` decimals and its unit, or `n/a`.
fn fmt(v: Option<f64>, decimals: usize, unit: &str) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.decimals$}{unit}"),
        _ => "n/a".to_string(),
    }
}

/// `v` to six significant digits, trailing zeros dropped.
fn sig6(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor();
    let decimals = if magnitude >= 5.0 {
        0
    } else {
        (5.0 - magnitude) as usize
    };
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn fmt_e(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.3e}"),
        _ => "n/a".to_string(),
    }
}

/// Slope of the least-squares line through `(t, x)`; `None` with fewer than two distinct times.
fn line_slope(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let tm = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let xm = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let stt: f64 = pts.iter().map(|p| (p.0 - tm).powi(2)).sum();
    let stx: f64 = pts.iter().map(|p| (p.0 - tm) * (p.1 - xm)).sum();
    (stt > 0.0).then(|| stx / stt).filter(|v| v.is_finite())
}

/// Speeds at the first and last point, and the mean deceleration between them, from the
/// least-squares cubic through `(t, x)` (a parabola with three points; the same polynomial the fit's
/// automatic start uses: a strongly decelerating shot is not a parabola). `None` with fewer than
/// three points or a singular fit.
fn quadratic_speeds(pts: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    if pts.len() < 3 {
        return None;
    }
    let (t0, t1) = (pts.first()?.0, pts.last()?.0);
    let t: Vec<f64> = pts.iter().map(|p| p.0 - t0).collect();
    let x: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let c = crate::numeric::polyfit(&t, &x, (pts.len() - 1).min(3))?;
    let speed = |tt: f64| {
        c.iter()
            .enumerate()
            .skip(1)
            .map(|(i, v)| v * i as f64 * tt.powi(i as i32 - 1))
            .sum::<f64>()
    };
    let (v0, v1) = (speed(0.0), speed(t1 - t0));
    let decel = if t1 > t0 {
        (v0 - v1) / (t1 - t0)
    } else {
        f64::NAN
    };
    (v0.is_finite() && v1.is_finite() && decel.is_finite()).then_some((v0, v1, decel))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_recover_a_decelerating_flight() {
        // x = 1000 t − 250 t² ⇒ V(0) = 1000, V(0.4) = 800, deceleration 500 m/s².
        let pts: Vec<(f64, f64)> = (0..=8)
            .map(|i| 0.05 * f64::from(i))
            .map(|t| (t, 1000.0 * t - 250.0 * t * t))
            .collect();
        let (v0, v1, d) = quadratic_speeds(&pts).unwrap();
        assert!(
            (v0 - 1000.0).abs() < 1e-6 && (v1 - 800.0).abs() < 1e-6 && (d - 500.0).abs() < 1e-6
        );
        assert!((line_slope(&pts).unwrap() - 900.0).abs() < 1e-6);
        assert_eq!(line_slope(&pts[..1]), None);
        assert_eq!(quadratic_speeds(&pts[..2]), None);
    }
}

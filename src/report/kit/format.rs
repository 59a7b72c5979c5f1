//! Number, date and name formats shared by every report: estimates rounded to their σ, six
//! significant digits, ranges, UTC dates and the names of the aerodynamic coefficients.

use crate::physics::Coefficient;

/// Format a value with its 1σ: σ to two significant digits, the value to the same decimal place;
/// without σ, six significant digits. Scientific notation when the value is below 1e-4 or from
/// 1e6 in magnitude, or would need more than 8 decimals. ASCII minus, so the numbers copy into
/// other tools.
pub fn format_estimate(value: f64, sigma: Option<f64>) -> (String, String) {
    if !value.is_finite() {
        return (
            format!("{value}"),
            sigma.map_or(String::new(), |s| format!("{s}")),
        );
    }
    match sigma {
        Some(s) if s.is_finite() && s > 0.0 => {
            let ms = s.log10().floor() as i32;
            let decimals = (1 - ms).max(0) as usize;
            let out_of_range = value != 0.0 && (value.abs() < 1e-4 || value.abs() >= 1e6);
            if out_of_range || decimals > 8 {
                // Mantissa digits of the value so that σ keeps two significant digits.
                let mv = if value == 0.0 {
                    ms
                } else {
                    value.abs().log10().floor() as i32
                };
                let digits = (mv - ms + 1).clamp(1, 12) as usize;
                (format!("{value:.digits$e}"), format!("{s:.1e}"))
            } else {
                (format!("{value:.decimals$}"), format!("{s:.decimals$}"))
            }
        }
        _ => (format_number(value), String::new()),
    }
}

/// Six significant digits (scientific below 1e-4 and from 1e6 in magnitude), trailing zeros kept
/// off.
pub fn format_number(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v != 0.0 && (v.abs() < 1e-4 || v.abs() >= 1e6) {
        return format!("{v:.5e}");
    }
    let mag = if v == 0.0 {
        0
    } else {
        v.abs().log10().floor() as i32
    };
    let decimals = (5 - mag).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A value with `digits` significant digits and a unit.
pub fn significant(v: f64, digits: usize, unit: &str) -> String {
    let mag = if v == 0.0 {
        0
    } else {
        v.abs().log10().floor() as i32
    };
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$} {unit}")
}

/// A residual rms to three significant digits, or "not measured".
pub fn optional_unit(v: Option<f64>, unit: &str) -> String {
    v.map_or("not measured".into(), |v| {
        let mag = if v > 0.0 { v.log10().floor() as i32 } else { 0 };
        let decimals = (2 - mag).max(0) as usize;
        format!("{v:.decimals$} {unit}")
    })
}

/// `a to b` with `decimals` decimals.
pub fn range_to(r: [f64; 2], decimals: usize) -> String {
    format!("{:.decimals$} to {:.decimals$}", r[0], r[1])
}

/// `a–b` with `decimals` decimals, or an en dash when there is no range (table cells).
pub fn range_dash(r: Option<[f64; 2]>, decimals: usize) -> String {
    r.map_or("\u{2013}".into(), |[a, b]| {
        format!("{a:.decimals$}\u{2013}{b:.decimals$}")
    })
}

/// A database cell: the value to the σ's second significant digit, at most 4 decimals.
pub fn value_to_sigma(v: f64, s: Option<f64>) -> String {
    match s {
        Some(s) if s > 0.0 && s.is_finite() => {
            let dec = ((1 - s.log10().floor() as i32).max(2) as usize).min(4);
            format!("{v:.dec$}")
        }
        _ => format!("{v:.4}"),
    }
}

/// Ids as a short list: runs of three or more consecutive numbered ids with one prefix and digit
/// count (`C-01`, `C-02`, `C-03`) become `C-01…C-03`; other ids are listed; `, ` between items.
pub fn id_list(ids: &[String]) -> String {
    // (prefix, digits) of an id ending in digits.
    let split = |id: &str| -> Option<(String, String)> {
        let digits: String = id
            .chars()
            .rev()
            .take_while(char::is_ascii_digit)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        if digits.is_empty() || digits.len() > 18 {
            return None;
        }
        Some((id[..id.len() - digits.len()].to_string(), digits))
    };
    let next_of = |a: &str, b: &str| -> bool {
        match (split(a), split(b)) {
            (Some((pa, da)), Some((pb, db))) => {
                pa == pb
                    && da.len() == db.len()
                    && da.parse::<u64>().ok().map(|n| n + 1) == db.parse::<u64>().ok()
            }
            _ => false,
        }
    };
    let mut items = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && next_of(&ids[j], &ids[j + 1]) {
            j += 1;
        }
        if j - i >= 2 {
            items.push(format!("{}\u{2026}{}", ids[i], ids[j]));
        } else {
            items.extend(ids[i..=j].iter().cloned());
        }
        i = j + 1;
    }
    items.join(", ")
}

/// Superscript digits of `n` (`12` → `¹²`).
pub fn superscript(n: u32) -> String {
    const D: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    n.to_string()
        .chars()
        .map(|c| D[c.to_digit(10).unwrap_or(0) as usize])
        .collect()
}

/// How a coefficient's symbol is written in a heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Symbol {
    /// As in the model's term names: `Cm`, `Cmqs` (figure panels).
    Plain,
    /// With a subscript underscore: `C_m`, `C_mqs` (text pages).
    Subscript,
}

/// A coefficient's symbol and meaning, e.g. `Cm: pitching moment`; the plain form spells out the
/// pitch-damping sum.
pub fn coefficient_name(c: Coefficient, symbol: Symbol) -> String {
    let meaning = match (c, symbol) {
        (Coefficient::CA, _) => "axial force",
        (Coefficient::CN, _) => "normal force",
        (Coefficient::Cm, _) => "pitching moment",
        (Coefficient::Cmqs, Symbol::Plain) => "pitch-damping sum Cmq + Cm\u{3b1}dot",
        (Coefficient::Cmqs, Symbol::Subscript) => "pitch-damping sum",
        (Coefficient::Clp, _) => "roll damping",
        (Coefficient::Cl0, _) => "roll-driving moment",
        (Coefficient::Cnp, _) => "Magnus moment",
    };
    let plain = c.to_string();
    let sym = match symbol {
        Symbol::Plain => plain,
        Symbol::Subscript => format!("{}_{}", &plain[..1], &plain[1..]),
    };
    format!("{sym}: {meaning}")
}

/// Current UTC time as `[year, month, day, hour, minute, second]`; `SOURCE_DATE_EPOCH` (seconds)
/// overrides the clock for reproducible output.
pub fn utc_now() -> [u16; 6] {
    let secs = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<i64>().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs() as i64)
        });
    civil_from_unix(secs)
}

/// `[year, month, day, hour, minute, second]` (UTC) of a Unix time in seconds.
pub fn civil_from_unix(secs: i64) -> [u16; 6] {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant, "chrono-compatible low-level date
    // algorithms", days_from_civil inverse).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    [
        year as u16,
        month as u16,
        day as u16,
        (rem / 3600) as u16,
        (rem % 3600 / 60) as u16,
        (rem % 60) as u16,
    ]
}

/// `YYYY-MM-DD hh:mm:ss UTC`.
pub fn date_string(t: [u16; 6]) -> String {
    format!(
        "{:04}-{:02}-{:02} {:02}:{:02}:{:02} UTC",
        t[0], t[1], t[2], t[3], t[4], t[5]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_round_to_sigma() {
        assert_eq!(
            format_estimate(-0.120134, Some(0.00123)),
            ("-0.1201".to_string(), "0.0012".to_string())
        );
        assert_eq!(
            format_estimate(-8.03, Some(0.31)),
            ("-8.03".to_string(), "0.31".to_string())
        );
        assert_eq!(
            format_estimate(1.5, None),
            ("1.5".to_string(), String::new())
        );
        let (v, s) = format_estimate(2.1e-6, Some(3.3e-8));
        assert_eq!((v.as_str(), s.as_str()), ("2.100e-6", "3.3e-8"));
        // A normal value with a small σ stays in fixed notation.
        assert_eq!(
            format_estimate(0.0104113, Some(1.04e-5)),
            ("0.010411".to_string(), "0.000010".to_string())
        );
        assert_eq!(format_number(101325.0), "101325");
    }

    #[test]
    fn significant_digits() {
        assert_eq!(significant(0.41234, 3, "mm"), "0.412 mm");
        assert_eq!(significant(12.3456, 3, "deg"), "12.3 deg");
    }

    #[test]
    fn coefficient_names() {
        assert_eq!(
            coefficient_name(Coefficient::Cm, Symbol::Plain),
            "Cm: pitching moment"
        );
        assert_eq!(
            coefficient_name(Coefficient::Cmqs, Symbol::Subscript),
            "C_mqs: pitch-damping sum"
        );
        assert_eq!(superscript(12), "\u{b9}\u{b2}");
    }

    #[test]
    fn id_lists_abbreviate_runs() {
        let ids = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let all: Vec<String> = (1..=12).map(|k| format!("C-{k:02}")).collect();
        assert_eq!(id_list(&all), "C-01\u{2026}C-12");
        assert_eq!(id_list(&ids(&["C-10", "C-12"])), "C-10, C-12");
        assert_eq!(
            id_list(&ids(&["C-01", "C-02", "C-04", "C-05", "C-06", "X"])),
            "C-01, C-02, C-04\u{2026}C-06, X"
        );
        // Digit counts must agree: C-9, C-10 are not a run of one format.
        assert_eq!(id_list(&ids(&["C-8", "C-9", "C-10"])), "C-8, C-9, C-10");
    }

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_unix(951_782_400), [2000, 2, 29, 0, 0, 0]);
        assert_eq!(civil_from_unix(1_700_000_000), [2023, 11, 14, 22, 13, 20]);
        assert_eq!(civil_from_unix(0), [1970, 1, 1, 0, 0, 0]);
    }
}

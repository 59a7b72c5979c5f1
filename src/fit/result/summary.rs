//! Text summaries and the per-station residual table of a fit.

use crate::fit::result::{FitResult, Stability, Trim, ValueSigma};
use crate::input::Channel;
use std::fmt::Write;

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map(|x| format!("{x:.prec$}"))
        .unwrap_or_else(|| "—".into())
}

/// Significant-digit formatting that keeps small and large numbers readable.
pub fn fmt_sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = (5 - a.log10().floor() as i32).clamp(0, 8) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.4e}")
    }
}

/// A readable multi-line summary of a fit (what `rangefit fit` prints).
pub fn summary_text(f: &FitResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}  ({}, {} stations)  {}",
        f.shot,
        f.facility,
        f.stations.len(),
        f.message
    );
    if f.prior_test.is_some() {
        let chi2_priors: f64 = f
            .priors
            .iter()
            .map(|q| ((q.posterior - q.value) / q.sigma).powi(2))
            .sum();
        let _ = writeln!(
            s,
            "  χ² = {:.2} for N = {} residuals ({} of them priors, χ² {:.2}), n = {} free → χ²_ν of the stations = {:.3};  M_ref = {:.2};  {:.3} s",
            f.chi2, f.n_residuals, f.priors.len(), chi2_priors, f.n_free, f.reduced_chi2, f.mach_ref, f.elapsed_s
        );
    } else {
        let _ = writeln!(
            s,
            "  χ² = {:.2} for N = {} residuals, n = {} free → χ²_ν = {:.3};  M_ref = {:.2};  {:.3} s",
            f.chi2, f.n_residuals, f.n_free, f.reduced_chi2, f.mach_ref, f.elapsed_s
        );
    }
    let _ = writeln!(
        s,
        "  Mach {:.3}–{:.3}   Re_D {:.3e}–{:.3e}   α_t {:.2}–{:.2}°",
        f.mach_range[0],
        f.mach_range[1],
        f.reynolds_range[0],
        f.reynolds_range[1],
        f.alpha_t_range_deg[0],
        f.alpha_t_range_deg[1]
    );
    if let Some(c) = f.start.candidates.get(f.start.winner) {
        let _ = writeln!(
            s,
            "  start: {} (candidate {} of {})",
            c.label,
            f.start.winner + 1,
            f.start.candidates.len()
        );
    }
    if let Some(spin) = &f.start.spin {
        let _ = writeln!(s, "  {}", spin.text());
    }
    let _ = writeln!(
        s,
        "\n  {:<12} {:>14} {:>12} {:>12}   {:<30}",
        "term", "value", "σ", "σ (CRB)", "95 % interval"
    );
    for c in &f.coefficients {
        let note = if c.fixed {
            "held".to_string()
        } else if c.at_bound {
            "at bound".to_string()
        } else {
            c.ci95
                .map(|[a, b]| format!("[{}, {}]", fmt_sig(a), fmt_sig(b)))
                .unwrap_or_default()
        };
        let _ = writeln!(
            s,
            "  {:<12} {:>14} {:>12} {:>12}   {note}",
            c.key,
            fmt_sig(c.value),
            c.sigma.map(fmt_sig).unwrap_or_else(|| "—".into()),
            c.sigma_crb.map(fmt_sig).unwrap_or_else(|| "—".into())
        );
    }
    prior_text(&mut s, f);
    let _ = writeln!(s, "\n  initial state at t = {:.6} s", f.initial_state.t_s);
    for v in &f.initial_state.values {
        let _ = writeln!(
            s,
            "  {:<12} {:>14} {:>12}{}",
            v.name,
            fmt_sig(v.value),
            v.sigma.map(fmt_sig).unwrap_or_else(|| "—".into()),
            if v.fixed { "   held" } else { "" }
        );
    }
    let r = &f.residual_rms;
    let _ = writeln!(
        s,
        "\n  residual RMS: x {} mm, y {} mm, z {} mm, pitch {}°, yaw {}°, roll {}°",
        opt(r.x_mm, 3),
        opt(r.y_mm, 3),
        opt(r.z_mm, 3),
        opt(r.pitch_deg, 4),
        opt(r.yaw_deg, 4),
        opt(r.roll_deg, 4)
    );
    if let Some(st) = &f.stability {
        stability_text(&mut s, st);
    }
    trim_text(&mut s, &f.trim);
    extra_sections(&mut s, f);
    if !f.flags.is_empty() {
        let _ = writeln!(s, "  flags:");
        for fl in &f.flags {
            let _ = writeln!(s, "  - [{}] {}", fl.kind, fl.message);
        }
    }
    s
}

/// The priors and what the fit made of them (nothing without priors): per term the σ of the data
/// alone beside the posterior's, per prior its value, the fit's, the data's share and its
/// normalised residual, then the conflict test.
pub fn prior_text(s: &mut String, f: &FitResult) {
    let Some(test) = &f.prior_test else {
        return;
    };
    let dash = |v: Option<f64>| v.map(fmt_sig).unwrap_or_else(|| "—".into());
    let _ = writeln!(
        s,
        "\n  what the data give beside the priors: σ of the data alone, σ with the priors"
    );
    for c in f.coefficients.iter().filter(|c| c.sigma.is_some()) {
        let _ = writeln!(
            s,
            "  {:<12} {:>12} {:>12}",
            c.key,
            dash(c.sigma_data),
            dash(c.sigma)
        );
    }
    let _ = writeln!(
        s,
        "\n  {:<26} {:<22} {:>22} {:>22} {:>11} {:>6} {:>6}",
        "prior", "source", "prior ± σ", "fit ± σ", "σ data", "share", "z"
    );
    for q in &f.priors {
        let _ = writeln!(
            s,
            "  {:<26} {:<22} {:>22} {:>22} {:>11} {:>6} {:>6}",
            q.name,
            q.source,
            format!("{} ± {}", fmt_sig(q.value), fmt_sig(q.sigma)),
            format!("{} ± {}", fmt_sig(q.posterior), dash(q.sigma_posterior)),
            dash(q.sigma_data),
            q.data_share.map_or("—".into(), |v| format!("{v:.2}")),
            q.z.map_or("—".into(), |v| format!("{v:+.2}")),
        );
    }
    let _ = writeln!(
        s,
        "  prior–data conflict test: χ² = {:.2} on {} direction{}, p = {:.3} ({} below {})",
        test.chi2,
        test.dof,
        if test.dof == 1 { "" } else { "s" },
        test.p_value,
        if test.p_value < test.threshold {
            "CONFLICT:"
        } else {
            "consistent; flagged"
        },
        test.threshold
    );
}

fn vs(v: &Option<ValueSigma>) -> String {
    match v {
        Some(ValueSigma {
            value,
            sigma: Some(sg),
        }) => format!("{} ± {}", fmt_sig(*value), fmt_sig(*sg)),
        Some(ValueSigma { value, sigma: None }) => fmt_sig(*value),
        None => "—".into(),
    }
}

/// The trims of the fitted `C_m` in (0°, 180°) as text lines (nothing for a nose-first body).
pub fn trim_text(s: &mut String, trims: &[Trim]) {
    let Some(first) = trims.first() else {
        return;
    };
    let _ = writeln!(
        s,
        "\n  trims of C_m(α_t) in (0°, 180°) at Mach {:.3} (linear theory about each):",
        first.mach
    );
    for t in trims {
        let val = |v: f64, sg: Option<f64>| ValueSigma {
            value: v,
            sigma: sg,
        };
        let _ = writeln!(
            s,
            "  α_eq {}°  C_mα {} /rad  C_mqs {}  k = ωD/2V {}  {}{}",
            vs(&Some(val(t.alpha_eq_deg, t.sigma_deg))),
            vs(&Some(val(t.cm_alpha, t.cm_alpha_sigma))),
            vs(&Some(val(t.cmqs, t.cmqs_sigma))),
            t.reduced_frequency.map_or("—".into(), fmt_sig),
            if t.stable { "stable" } else { "unstable" },
            if t.extrapolated {
                ", outside the fitted α_t range (extrapolated)"
            } else {
                ""
            }
        );
    }
}

/// The stability block (linear theory at the mean Mach number) as text lines.
pub fn stability_text(s: &mut String, st: &Stability) {
    let _ = writeln!(
        s,
        "\n  stability (linear theory) at Mach {:.3}, V = {:.1} m/s, p = {:.1} rad/s: {}",
        st.mach, st.speed_m_s, st.spin_rad_s, st.message
    );
    if st.spinning {
        let _ = writeln!(
            s,
            "  S_g {}   S_d {}   condition 1/S_g < S_d(2 − S_d): {}",
            vs(&st.gyroscopic_sg),
            vs(&st.dynamic_sd),
            match st.condition_met {
                Some(true) => "met",
                Some(false) => "NOT met",
                None => "—",
            }
        );
        let _ = writeln!(
            s,
            "  fast arm: {} rad/m, damping {} /m ({} /calibre)",
            vs(&st.fast_frequency_rad_m),
            vs(&st.fast_damping_per_m),
            vs(&st.fast_damping_per_calibre)
        );
        let _ = writeln!(
            s,
            "  slow arm: {} rad/m, damping {} /m ({} /calibre)",
            vs(&st.slow_frequency_rad_m),
            vs(&st.slow_damping_per_m),
            vs(&st.slow_damping_per_calibre)
        );
    } else {
        let _ = writeln!(
            s,
            "  planar: frequency {} rad/m, damping {} /m ({} /calibre)",
            vs(&st.planar_frequency_rad_m),
            vs(&st.planar_damping_per_m),
            vs(&st.planar_damping_per_calibre)
        );
    }
}

/// The optional sections: whiteness and coloured-residual σ, model selection, Monte Carlo.
fn extra_sections(s: &mut String, f: &FitResult) {
    if let Some(w) = &f.whiteness {
        let _ = writeln!(
            s,
            "\n  residual whiteness (Ljung–Box per channel, α = {:.4} each): {}",
            w.alpha_channel,
            if w.white { "white" } else { "NOT white" }
        );
        for c in &w.channels {
            let _ = writeln!(
                s,
                "  {:<12} n = {:>3}  lags {:>2}  ρ₁ = {:+.3}  Q = {:>7.2}  p = {:.3e}{}",
                c.channel,
                c.n,
                c.lags,
                c.rho1,
                c.q,
                c.p_value,
                if c.white { "" } else { "   not white" }
            );
        }
        let _ = writeln!(
            s,
            "\n  {:<12} {:>12} {:>14} {:>8}",
            "term", "σ", "σ (coloured)", "ratio"
        );
        for c in &f.coefficients {
            if let (Some(a), Some(b)) = (c.sigma, c.sigma_colored) {
                let _ = writeln!(
                    s,
                    "  {:<12} {:>12} {:>14} {:>8.2}",
                    c.key,
                    fmt_sig(a),
                    fmt_sig(b),
                    b / a
                );
            }
        }
    }
    if let Some(sel) = &f.selection {
        let _ = writeln!(
            s,
            "\n  model selection ({}; candidates {}): chosen {}",
            sel.criterion.name().to_uppercase(),
            sel.candidates.join(", "),
            sel.chosen.join(", ")
        );
        let _ = writeln!(
            s,
            "  {:<16} {:>10} {:>4} {:>14} {:>9}   terms beyond the start",
            "step", "χ²", "n", "criterion", "F"
        );
        let start: Vec<String> = sel
            .models
            .first()
            .map(|m| m.terms.clone())
            .unwrap_or_default();
        for m in &sel.models {
            let extra: Vec<&str> = m
                .terms
                .iter()
                .filter(|t| !start.contains(t))
                .map(String::as_str)
                .collect();
            let _ = writeln!(
                s,
                "  {:<16} {:>10.2} {:>4} {:>14} {:>9}   {}{}",
                m.step,
                m.chi2.unwrap_or(f64::NAN),
                m.n_free,
                m.criterion_value.map(fmt_sig).unwrap_or_else(|| "—".into()),
                m.f.map(|v| format!("{v:.2}")).unwrap_or_else(|| "—".into()),
                if extra.is_empty() {
                    "—".to_string()
                } else {
                    extra.join(" ")
                },
                if m.converged { "" } else { "  (not converged)" }
            );
        }
    }
    if let Some(mc) = &f.monte_carlo {
        let _ = writeln!(
            s,
            "\n  Monte Carlo: {} of {} refits converged (seed {}, {:.1} s)",
            mc.converged, mc.n, mc.seed, mc.elapsed_s
        );
        let _ = writeln!(
            s,
            "  {:<12} {:>14} {:>14} {:>12} {:>12} {:>12} {:>7}",
            "term", "value", "MC mean", "bias", "σ_MC", "σ", "σ_MC/σ"
        );
        for t in &mc.terms {
            let _ = writeln!(
                s,
                "  {:<12} {:>14} {:>14} {:>12} {:>12} {:>12} {:>7}",
                t.key,
                fmt_sig(t.value),
                fmt_sig(t.mean),
                fmt_sig(t.bias),
                fmt_sig(t.sigma_mc),
                t.sigma.map(fmt_sig).unwrap_or_else(|| "—".into()),
                t.sigma
                    .map(|v| format!("{:.2}", t.sigma_mc / v))
                    .unwrap_or_else(|| "—".into())
            );
        }
    }
}

/// The per-station residual table as CSV (residuals in mm and deg, normalised by σ).
pub fn residual_csv(f: &FitResult) -> String {
    let mut s = String::from("station,t_s,x_model_m,alpha_t_deg,mach");
    for c in Channel::ALL {
        let _ = write!(s, ",res_{}", c.column().replace("_m", "_mm"));
    }
    for c in Channel::ALL {
        let _ = write!(
            s,
            ",z_{}",
            c.column().trim_end_matches("_deg").trim_end_matches("_m")
        );
    }
    s.push_str(",flagged,rejected\n");
    for st in &f.stations {
        let _ = write!(
            s,
            "{},{:.9},{:.6},{:.4},{:.5}",
            st.station, st.t_s, st.x_model_m, st.alpha_t_deg, st.mach
        );
        for v in st.residual {
            let _ = write!(s, ",{}", v.map(|x| format!("{x:.5}")).unwrap_or_default());
        }
        for v in st.normalized {
            let _ = write!(s, ",{}", v.map(|x| format!("{x:.3}")).unwrap_or_default());
        }
        let _ = writeln!(s, ",{},{}", st.flagged.join(" "), st.rejected.join(" "));
    }
    s
}

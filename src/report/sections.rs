//! The text sections of a shot report, one function per section, in report order.

use super::data::{self, ReportData};
use super::kit::document::{Document, BODY, HEADING, MARGIN_X, SMALL};
use super::kit::format::{
    date_string, format_estimate, format_number, optional_unit, range_to, significant,
};
use super::kit::table::{Cell, Column};
use super::kit::Align;
use crate::input::Channel;

/// x of the values of key–value lines, page units.
const VALUE_X: f64 = MARGIN_X + 250.0;

/// The text pages before the figures: title block, shot, body, atmosphere, flight, coefficient
/// and initial-state tables, fit statistics, flags.
pub fn front_pages(doc: &mut Document, d: &ReportData, made: [u16; 6]) {
    title_block(doc, d, made);
    shot_section(doc, d);
    body_section(doc, d);
    atmosphere_section(doc, d);
    flight_section(doc, d);
    coefficient_section(doc, d);
    priors_section(doc, d);
    estimate_section(doc, d);
    initial_state_section(doc, d);
    statistics_section(doc, d);
    linear_theory_section(doc, d);
    trim_section(doc, d);
    uncertainty_checks_section(doc, d);
    flags_section(doc, d);
}

/// The pages after the figures: the per-station residual table.
pub fn back_pages(doc: &mut Document, d: &ReportData) {
    residual_section(doc, d);
}

/// Title and the line saying what made the report.
fn title_block(doc: &mut Document, d: &ReportData, made: [u16; 6]) {
    let fit = d.fit;
    doc.title(&format!("Shot report: {}", fit.shot));
    doc.paragraph(
        &format!(
            "Made {} by rangefit {} from the fit result of {} (fit time {:.2} s).",
            date_string(made),
            env!("CARGO_PKG_VERSION"),
            fit.tool,
            fit.elapsed_s
        ),
        BODY,
        true,
    );
}

/// The shot: files, facility, stations.
fn shot_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    let shot = d.shot;
    let n_meas = |c: Channel| shot.count(c);
    doc.heading("Shot");
    doc.key_values(
        &[
            ("shot", fit.shot.clone()),
            ("shot file", fit.shot_file.clone()),
            ("measurements", shot.table_path.display().to_string()),
            (
                "facility",
                if shot.facility.description.is_empty() {
                    fit.facility.clone()
                } else {
                    format!("{}: {}", fit.facility, shot.facility.description)
                },
            ),
            (
                "stations",
                format!(
                    "{} (X {}, Y {}, Z {}, pitch {}, yaw {}, roll {} measured), t = {:.6} to {:.6} s",
                    shot.observations.len(),
                    n_meas(Channel::X),
                    n_meas(Channel::Y),
                    n_meas(Channel::Z),
                    n_meas(Channel::Pitch),
                    n_meas(Channel::Yaw),
                    n_meas(Channel::Roll),
                    d.stations.first().map_or(0.0, |s| s.obs.t_s),
                    d.stations.last().map_or(0.0, |s| s.obs.t_s),
                ),
            ),
        ],
        VALUE_X,
    );
}

/// The body: mass, diameter, inertia, CG.
fn body_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    let b = &fit.body;
    doc.heading("Body");
    doc.key_values(
        &[
            ("mass", format!("{} kg", format_number(b.mass_kg))),
            (
                "reference diameter",
                format!(
                    "{} m (area {} m\u{b2})",
                    format_number(b.diameter_m),
                    format_number(b.reference_area_m2())
                ),
            ),
            (
                "inertia Ixx, Iyy, Izz",
                format!(
                    "{}, {}, {} kg m\u{b2}",
                    format_number(b.ixx_kg_m2),
                    format_number(b.iyy_kg_m2),
                    format_number(b.izz_kg_m2)
                ),
            ),
            (
                "CG",
                b.xcg_m
                    .map_or("not stated (coefficients about the CG)".into(), |x| {
                        format!(
                            "{} m aft of the nose (coefficients about the CG)",
                            format_number(x)
                        )
                    }),
            ),
        ],
        VALUE_X,
    );
}

/// The atmosphere and gravity of the fit.
fn atmosphere_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    let a = &fit.atmosphere;
    let air = a.properties();
    doc.heading("Atmosphere");
    doc.key_values(
        &[
            (
                "pressure, temperature",
                format!(
                    "{} Pa, {} K{}",
                    format_number(a.pressure_pa),
                    format_number(a.temperature_k),
                    a.relative_humidity.map_or(String::new(), |h| format!(
                        ", relative humidity {:.0} %",
                        100.0 * h
                    ))
                ),
            ),
            (
                "density, speed of sound",
                format!(
                    "{} kg/m\u{b3}, {} m/s",
                    format_number(air.density_kg_m3),
                    format_number(air.speed_of_sound_m_s)
                ),
            ),
            (
                "viscosity",
                format!("{} Pa s", format_number(air.viscosity_pa_s)),
            ),
            (
                "gas",
                format!(
                    "R = {} J/(kg K), \u{3b3} = {}",
                    format_number(a.gas.r_gas_j_kg_k),
                    format_number(a.gas.gamma)
                ),
            ),
            (
                "gravity",
                format!("{} m/s\u{b2}", format_number(fit.gravity_m_s2)),
            ),
        ],
        VALUE_X,
    );
}

/// The flight: Mach, Reynolds and α_t ranges, amplitude envelope.
fn flight_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    doc.heading("Flight");
    doc.key_values(
        &[
            ("Mach range", range_to(fit.mach_range, 3)),
            (
                "Reynolds range (diameter)",
                format!(
                    "{:.4e} to {:.4e}",
                    fit.reynolds_range[0], fit.reynolds_range[1]
                ),
            ),
            (
                "\u{3b1}_t range at the stations",
                format!("{} deg", range_to(fit.alpha_t_range_deg, 2)),
            ),
            (
                "amplitude envelope",
                format!(
                    "{} peaks of the fitted \u{3b1}_t, {}",
                    d.envelope.peaks.len(),
                    match (d.envelope.peaks.first(), d.envelope.peaks.last()) {
                        (Some(p), Some(q)) => format!(
                            "{:.2} deg at X = {:.1} m to {:.2} deg at X = {:.1} m",
                            p.alpha_t_rad.to_degrees(),
                            p.x_m,
                            q.alpha_t_rad.to_degrees(),
                            q.x_m
                        ),
                        _ => "none within the stations".into(),
                    }
                ),
            ),
        ],
        VALUE_X,
    );
}

/// The aerodynamic coefficients (heading kept with its table).
fn coefficient_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    // The estimates, then how the fit went; headings kept with their tables.
    doc.ensure(HEADING * 2.5 + BODY * 6.0 + Document::table_height(fit.coefficients.len(), SMALL));
    doc.heading("Aerodynamic coefficients");
    // The form of the terms: powers of α_t, and the harmonics when the model has any.
    let form = match fit.coefficients.iter().any(|c| !c.alpha_form.is_power()) {
        true => "C = \u{3a3} c\u{2c7c} f\u{2c7c}(\u{3b1}_t) (M \u{2212} M_ref)^b with f = \u{3b1}_t^a (key aKmJ), \
                 sin K\u{3b1}_t (sK) or cos K\u{3b1}_t (cK)",
        false => "C = \u{3a3} c\u{2c7c} \u{3b1}_t^a (M \u{2212} M_ref)^b",
    };
    doc.paragraph(
        &format!(
            "{form}, \u{3b1}_t in rad, M_ref = {}. \
             \u{3c3}: covariance scaled by the reduced \u{3c7}\u{b2}; \u{3c3} CRB: Cram\u{e9}r\u{2013}Rao \
             bound at the stated measurement \u{3c3}'s; 95 % interval: Student t on {} degrees of \
             freedom.",
            fit.mach_ref, fit.dof
        ),
        BODY,
        true,
    );
    doc.space(6.0);
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("term", x(0.0), Align::Left),
        Column::new("key", x(95.0), Align::Left),
        Column::new("value", x(340.0), Align::Right),
        Column::new("\u{3c3}", x(440.0), Align::Right),
        Column::new("\u{3c3} CRB", x(530.0), Align::Right),
        Column::new("95 % low", x(650.0), Align::Right),
        Column::new("95 % high", x(770.0), Align::Right),
        Column::new("status", x(790.0), Align::Left),
    ];
    let rows: Vec<Vec<Cell>> = fit
        .coefficients
        .iter()
        .map(|c| {
            let (v, s) = format_estimate(c.value, c.sigma.filter(|_| !c.fixed));
            let crb = c
                .sigma_crb
                .map_or(String::new(), |s| format_estimate(c.value, Some(s)).1);
            let (lo, hi) = c.ci95.map_or((String::new(), String::new()), |[lo, hi]| {
                (
                    format_estimate(lo, c.sigma).0,
                    format_estimate(hi, c.sigma).0,
                )
            });
            let status = if c.fixed {
                "held"
            } else if c.at_bound {
                "at bound"
            } else {
                "fitted"
            };
            [
                c.name.clone(),
                c.key.clone(),
                v,
                s,
                crb,
                lo,
                hi,
                status.into(),
            ]
            .into_iter()
            .map(Cell::from)
            .collect::<Vec<Cell>>()
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
}

/// Longest source text in the priors table (a table file's name and line), characters.
const PRIOR_SOURCE_CHARS: usize = 26;

/// What the range added to the priors (nothing without priors): per prior its value, the fit's,
/// the σ of the data alone, the data's share and z; per term the data-only σ beside the
/// posterior's; the conflict test.
fn priors_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    let Some(test) = &fit.prior_test else {
        return;
    };
    doc.ensure(HEADING * 2.5 + BODY * 6.0 + Document::table_height(fit.priors.len(), SMALL));
    doc.heading("Priors and what the range added");
    priors_block(doc, &fit.priors, test, &fit.coefficients);
}

/// The priors' paragraph and tables of a fit or a multiple fit (its shared terms): the shot
/// report's and the campaign report's.
pub fn priors_block(
    doc: &mut Document,
    priors: &[crate::fit::result::prior::PriorEstimate],
    test: &crate::fit::result::prior::PriorTest,
    coefficients: &[crate::fit::result::CoefficientEstimate],
) {
    let free: Vec<_> = coefficients.iter().filter(|c| c.sigma.is_some()).collect();
    doc.paragraph(
        &format!(
            "Each prior is a residual (value \u{2212} fit)/\u{3c3} beside the stations'.              \u{3c3} data: the data alone; share: the data's share of the answer,              1 \u{2212} \u{3c3}_fit\u{b2}/\u{3c3}_prior\u{b2} (0: all from the prior); z: the              prior's residual at the fit over its own \u{3c3}. Conflict test: \u{3c7}\u{b2} =              {:.2} on {} direction{}, p = {:.3} ({}).",
            test.chi2,
            test.dof,
            if test.dof == 1 { "" } else { "s" },
            test.p_value,
            if test.p_value < test.threshold {
                format!("below {}: prior_conflict", test.threshold)
            } else {
                format!("consistent; flagged below {}", test.threshold)
            }
        ),
        BODY,
        true,
    );
    doc.space(6.0);
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("prior", x(0.0), Align::Left),
        Column::new("source", x(120.0), Align::Left),
        Column::new("value", x(340.0), Align::Right),
        Column::new("\u{3c3} prior", x(420.0), Align::Right),
        Column::new("fit", x(510.0), Align::Right),
        Column::new("\u{3c3} fit", x(590.0), Align::Right),
        Column::new("\u{3c3} data", x(670.0), Align::Right),
        Column::new("share", x(740.0), Align::Right),
        Column::new("z", x(800.0), Align::Right),
    ];
    let dash = || "\u{2014}".to_string();
    let rows: Vec<Vec<Cell>> = priors
        .iter()
        .map(|q| {
            let (v, sv) = format_estimate(q.value, Some(q.sigma));
            let (p, sp) = format_estimate(q.posterior, q.sigma_posterior);
            let source: String = match q.source.chars().count() > PRIOR_SOURCE_CHARS {
                true => {
                    let tail: String = q
                        .source
                        .chars()
                        .rev()
                        .take(PRIOR_SOURCE_CHARS - 1)
                        .collect();
                    format!("\u{2026}{}", tail.chars().rev().collect::<String>())
                }
                false => q.source.clone(),
            };
            [
                q.name.clone(),
                source,
                v,
                sv,
                p,
                sp,
                q.sigma_data
                    .map_or_else(dash, |s| format_estimate(q.posterior, Some(s)).1),
                q.data_share.map_or_else(dash, |s| format!("{s:.2}")),
                q.z.map_or_else(dash, |z| format!("{z:+.2}")),
            ]
            .into_iter()
            .map(Cell::from)
            .collect()
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
    doc.space(6.0);
    doc.ensure(Document::table_height(free.len(), SMALL));
    let cols = [
        Column::new("term", x(0.0), Align::Left),
        Column::new("value", x(340.0), Align::Right),
        Column::new("\u{3c3} fit", x(460.0), Align::Right),
        Column::new("\u{3c3} data", x(580.0), Align::Right),
        Column::new("\u{3c3} fit / \u{3c3} data", x(720.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = free
        .iter()
        .map(|c| {
            let (v, s) = format_estimate(c.value, c.sigma);
            [
                c.key.clone(),
                v,
                s,
                c.sigma_data
                    .map_or_else(dash, |sd| format_estimate(c.value, Some(sd)).1),
                match (c.sigma, c.sigma_data) {
                    (Some(a), Some(b)) if b > 0.0 => format!("{:.3}", a / b),
                    _ => dash(),
                },
            ]
            .into_iter()
            .map(Cell::from)
            .collect()
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
}

/// A slender-body estimate beside the fitted terms (only with `rangefit report --estimate`).
fn estimate_section(doc: &mut Document, d: &ReportData) {
    let Some(e) = &d.estimate else {
        return;
    };
    let fit = d.fit;
    doc.ensure(HEADING * 2.5 + BODY * 1.4 * (6.0 + e.warnings.len() as f64 * 2.0));
    doc.heading("Slender-body estimate beside the fit");
    doc.paragraph(
        &format!(
            "{} (L = {} m, D = {} m, L/D = {:.2}, CG {} m aft of the nose), in this report's \
             conventions (moments on D, rates qD/2V). Valid for {}.",
            e.name, e.length_m, e.reference_diameter_m, e.fineness, e.xcg_m, e.validity
        ),
        BODY,
        true,
    );
    let c = &e.coefficients;
    let beside = |key: &str, v: f64| {
        let fitted = fit.term(key).map_or("not in the model".to_string(), |t| {
            let (val, s) = format_estimate(t.value, t.sigma);
            match t.sigma {
                Some(_) => format!("fit {key} = {val} \u{b1} {s}"),
                None => format!("fit {key} = {val}"),
            }
        });
        format!("{}   ({fitted})", significant(v, 4, "").trim_end())
    };
    let rows: Vec<(&str, String)> = vec![
        ("C_N\u{3b1} (1/rad)", beside("CN.a1", c.cn_alpha)),
        ("C_m\u{3b1} (1/rad)", beside("Cm.a1", c.cm_alpha)),
        ("C_mq + C_m\u{3b1}\u{307}", beside("Cmqs.a0", c.cmqs)),
        (
            "C_mq, C_m\u{3b1}\u{307}",
            format!("{}, {}", sig3(c.cmq), sig3(c.cm_alphadot)),
        ),
    ];
    doc.key_values(&rows, VALUE_X);
    for w in &e.warnings {
        doc.paragraph(&format!("warning: {w}"), BODY, true);
    }
}

/// The fitted initial state.
fn initial_state_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    let x = |f: f64| MARGIN_X + f;
    doc.ensure(HEADING * 2.5 + Document::table_height(fit.initial_state.values.len(), SMALL));
    doc.heading(&format!(
        "Initial state at t = {:.6} s",
        fit.initial_state.t_s
    ));
    let cols = [
        Column::new("parameter", x(0.0), Align::Left),
        Column::new("value", x(380.0), Align::Right),
        Column::new("\u{3c3}", x(520.0), Align::Right),
        Column::new("status", x(560.0), Align::Left),
    ];
    let rows: Vec<Vec<Cell>> = fit
        .initial_state
        .values
        .iter()
        .map(|s| {
            let (v, sg) = format_estimate(s.value, s.sigma.filter(|_| !s.fixed));
            vec![
                s.name.clone().into(),
                v.into(),
                sg.into(),
                if s.fixed { "held" } else { "fitted" }.into(),
            ]
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
}

/// How the fit went: status, χ², residual rms, start, rejected outliers.
fn statistics_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    doc.ensure(HEADING * 2.5 + BODY * 1.4 * 8.0);
    doc.heading("Fit statistics");
    let r = &fit.residual_rms;
    doc.key_values(
        &[
            ("status", format!("{}: {}", fit.status, fit.message)),
            ("iterations", fit.iterations.to_string()),
            (
                "residuals, free parameters",
                format!(
                    "N = {}, n = {}, degrees of freedom {}",
                    fit.n_residuals, fit.n_free, fit.dof
                ),
            ),
            (
                "\u{3c7}\u{b2}, reduced \u{3c7}\u{b2}",
                format!(
                    "{}, {}",
                    format_number(fit.chi2),
                    format_number(fit.reduced_chi2)
                ),
            ),
            (
                "residual rms, position",
                format!(
                    "X {}, Y {}, Z {}",
                    optional_unit(r.x_mm, "mm"),
                    optional_unit(r.y_mm, "mm"),
                    optional_unit(r.z_mm, "mm")
                ),
            ),
            (
                "residual rms, angles",
                format!(
                    "pitch {}, yaw {}, roll {}",
                    optional_unit(r.pitch_deg, "deg"),
                    optional_unit(r.yaw_deg, "deg"),
                    optional_unit(r.roll_deg, "deg")
                ),
            ),
            (
                "start",
                if fit.start.method.is_empty() {
                    "not recorded".into()
                } else {
                    let w = fit.start.candidates.get(fit.start.winner);
                    format!(
                        "{}{}",
                        fit.start.method,
                        // A label that names its wavelength or its arms needs no wavelength.
                        w.map_or(String::new(), |c| {
                            if c.label.contains("wavelength") || c.label.contains(" arm ") {
                                format!("; chosen: {}", c.label)
                            } else {
                                format!(
                                    "; chosen: {} (wavelength {:.2} m)",
                                    c.label, c.wavelength_m
                                )
                            }
                        })
                    )
                },
            ),
            (
                "rejected outliers",
                if fit.rejected.is_empty() {
                    "none".into()
                } else {
                    fit.rejected.join(", ")
                },
            ),
        ],
        VALUE_X,
    );
}

/// `value ± σ` of a linear-theory quantity, or a dash.
fn value_sigma(v: &Option<crate::fit::result::ValueSigma>) -> String {
    match v {
        Some(vs) => {
            let (a, b) = format_estimate(vs.value, vs.sigma);
            if b.is_empty() {
                a
            } else {
                format!("{a} \u{b1} {b}")
            }
        }
        None => "\u{2014}".into(),
    }
}

/// The linear-theory stability block of the fit (`stability` in the JSON): gyroscopic and dynamic
/// stability factors and the arms for a spinning body, the planar damping otherwise.
fn linear_theory_section(doc: &mut Document, d: &ReportData) {
    let Some(st) = &d.fit.stability else {
        return;
    };
    doc.ensure(HEADING * 2.5 + BODY * 1.4 * 7.0);
    doc.heading("Linear-theory stability");
    doc.paragraph(
        &format!(
            "At the mean Mach number {:.3} (V = {:.1} m/s, spin {:.1} rad/s), from the fitted \
             coefficients with delta-method 1\u{3c3} (McCoy, Modern Exterior Ballistics, ch. 10). \
             {}",
            st.mach, st.speed_m_s, st.spin_rad_s, st.message
        ),
        BODY,
        true,
    );
    let rows: Vec<(&str, String)> = if st.spinning {
        vec![
            ("gyroscopic S_g", value_sigma(&st.gyroscopic_sg)),
            ("dynamic S_d", value_sigma(&st.dynamic_sd)),
            (
                "1/S_g < S_d (2 \u{2212} S_d)",
                match st.condition_met {
                    Some(true) => "met".into(),
                    Some(false) => "NOT met".into(),
                    None => "\u{2014}".into(),
                },
            ),
            (
                "fast arm: rad/m, 1/m",
                format!(
                    "{}, {}",
                    value_sigma(&st.fast_frequency_rad_m),
                    value_sigma(&st.fast_damping_per_m)
                ),
            ),
            (
                "slow arm: rad/m, 1/m",
                format!(
                    "{}, {}",
                    value_sigma(&st.slow_frequency_rad_m),
                    value_sigma(&st.slow_damping_per_m)
                ),
            ),
            (
                "per calibre: fast, slow",
                format!(
                    "{}, {}",
                    value_sigma(&st.fast_damping_per_calibre),
                    value_sigma(&st.slow_damping_per_calibre)
                ),
            ),
        ]
    } else {
        vec![
            (
                "pitch frequency (rad/m)",
                value_sigma(&st.planar_frequency_rad_m),
            ),
            (
                "damping exponent (1/m)",
                value_sigma(&st.planar_damping_per_m),
            ),
            ("per calibre", value_sigma(&st.planar_damping_per_calibre)),
        ]
    };
    doc.key_values(&rows, VALUE_X);
}

/// The trims of the fitted C_m in (0°, 180°) (`trim` in the JSON): α_eq, the slope and the
/// damping there and the reduced frequency, with delta-method 1σ.
fn trim_section(doc: &mut Document, d: &ReportData) {
    let trims = &d.fit.trim;
    let Some(first) = trims.first() else {
        return;
    };
    doc.ensure(HEADING * 2.5 + BODY * 1.4 * (3.0 + 5.0 * trims.len() as f64));
    doc.heading("Trims");
    doc.paragraph(
        &format!(
            "Every zero of the fitted C_m(\u{3b1}_t) in (0\u{b0}, 180\u{b0}) at the mean Mach number \
             {:.3}, with the slope C_m\u{3b1} and the damping C_mqs there and the reduced frequency \
             k = \u{3c9}D/2V of the small oscillation about it (\u{3c9}\u{b2} = \u{2212}q\u{221e}SD \
             C_m\u{3b1}/I_yy); 1\u{3c3} by the delta method. The linear-theory block above is about \
             \u{3b1}_t = 0.",
            first.mach
        ),
        BODY,
        true,
    );
    let vs = |v: f64, s: Option<f64>| {
        value_sigma(&Some(crate::fit::result::ValueSigma { value: v, sigma: s }))
    };
    for t in trims {
        let rows: Vec<(&str, String)> = vec![
            (
                "trim \u{3b1}_eq (deg)",
                format!(
                    "{} ({}{})",
                    vs(t.alpha_eq_deg, t.sigma_deg),
                    if t.stable { "stable" } else { "unstable" },
                    if t.extrapolated {
                        ", outside the fitted \u{3b1}_t range"
                    } else {
                        ""
                    }
                ),
            ),
            (
                "C_m\u{3b1} at the trim (1/rad)",
                vs(t.cm_alpha, t.cm_alpha_sigma),
            ),
            ("C_mqs at the trim", vs(t.cmqs, t.cmqs_sigma)),
            (
                "reduced frequency k",
                t.reduced_frequency
                    .map_or("\u{2014} (no oscillation)".into(), sig3),
            ),
        ];
        doc.key_values(&rows, VALUE_X);
    }
}

/// Three significant digits, the precision a σ or a bias deserves.
fn sig3(v: f64) -> String {
    significant(v, 3, "").trim_end().to_string()
}

/// The checks of the σ's when they were run: residual whiteness with the coloured-residual σ, and
/// the Monte Carlo σ beside the covariance σ.
fn uncertainty_checks_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    if fit.whiteness.is_none() && fit.monte_carlo.is_none() {
        return;
    }
    // Heading, up to five lines of text and the table stay together on one page.
    let n_rows = fit.coefficients.iter().filter(|c| !c.fixed).count() + 1;
    doc.ensure(HEADING * 2.5 + BODY * 1.4 * 5.0 + Document::table_height(n_rows, SMALL));
    doc.heading("Checks of the uncertainties");
    if let Some(w) = &fit.whiteness {
        doc.paragraph(
            &format!(
                "Residual whiteness ({}, level {} per channel): {}.",
                w.test,
                format_number(w.alpha_channel),
                if w.white {
                    "white in every channel"
                } else {
                    "NOT white: the covariance \u{3c3}'s are optimistic, quote \u{3c3} coloured"
                }
            ),
            BODY,
            false,
        );
    }
    if let Some(mc) = &fit.monte_carlo {
        doc.paragraph(
            &format!(
                "Monte Carlo (parametric bootstrap): {} of {} refits converged (seed {}).",
                mc.converged, mc.n, mc.seed
            ),
            BODY,
            false,
        );
    }
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("term", x(0.0), Align::Left),
        Column::new("value", x(260.0), Align::Right),
        Column::new("\u{3c3}", x(380.0), Align::Right),
        Column::new("\u{3c3} coloured", x(520.0), Align::Right),
        Column::new("\u{3c3} Monte Carlo", x(680.0), Align::Right),
        Column::new("MC bias", x(820.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = fit
        .coefficients
        .iter()
        .filter(|c| !c.fixed)
        .map(|c| {
            let mc = fit
                .monte_carlo
                .as_ref()
                .and_then(|m| m.terms.iter().find(|t| t.key == c.key));
            let (v, s) = format_estimate(c.value, c.sigma);
            vec![
                c.key.clone().into(),
                v.into(),
                s.into(),
                c.sigma_colored.map_or(String::new(), sig3).into(),
                mc.map_or(String::new(), |t| sig3(t.sigma_mc)).into(),
                mc.map_or(String::new(), |t| sig3(t.bias)).into(),
            ]
        })
        .collect();
    doc.space(6.0);
    doc.table(&cols, &rows, SMALL);
}

/// The flags of the fit.
fn flags_section(doc: &mut Document, d: &ReportData) {
    let fit = d.fit;
    doc.heading("Flags");
    if fit.flags.is_empty() {
        doc.paragraph("No flags.", BODY, false);
    }
    for f in &fit.flags {
        doc.paragraph(&format!("[{}] {}", f.kind, f.message), BODY, false);
    }
}

/// The per-station residual table.
fn residual_section(doc: &mut Document, d: &ReportData) {
    doc.break_page();
    doc.heading("Residuals per station");
    doc.paragraph(
        "Measured \u{2212} fitted: \u{394}X, \u{394}Y, \u{394}Z in mm, \u{394}\u{3b8}, \
         \u{394}\u{3c8}, \u{394}\u{3c6} in deg. * beyond the outlier threshold; \u{2020} \
         rejected (left out of the fit). X, \u{3b1}_t, M: the fitted model at the station; \
         max |r/\u{3c3}|: the largest normalised residual of the station.",
        BODY,
        true,
    );
    doc.space(4.0);
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("station", x(0.0), Align::Left),
        Column::new("t (s)", x(150.0), Align::Right),
        Column::new("X (m)", x(235.0), Align::Right),
        Column::new("\u{394}X", x(305.0), Align::Right),
        Column::new("\u{394}Y", x(370.0), Align::Right),
        Column::new("\u{394}Z", x(435.0), Align::Right),
        Column::new("\u{394}\u{3b8}", x(510.0), Align::Right),
        Column::new("\u{394}\u{3c8}", x(580.0), Align::Right),
        Column::new("\u{394}\u{3c6}", x(645.0), Align::Right),
        Column::new("\u{3b1}_t (deg)", x(735.0), Align::Right),
        Column::new("M", x(785.0), Align::Right),
        Column::new("max |r/\u{3c3}|", x(880.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = d
        .fit
        .stations
        .iter()
        .map(|s| {
            let mut row: Vec<Cell> = vec![
                s.station.clone().into(),
                format!("{:.6}", s.t_s).into(),
                format!("{:.3}", s.x_model_m).into(),
            ];
            for ch in Channel::ALL {
                let i = ch.index();
                let cell = match s.residual[i] {
                    None => Cell::from("\u{2013}"),
                    Some(v) => {
                        let t = if i < 3 {
                            format!("{v:.2}")
                        } else {
                            format!("{v:.3}")
                        };
                        if data::channel_listed(&s.rejected, None, ch)
                            || data::channel_listed(&d.fit.rejected, Some(&s.station), ch)
                        {
                            Cell::marked(t, "\u{2020}")
                        } else if data::channel_listed(&s.flagged, None, ch) {
                            Cell::marked(t, "*")
                        } else {
                            t.into()
                        }
                    }
                };
                row.push(cell);
            }
            row.push(format!("{:.2}", s.alpha_t_deg).into());
            row.push(format!("{:.3}", s.mach).into());
            let max_n = s
                .normalized
                .iter()
                .flatten()
                .map(|v| v.abs())
                .fold(0.0, f64::max);
            row.push(format!("{max_n:.2}").into());
            row
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
}

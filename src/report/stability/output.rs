//! Writing the stability analysis: PNG figures, `<id>.stability.json` / `.csv`, and the PDF
//! section of the shot and campaign reports.

use super::data::StabilityData;
use super::StabilityFigure;
use crate::analysis::stability::result::StabilitySource;
use crate::analysis::stability::StabilityResult;
use crate::report::data::ReportData;
use crate::report::kit::document::{BODY, MARGIN_X, SMALL};
use crate::report::kit::format::format_estimate;
use crate::report::kit::{create_dir, figure_page, write_png, Align, Cell, Column, Document};
use crate::report::ReportError;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically, as a report error naming the file.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    crate::output::write_atomic(path, bytes).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The files the stability command writes.
#[derive(Debug, Clone)]
pub struct StabilityFiles {
    /// `<id>.stability.json`.
    pub json: PathBuf,
    /// `<id>.stability.csv`.
    pub csv: PathBuf,
    /// The PNG figures.
    pub figures: Vec<PathBuf>,
}

/// Write `<stem>.stability.json`, `.csv` and the figures into `out_dir`.
pub fn write_stability(
    d: &StabilityData,
    stem: &str,
    out_dir: &Path,
) -> Result<StabilityFiles, ReportError> {
    create_dir(out_dir)?;
    let json = out_dir.join(format!("{stem}.stability.json"));
    let mut text = serde_json::to_string_pretty(d.result).unwrap_or_default();
    text.push('\n');
    write_file(&json, text.as_bytes())?;
    let csv = out_dir.join(format!("{stem}.stability.csv"));
    write_file(&csv, d.result.to_csv().as_bytes())?;
    let mut figures = vec![];
    for fig in StabilityFigure::ALL {
        let p = out_dir.join(format!("{stem}-stability-{}.png", fig.slug()));
        write_png(&fig, d, &p)?;
        figures.push(p);
    }
    Ok(StabilityFiles { json, csv, figures })
}

/// The stability section of a report: what ξ means, the factors, the table, the limit cycles, then
/// the `figures` numbered from `first_figure`; returns the next figure number.
pub fn stability_section(
    doc: &mut Document,
    d: &StabilityData,
    figures: &[StabilityFigure],
    first_figure: usize,
) -> Result<usize, ReportError> {
    let r = d.result;
    doc.heading(&format!("Dynamic stability \u{2014} {}", r.source));
    method_paragraph(doc, r);
    source_values(doc, r);
    amplitude_table(doc, r);
    limit_cycle_table(doc, r);
    if let Some(q) = &r.limit_cycle_question {
        doc.space(8.0);
        doc.paragraph(
            &format!(
                "Limit cycles below {:.1}\u{b0} ({}), from {} samples of the terms' {} \
                 distribution (seed {}): a cycle or none when its probability is \u{2265} {:.2}, \
                 else undetermined, with the amplitude up to which the number of cycles is \
                 decided.",
                q.up_to_deg,
                q.range_source(),
                q.samples,
                if r.uncertainty == Some(crate::fit::result::group::Uncertainty::Total) {
                    "total (with the shot-to-shot scatter)"
                } else {
                    "statistical"
                },
                q.seed,
                q.decided_probability
            ),
            BODY,
            true,
        );
        for a in &r.limit_cycles_answer {
            doc.paragraph(&format!("M {:.3}: {}", a.mach, a.statement), BODY, true);
        }
    }
    for (i, fig) in figures.iter().enumerate() {
        doc.push_page(figure_page(fig, first_figure + i, d)?);
    }
    Ok(first_figure + figures.len())
}

/// The method in words: about the trim or about 0°.
fn method_paragraph(doc: &mut Document, r: &StabilityResult) {
    if let Some(a) = &r.about {
        doc.paragraph(
            &format!(
                "About the trim \u{3b1}_eq = {:.2}\u{b0}{} at M {:.3} ({}): the energy method \
                 (Schoenenberger & Queen, RTO-MP-AVT-152, 2008) on the linear theory about the \
                 trim, \u{3be}(A, M) = C_D(\u{3b1}_eq) \u{2212} C_L\u{3b1}(\u{3b1}_eq) + \
                 (mD\u{b2}/2I_y) C_mqs,eff(A, M), C_D and C_L the wind-axis force at the trim, \
                 C_mqs,eff the planar cycle average of the fitted damping over \u{3b1}_eq + A \
                 sin\u{3c6}; the amplitude about the trim grows as dA/ds = \u{3bb}A, \u{3bb} = \
                 \u{3c1}S\u{3be}/4m. The trim is followed in Mach (column \u{3b1}_eq) and its \
                 movement with the terms is in every \u{3c3}. The trim's steady lift, spin and \
                 gravity are neglected. * marks extrapolation beyond the amplitude both sides \
                 of the trim reach in the measured \u{3b1}_t, or the Mach range.",
                a.alpha_eq_deg,
                a.sigma_deg
                    .map_or(String::new(), |s| format!(" \u{b1} {s:.2}\u{b0}")),
                a.mach,
                if a.from == "user" {
                    "as asked, --about"
                } else {
                    "the stable trim inside the measured \u{3b1}_t"
                }
            ),
            BODY,
            true,
        );
    } else {
        doc.paragraph(
            "Energy method (Schoenenberger & Queen, RTO-MP-AVT-152, 2008) on linear theory in a \
         constant-density range: \u{3be}(A, M) = C_D \u{2212} C_L\u{3b1} + (mD\u{b2}/2I_y) \
         C_mqs,eff(A, M), with C_D = C_A0 and C_L\u{3b1} = C_N\u{3b1} \u{2212} C_A0 at \u{3b1}_t \
         \u{2192} 0 and C_mqs,eff the planar cycle average of the fitted damping; the amplitude \
         grows as dA/ds = \u{3bb}A, \u{3bb} = \u{3c1}S\u{3be}/4m. \u{3be} > 0: the amplitude \
         grows; a zero of \u{3be} is a limit cycle (stable when \u{3be} falls through it). \
         Spin, gravity and the Mach variation of the frequency are neglected. * marks \
         extrapolation beyond the measured \u{3b1}_t or Mach range.",
            BODY,
            true,
        );
    }
}

/// The inertia and growth factors, the data's ranges, the trim along Mach, and the notes.
fn source_values(doc: &mut Document, r: &StabilityResult) {
    let mut kv: Vec<(String, String)> = vec![
        ("m D\u{b2}/2I_y".into(), format!("{:.4}", r.inertia_factor)),
        (
            "\u{3c1}S/4m".into(),
            format!(
                "{:.4e} 1/m (\u{3c1} = {:.4} kg/m\u{b3})",
                r.growth_factor_per_m, r.density_kg_m3
            ),
        ),
        (
            "data".into(),
            format!(
                "Mach {:.3}\u{2013}{:.3}, \u{3b1}_t {:.2}\u{2013}{:.2}\u{b0}",
                r.mach_range[0], r.mach_range[1], r.alpha_t_range_deg[0], r.alpha_t_range_deg[1]
            ),
        ),
    ];
    if r.about.is_some() {
        let mut seen = vec![];
        for t in &r.table {
            if let (Some(a), false) = (t.alpha_eq_deg, seen.iter().any(|(m, _)| *m == t.mach)) {
                seen.push((t.mach, a));
            }
        }
        let list: Vec<String> = seen
            .iter()
            .map(|(m, a)| format!("M {m:.3}: {a:.2}\u{b0}"))
            .collect();
        kv.push(("trim \u{3b1}_eq".into(), list.join(", ")));
    }
    doc.key_values::<String>(&kv, MARGIN_X + 250.0);
    for n in &r.notes {
        doc.paragraph(&format!("Note: {n}"), BODY, true);
    }
}

/// The effective damping, ξ and growth at each Mach and amplitude.
fn amplitude_table(doc: &mut Document, r: &StabilityResult) {
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("Mach", x(50.0), Align::Right),
        Column::new("A (deg)", x(130.0), Align::Right),
        Column::new("C_mqs,eff", x(250.0), Align::Right),
        Column::new("\u{3c3}", x(330.0), Align::Right),
        Column::new("\u{3be}", x(430.0), Align::Right),
        Column::new("\u{3c3}", x(510.0), Align::Right),
        Column::new("\u{3bb} (1/m)", x(640.0), Align::Right),
        Column::new("per cycle", x(760.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = r
        .table
        .iter()
        .map(|t| {
            let (e, es) = format_estimate(t.cmqs_eff, t.cmqs_eff_sigma);
            let (xi, xs) = format_estimate(t.xi, t.xi_sigma);
            vec![
                format!("{:.3}", t.mach).into(),
                Cell::marked(
                    format!("{:.1}", t.amplitude_deg),
                    if t.extrapolated { "*" } else { "" },
                ),
                e.into(),
                es.into(),
                xi.into(),
                xs.into(),
                format!("{:+.3e}", t.growth_per_m).into(),
                t.growth_per_cycle
                    .map_or("\u{2014}".to_string(), |g| format!("{g:+.4}"))
                    .into(),
            ]
        })
        .collect();
    doc.space(8.0);
    doc.table(&cols, &rows, SMALL);
    doc.space(8.0);
}

/// The point estimate's zeros of ξ at each Mach.
fn limit_cycle_table(doc: &mut Document, r: &StabilityResult) {
    let x = |f: f64| MARGIN_X + f;
    let lc_cols = [
        Column::new("Mach", x(50.0), Align::Right),
        Column::new("point estimate's zero A* (deg)", x(250.0), Align::Right),
        Column::new("\u{3c3} (deg)", x(350.0), Align::Right),
        Column::new("stability", x(400.0), Align::Left),
    ];
    let lc_rows: Vec<Vec<Cell>> = r
        .machs
        .iter()
        .flat_map(|&m| {
            let here: Vec<_> = r.limit_cycles.iter().filter(|l| l.mach == m).collect();
            if here.is_empty() {
                vec![vec![
                    format!("{m:.3}").into(),
                    "no zero of \u{3be} in (0, 90\u{b0})".into(),
                    "".into(),
                    "".into(),
                ]]
            } else {
                here.iter()
                    .map(|l| {
                        vec![
                            format!("{m:.3}").into(),
                            Cell::marked(
                                format!("{:.2}", l.amplitude_deg),
                                if l.extrapolated { "*" } else { "" },
                            ),
                            l.sigma_deg
                                .map_or("\u{2014}".into(), |s| format!("{s:.2}"))
                                .into(),
                            (if l.stable { "stable" } else { "unstable" }).into(),
                        ]
                    })
                    .collect()
            }
        })
        .collect();
    doc.table(&lc_cols, &lc_rows, SMALL);
}

/// The stability section of a shot report (default Mach grid and amplitudes).
pub fn shot_stability_section(
    doc: &mut Document,
    d: &ReportData,
    first_figure: usize,
) -> Result<usize, ReportError> {
    use crate::analysis::stability::{analyse, AnalysisSettings, QuestionSettings};
    let src = StabilitySource::of_fit(d.fit);
    let result = analyse(
        &src,
        &AnalysisSettings {
            machs: vec![],
            amplitudes_deg: vec![],
            question: QuestionSettings {
                up_to_deg: d.up_to_deg,
                ..Default::default()
            },
        },
    );
    stability_section(
        doc,
        &StabilityData {
            source: &src,
            result: &result,
            compare: &[],
        },
        &StabilityFigure::ALL,
        first_figure,
    )
}

/// The stability sections of the converged group fits of a campaign (one per explicit group and
/// per Mach-bin group), figures numbered from `first_figure`. Each section has its tables and the
/// effective-damping figure only: the limit cycles are drawn on the campaign amplitude figure, and
/// `rangefit stability GROUP.json` draws all three figures of a group (five groups with three
/// figure pages each made a 27-page, 1.2 MB report).
pub fn campaign_stability_sections(
    doc: &mut Document,
    groups: &[StabilitySource],
    first_figure: usize,
) -> Result<usize, ReportError> {
    use crate::analysis::stability::{analyse, AnalysisSettings};
    let mut n = first_figure;
    for g in groups {
        let result = analyse(
            g,
            &AnalysisSettings {
                machs: vec![],
                amplitudes_deg: vec![],
                ..Default::default()
            },
        );
        doc.break_page();
        n = stability_section(
            doc,
            &StabilityData {
                source: g,
                result: &result,
                compare: &[],
            },
            &[StabilityFigure::Damping],
            n,
        )?;
    }
    Ok(n)
}

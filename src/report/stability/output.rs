//! Writing the stability analysis: PNG figures, `<id>.stability.json` / `.csv`, and the PDF
//! section of the shot and campaign reports.

use super::{StabilityData, StabilityFigure, SIZE_PX};
use crate::analysis::stability::result::StabilitySource;
use crate::report::data::ReportData;
use crate::report::style;
use crate::report::{write_atomic, ReportError};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Render a stability figure to PNG at `path` (atomically).
pub fn write_stability_png(
    fig: StabilityFigure,
    d: &StabilityData,
    path: &Path,
) -> Result<(), ReportError> {
    let (w, h) = SIZE_PX;
    let draw_err = |m: String| ReportError::Draw {
        figure: format!("stability-{}", fig.slug()),
        message: m,
    };
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        fig.draw(d, &root).map_err(|e| draw_err(e.0))?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let name = path.file_name().map_or_else(
        || "stability.png".into(),
        |n| n.to_string_lossy().into_owned(),
    );
    let tmp = path.with_file_name(format!(".{name}.tmp.png"));
    {
        let mut backend = BitMapBackend::new(&tmp, (w, h));
        backend
            .blit_bitmap((0, 0), (w, h), &buf)
            .map_err(|e| draw_err(e.to_string()))?;
        backend.present().map_err(|e| draw_err(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| ReportError::Io {
        path: path.to_path_buf(),
        source: e,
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
    std::fs::create_dir_all(out_dir).map_err(|e| ReportError::Io {
        path: out_dir.to_path_buf(),
        source: e,
    })?;
    let json = out_dir.join(format!("{stem}.stability.json"));
    let mut text = serde_json::to_string_pretty(d.result).unwrap_or_default();
    text.push('\n');
    write_atomic(&json, text.as_bytes())?;
    let csv = out_dir.join(format!("{stem}.stability.csv"));
    write_atomic(&csv, d.result.to_csv().as_bytes())?;
    let mut figures = vec![];
    for fig in StabilityFigure::ALL {
        let p = out_dir.join(format!("{stem}-stability-{}.png", fig.slug()));
        write_stability_png(fig, d, &p)?;
        figures.push(p);
    }
    Ok(StabilityFiles { json, csv, figures })
}

/// A stability figure as a PDF page (SVG): the figure at text width, its caption below.
pub fn stability_figure_page(
    fig: StabilityFigure,
    number: usize,
    d: &StabilityData,
) -> Result<String, ReportError> {
    use crate::report::pages::{self, MARGIN_X, PAGE_H, PAGE_W};
    let fw = PAGE_W - 2.0 * MARGIN_X;
    let fh = (fw * f64::from(SIZE_PX.1) / f64::from(SIZE_PX.0)).min(PAGE_H - pages::TOP - 200.0);
    let draw_err = |m: String| ReportError::Draw {
        figure: format!("stability-{}", fig.slug()),
        message: m,
    };
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (PAGE_W as u32, PAGE_H as u32)).into_drawing_area();
        root.fill(&style::PAPER)
            .map_err(|e| draw_err(e.to_string()))?;
        let area = root
            .clone()
            .shrink((MARGIN_X as u32, pages::TOP as u32), (fw as u32, fh as u32));
        fig.draw(d, &area).map_err(|e| draw_err(e.0))?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let caption = format!("Figure {number}. {}", fig.caption(d));
    pages::append_caption(&mut svg, &caption, pages::TOP + fh, fw);
    Ok(svg)
}

/// The stability section of a report: what ξ means, the factors, the table, the limit cycles, then
/// the three figures numbered from `first_figure`.
pub fn stability_section(
    doc: &mut crate::report::pages::Document,
    d: &StabilityData,
    first_figure: usize,
) -> Result<usize, ReportError> {
    use crate::report::pages::{format_estimate, Align, Cell, Column, BODY, MARGIN_X, SMALL};
    let r = d.result;
    doc.heading(&format!("Dynamic stability \u{2014} {}", r.source));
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
    doc.key_values(
        &[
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
                    r.mach_range[0],
                    r.mach_range[1],
                    r.alpha_t_range_deg[0],
                    r.alpha_t_range_deg[1]
                ),
            ),
        ],
        MARGIN_X + 250.0,
    );
    for n in &r.notes {
        doc.paragraph(&format!("Note: {n}"), BODY, true);
    }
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
    let lc_cols = [
        Column::new("Mach", x(50.0), Align::Right),
        Column::new("limit cycle A* (deg)", x(250.0), Align::Right),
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
                    "none in (0, 90\u{b0})".into(),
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
    for (i, fig) in StabilityFigure::ALL.iter().enumerate() {
        doc.push_page(stability_figure_page(*fig, first_figure + i, d)?);
    }
    Ok(first_figure + StabilityFigure::ALL.len())
}

/// The stability section of a shot report (default Mach grid and amplitudes).
pub fn shot_stability_section(
    doc: &mut crate::report::pages::Document,
    d: &ReportData,
    first_figure: usize,
) -> Result<usize, ReportError> {
    use crate::analysis::stability::{analyse, AnalysisSettings};
    let src = StabilitySource::of_fit(d.fit);
    let result = analyse(
        &src,
        &AnalysisSettings {
            machs: vec![],
            amplitudes_deg: vec![],
        },
    );
    stability_section(
        doc,
        &StabilityData {
            source: &src,
            result: &result,
            compare: &[],
        },
        first_figure,
    )
}

/// The stability sections of the converged group fits of a campaign (one per explicit group and
/// per Mach-bin group), figures numbered from `first_figure`.
pub fn campaign_stability_sections(
    doc: &mut crate::report::pages::Document,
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
            n,
        )?;
    }
    Ok(n)
}

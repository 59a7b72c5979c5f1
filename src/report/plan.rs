//! Test-planning figures and PDF ([`crate::plan`]): the predicted relative σ (σ/|value|) of each
//! damping and nonlinear term vs the initial amplitude and vs the number of shots in a multiple
//! fit, with the identification limit σ = |value| drawn; and a PDF with the prediction tables.

use super::kit::document::{BODY, MARGIN_X, SMALL};
use super::kit::frame::{series_style, Marker};
use super::kit::{Align, Cell, Column, Document};
use super::pdf::{assemble, DocumentInfo, Page};
use super::style;
use crate::plan::{PlanResult, Prediction, SweepPoint};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Figure size, px.
const SIZE: (u32, u32) = (1000, 640);

fn draw_sweep<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    r: &PlanResult,
    points: &[SweepPoint],
    x_desc: &str,
    title: &str,
) -> Result<(), String> {
    area.fill(&style::PAPER).map_err(|e| e.to_string())?;
    let value = |key: &str| {
        r.combined
            .terms
            .iter()
            .find(|t| t.key == key)
            .map(|t| t.value.abs())
            .unwrap_or(f64::NAN)
    };
    let rel: Vec<Vec<(f64, f64)>> = r
        .swept_terms
        .iter()
        .map(|k| {
            points
                .iter()
                .filter_map(|p| {
                    let s = p.sigma.iter().find(|(key, _)| key == k)?.1?;
                    let v = s / value(k);
                    (v.is_finite() && v > 0.0).then_some((p.x, v))
                })
                .collect()
        })
        .collect();
    let all: Vec<f64> = rel.iter().flatten().map(|p| p.1).chain([1.0]).collect();
    let (ylo, yhi) = (
        all.iter().copied().fold(f64::INFINITY, f64::min) / 1.5,
        all.iter().copied().fold(0.0, f64::max) * 1.5,
    );
    let (xlo, xhi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.x), a.1.max(p.x))
        });
    if xlo.partial_cmp(&xhi) != Some(std::cmp::Ordering::Less) {
        return Err("a sweep needs at least two points".into());
    }
    let mut chart = ChartBuilder::on(area)
        .caption(title, style::bold(style::PANEL_TITLE_PX))
        .margin(16)
        .x_label_area_size(52)
        .y_label_area_size(80)
        .build_cartesian_2d(xlo..xhi, (ylo..yhi).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .light_line_style(style::GRID_LIGHT)
        .bold_line_style(style::GRID_BOLD)
        .x_desc(x_desc)
        .y_desc("predicted σ / |expected value|")
        .label_style(style::font(style::TICK_PX))
        .axis_desc_style(style::font(style::LABEL_PX))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            [(xlo, 1.0), (xhi, 1.0)],
            style::stroke(style::MUTED, 1),
        ))
        .map_err(|e| e.to_string())?
        .label("σ = |value|: not identified above")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], style::stroke(style::MUTED, 1)));
    for (i, (k, pts)) in r.swept_terms.iter().zip(&rel).enumerate() {
        // A table's knots add a term each, so a plan often sweeps more terms than there are
        // colours: the marker tells apart those that share one.
        let (c, m) = series_style(i);
        let key = chart
            .draw_series(LineSeries::new(
                pts.clone(),
                style::stroke(c, style::CURVE_W),
            ))
            .map_err(|e| e.to_string())?
            .label(k.as_str());
        let line = move |(x, y)| {
            EmptyElement::at((x, y)) + PathElement::new([(0, 0), (16, 0)], style::stroke(c, 2))
        };
        let r = style::POINT_R as i32;
        let drawn = match m {
            Marker::Triangle => {
                key.legend(move |p| line(p) + TriangleMarker::new((8, 0), r + 2, style::fill(c)));
                chart.draw_series(
                    pts.iter()
                        .map(|&p| TriangleMarker::new(p, r + 2, style::fill(c))),
                )
            }
            Marker::Cross => {
                key.legend(move |p| line(p) + Cross::new((8, 0), r + 1, style::stroke(c, 2)));
                chart.draw_series(
                    pts.iter()
                        .map(|&p| Cross::new(p, r + 1, style::stroke(c, 2))),
                )
            }
            Marker::Square => {
                let sq = [(-r, -r), (r, r)];
                key.legend(move |p| {
                    line(p) + Rectangle::new([(8 - r, -r), (8 + r, r)], style::fill(c))
                });
                chart.draw_series(
                    pts.iter()
                        .map(|&p| EmptyElement::at(p) + Rectangle::new(sq, style::fill(c))),
                )
            }
            Marker::Circle => {
                key.legend(move |p| line(p) + Circle::new((8, 0), r, style::fill(c)));
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, r, style::fill(c))))
            }
        };
        drawn.map_err(|e| e.to_string())?;
    }
    crate::report::kit::axes::series_legend(&mut chart)?;
    Ok(())
}

fn write_png(
    path: &Path,
    r: &PlanResult,
    points: &[SweepPoint],
    x_desc: &str,
    title: &str,
) -> Result<(), String> {
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw_sweep(&root, r, points, x_desc, title)?;
        root.present()
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    super::kit::write_rgb_png(path, &buf, w, h).map_err(|e| e.to_string())
}

/// Write `plan-sweep-alpha0.png` and `plan-sweep-shots.png` into `dir` (each when its sweep has
/// at least two points). Returns the files written.
pub fn write_figures(r: &PlanResult, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = vec![];
    if r.swept_terms.is_empty() {
        return Ok(out);
    }
    if r.sweep_alpha0.len() >= 2 {
        let p = dir.join("plan-sweep-alpha0.png");
        write_png(
            &p,
            r,
            &r.sweep_alpha0,
            "initial amplitude α₀, deg",
            "Predicted σ of damping and nonlinear terms vs initial amplitude (one shot)",
        )?;
        out.push(p);
    }
    if r.sweep_shots.len() >= 2 {
        let p = dir.join("plan-sweep-shots.png");
        write_png(
            &p,
            r,
            &r.sweep_shots,
            "number of shots in the multiple fit",
            "Predicted σ vs number of shots (planned shots in order)",
        )?;
        out.push(p);
    }
    Ok(out)
}

fn table(doc: &mut Document, p: &Prediction) {
    doc.heading(&format!(
        "{}: Mach {:.2}, α_t {:.1}–{:.1}°, condition {:.2e}",
        p.label, p.mach, p.alpha_t_range_deg[0], p.alpha_t_range_deg[1], p.condition
    ));
    let cols = [
        Column::new("term", MARGIN_X, Align::Left),
        Column::new("expected value", MARGIN_X + 360.0, Align::Right),
        Column::new("predicted σ", MARGIN_X + 560.0, Align::Right),
        Column::new("σ/|value|", MARGIN_X + 720.0, Align::Right),
        Column::new("identified", MARGIN_X + 760.0, Align::Left),
    ];
    let rows: Vec<Vec<Cell>> = p
        .terms
        .iter()
        .map(|t| {
            vec![
                Cell::from(t.key.as_str()),
                Cell::from(format!("{:.5e}", t.value)),
                Cell::from(
                    t.sigma_predicted
                        .map(|s| format!("{s:.3e}"))
                        .unwrap_or_else(|| "—".into()),
                ),
                Cell::from(
                    t.sigma_predicted
                        .map(|s| format!("{:.3}", s / t.value.abs()))
                        .unwrap_or_else(|| "—".into()),
                ),
                Cell::from(if t.identified { "yes" } else { "NO" }),
            ]
        })
        .collect();
    doc.table(&cols, &rows, BODY);
    for f in &p.flags {
        doc.paragraph(&format!("• {f}"), SMALL, true);
    }
    for t in &p.trims {
        let o = |v: Option<f64>| v.map_or("\u{2014}".to_string(), |v| format!("{v:.2e}"));
        doc.paragraph(
            &format!(
                "Trim at Mach {:.2} (the expected C_m's stable zero inside the planned \u{3b1}_t): \
                 \u{3b1}_eq {:.2}\u{b0} \u{b1} {}\u{b0}, C_m\u{3b1} {:.4} \u{b1} {} /rad, C_mqs \
                 {:.3} \u{b1} {} there (predicted \u{3c3}'s, the trim's movement with the terms \
                 included).",
                t.mach,
                t.alpha_eq_deg,
                o(t.sigma_deg),
                t.cm_alpha,
                o(t.cm_alpha_sigma),
                t.cmqs,
                o(t.cmqs_sigma)
            ),
            SMALL,
            true,
        );
    }
    if let Some(a) = &p.limit_cycles {
        doc.paragraph(
            &format!(
                "Limit cycles at Mach {:.2} (asked up to {:.0}\u{b0}, {} samples of the predicted \
                 covariance about the expected terms): decided up to {:.1}\u{b0}; expected \
                 answer: {}.",
                a.mach,
                a.up_to_deg,
                crate::analysis::stability::answer::DEFAULT_SAMPLES,
                a.decided_up_to_deg,
                a.statement
            ),
            SMALL,
            true,
        );
    }
    doc.space(12.0);
}

/// Write `plan.pdf` (the prediction tables) to `path`.
pub fn write_pdf(r: &PlanResult, path: &Path) -> Result<(), String> {
    let mut doc = Document::new("rangefit test plan");
    doc.title(&format!("Test plan — facility {}", r.facility));
    doc.paragraph(
        "Predicted 1-σ of every fitted term: the Cramér–Rao bound (JᵀWJ)⁻¹ at the stated measurement σ's, from the exact sensitivities along each simulated planned flight at the expected coefficients. A term is not identified when its predicted σ exceeds |expected value| or it lies in a near-singular direction.",
        BODY,
        false,
    );
    for p in &r.shots {
        table(&mut doc, p);
    }
    table(&mut doc, &r.combined);
    let pages: Vec<Page> = doc.finish(&r.tool).into_iter().map(Page::a4).collect();
    let bytes = assemble(
        &pages,
        &DocumentInfo {
            title: "rangefit test plan".into(),
            subject: format!("facility {}", r.facility),
            creator: r.tool.clone(),
            created_utc: None,
        },
    )
    .map_err(|e| e.to_string())?;
    crate::output::write_atomic(path, &bytes).map_err(|e| format!("{}: {e}", path.display()))
}

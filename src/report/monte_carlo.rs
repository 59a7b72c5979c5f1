//! Monte Carlo histograms: one PNG per damping term (`Cmqs.*`, `Clp.*`) of a fit's `monte_carlo`
//! block — the refit estimates, the fitted value, and the Gaussians of the covariance σ and of
//! σ_MC, so a reader sees at a glance whether the covariance describes the scatter.
//!
//! Drawn with the house style ([`super::style`]): blue = the covariance (model) Gaussian, black =
//! the refits (the "measurement" of the scatter), orange = the σ_MC Gaussian.

use super::kit::axes::{Area, Backend, DrawError, Drawn};
use super::kit::{Figure, Placement};
use super::style;
use crate::fit::result::studies::MonteCarloTerm;
use crate::fit::FitResult;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Figure size, px.
const SIZE: (u32, u32) = (900, 600);

/// Whether a term is a damping term (pitch-damping sum or roll damping).
pub fn is_damping(key: &str) -> bool {
    key.starts_with("Cmqs.") || key.starts_with("Clp.")
}

/// Bins of a histogram of `n` samples: twice Sturges' `⌈log2 n⌉ + 1` (Sturges, *JASA* 21, 1926) over ±4σ.
fn bins(n: usize) -> usize {
    2 * ((n.max(2) as f64).log2().ceil() as usize + 1)
}

/// Draw one term's histogram into `area`.
fn draw<DB: DrawingBackend>(
    t: &MonteCarloTerm,
    n_total: usize,
    area: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), String> {
    area.fill(&style::PAPER).map_err(|e| e.to_string())?;
    let xs = &t.samples;
    if xs.len() < 2 {
        return Err(format!("{}: fewer than 2 converged refits", t.key));
    }
    let sigma = t.sigma.unwrap_or(t.sigma_mc).max(t.sigma_mc);
    let lo = xs.iter().copied().fold(t.value - 4.0 * sigma, f64::min);
    let hi = xs.iter().copied().fold(t.value + 4.0 * sigma, f64::max);
    let nb = bins(xs.len());
    let w = (hi - lo) / nb as f64;
    let mut counts = vec![0usize; nb];
    for x in xs {
        let i = (((x - lo) / w).floor() as usize).min(nb - 1);
        counts[i] += 1;
    }
    let gauss = |s: f64, x: f64| {
        xs.len() as f64 * w / (s * (2.0 * std::f64::consts::PI).sqrt())
            * (-0.5 * ((x - t.value) / s).powi(2)).exp()
    };
    let peak = counts.iter().copied().max().unwrap_or(1) as f64;
    let g_peak = t
        .sigma
        .map(|s| gauss(s, t.value))
        .unwrap_or(0.0)
        .max(gauss(t.sigma_mc, t.value));
    let ymax = 1.15 * peak.max(g_peak);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "{}: {} of {} refits   σ_MC = {:.3e}, σ = {}",
                t.key,
                xs.len(),
                n_total,
                t.sigma_mc,
                t.sigma
                    .map(|s| format!("{s:.3e}  (ratio {:.2})", t.sigma_mc / s))
                    .unwrap_or_else(|| "—".into())
            ),
            style::bold(style::PANEL_TITLE_PX),
        )
        .margin(16)
        .x_label_area_size(52)
        .y_label_area_size(64)
        .build_cartesian_2d(lo..hi, 0.0..ymax)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .light_line_style(style::GRID_LIGHT)
        .bold_line_style(style::GRID_BOLD)
        .x_desc(format!("{} estimate", t.key))
        .y_desc("refits per bin")
        .label_style(style::font(style::TICK_PX))
        .axis_desc_style(style::font(style::LABEL_PX))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(counts.iter().enumerate().map(|(i, &c)| {
            let x0 = lo + i as f64 * w;
            Rectangle::new(
                [(x0, 0.0), (x0 + w, c as f64)],
                style::fill(style::SIGMA_BAR),
            )
        }))
        .map_err(|e| e.to_string())?
        .label("refits")
        .legend(|(x, y)| {
            Rectangle::new([(x, y - 6), (x + 16, y + 6)], style::fill(style::SIGMA_BAR))
        });
    let curve = |s: f64| {
        (0..=200)
            .map(|k| {
                let x = lo + (hi - lo) * k as f64 / 200.0;
                (x, gauss(s, x))
            })
            .collect::<Vec<_>>()
    };
    if let Some(s) = t.sigma {
        chart
            .draw_series(LineSeries::new(
                curve(s),
                style::stroke(style::FIT, style::CURVE_W),
            ))
            .map_err(|e| e.to_string())?
            .label("N(value, σ covariance)")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], style::stroke(style::FIT, 2)));
    }
    chart
        .draw_series(LineSeries::new(
            curve(t.sigma_mc),
            style::stroke(style::ENVELOPE, style::CURVE_W),
        ))
        .map_err(|e| e.to_string())?
        .label("N(value, σ_MC)")
        .legend(|(x, y)| {
            PathElement::new([(x, y), (x + 16, y)], style::stroke(style::ENVELOPE, 2))
        });
    chart
        .draw_series(std::iter::once(PathElement::new(
            [(t.value, 0.0), (t.value, ymax)],
            style::stroke(style::INK, 1),
        )))
        .map_err(|e| e.to_string())?;
    crate::report::kit::axes::series_legend(&mut chart)?;
    Ok(())
}

/// One damping term's histogram as a figure of the presentation kit (for the shot PDF).
#[derive(Debug, Clone, Copy)]
pub struct Histogram<'a> {
    /// The term's Monte Carlo summary and refit estimates.
    pub term: &'a MonteCarloTerm,
    /// Replicas run (converged or not).
    pub n_total: usize,
}

impl Figure<()> for Histogram<'_> {
    fn slug(&self) -> &'static str {
        "monte-carlo"
    }
    fn title(&self) -> &'static str {
        "Monte Carlo refits against the covariance \u{3c3}"
    }
    fn caption(&self, _: &()) -> String {
        let t = self.term;
        format!(
            "{}: {} converged refits of {} parametric-bootstrap replicas (grey bars), the fitted \
             value, the Gaussian of the covariance \u{3c3} = {} (blue) and of \u{3c3}_MC = {} \
             (orange); bias {}.",
            t.key,
            t.samples.len(),
            self.n_total,
            t.sigma
                .map_or("\u{2014}".into(), crate::report::kit::format::format_number),
            crate::report::kit::format::format_number(t.sigma_mc),
            crate::report::kit::format::format_number(t.bias)
        )
    }
    fn size_px(&self, _: &()) -> (u32, u32) {
        SIZE
    }
    fn placement(&self) -> Placement {
        Placement::Direct { keep_aspect: true }
    }
    fn draw_content<DB: Backend>(&self, _: &(), area: &Area<DB>) -> Drawn {
        draw(self.term, self.n_total, area).map_err(DrawError)
    }
}

/// The histogram figures of `fit`'s damping terms (none without a Monte Carlo block).
pub fn histograms(fit: &FitResult) -> Vec<Histogram<'_>> {
    fit.monte_carlo.as_ref().map_or(vec![], |mc| {
        mc.terms
            .iter()
            .filter(|t| is_damping(&t.key) && t.samples.len() >= 2)
            .map(|term| Histogram {
                term,
                n_total: mc.n,
            })
            .collect()
    })
}

/// Write `<stem>-mc-<term>.png` into `dir` for every damping term of `fit`'s Monte Carlo block
/// (none when it has no block). Returns the files written.
pub fn write_histograms(fit: &FitResult, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = vec![];
    for h in histograms(fit) {
        let slug = h.term.key.replace('.', "-");
        let path = dir.join(format!("{}-mc-{slug}.png", super::file_stem(&fit.shot)));
        super::kit::write_png(&h, &(), &path).map_err(|e| e.to_string())?;
        out.push(path);
    }
    Ok(out)
}

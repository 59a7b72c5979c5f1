//! The shot report: PNG figures and a multi-page vector PDF from a fit and its measured shot.
//!
//! [`write_shot_report`] writes into an output folder:
//!
//! - `<shot>-<figure>.png` for each [`Figure`] (plotters' bitmap backend);
//! - `<shot>-report.pdf`: title block, coefficient and initial-state tables, fit statistics and
//!   flags, every figure as a vector page, and the per-station residual table. Text is real text in
//!   embedded DejaVu subsets (selectable, searchable).
//!
//! Files are written atomically: to a hidden temporary name in the same folder, then renamed
//! (PNG temporaries end in `.tmp.png` because the image encoder picks the format by extension).
//!
//! Layout: [`style`] (one palette and font set), [`data`] (what is shown, computed once),
//! [`figures`] (each figure over any plotters backend), [`pages`] (text pages as SVG), [`pdf`]
//! (SVG pages → PDF; reused by the campaign report).

pub mod data;
pub mod figures;
pub mod monte_carlo;
pub mod pages;
pub mod pdf;
pub mod plan;
pub mod style;

pub use data::ReportData;
pub use figures::{DrawError, Figure};

use crate::fit::FitResult;
use crate::input::{Channel, Shot};
use pages::{
    format_estimate, format_number, Align, Cell, Column, Document, MARGIN_X, PAGE_H, PAGE_W,
};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The fitted model could not be simulated.
    #[error("the fitted trajectory could not be simulated: {0}")]
    Simulation(#[from] crate::simulate::SimError),
    /// The shot has no station at or after the fit's initial-state epoch.
    #[error("shot {shot}: no station at or after the initial-state epoch of the fit")]
    NoStations {
        /// Shot id.
        shot: String,
    },
    /// A figure could not be drawn.
    #[error("figure '{figure}': {message}")]
    Draw {
        /// Figure slug.
        figure: String,
        /// What went wrong.
        message: String,
    },
    /// The PDF could not be assembled.
    #[error(transparent)]
    Pdf(#[from] pdf::PdfError),
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// Pixel statistics of a rendered PNG, taken from its RGB buffer before encoding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelStats {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Fraction of pixels that are not the white background.
    pub ink_fraction: f64,
    /// Pixels exactly of the fitted-curve colour [`style::FIT`] (plotters draws lines without
    /// anti-aliasing, so these are the curves and model markers).
    pub fit_pixels: usize,
    /// Distinct colours (capped at 4096).
    pub distinct_colours: usize,
}

impl PixelStats {
    fn of_rgb(buf: &[u8], width: u32, height: u32) -> Self {
        let mut ink = 0usize;
        let mut fit = 0usize;
        let mut colours = std::collections::HashSet::new();
        for p in buf.chunks_exact(3) {
            if p != [255, 255, 255] {
                ink += 1;
            }
            if p == [style::FIT.0, style::FIT.1, style::FIT.2] {
                fit += 1;
            }
            if colours.len() < 4096 {
                colours.insert([p[0], p[1], p[2]]);
            }
        }
        PixelStats {
            width,
            height,
            ink_fraction: ink as f64 / (buf.len() / 3).max(1) as f64,
            fit_pixels: fit,
            distinct_colours: colours.len(),
        }
    }
}

/// One written figure.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureFile {
    /// The figure.
    pub figure: Figure,
    /// The PNG.
    pub path: PathBuf,
    /// Its pixel statistics.
    pub stats: PixelStats,
}

/// What [`write_shot_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFiles {
    /// The PNG figures, in report order.
    pub figures: Vec<FigureFile>,
    /// The PDF.
    pub pdf: PathBuf,
    /// Number of PDF pages.
    pub pdf_pages: usize,
}

impl ReportFiles {
    /// The PNG paths.
    pub fn png_paths(&self) -> Vec<&Path> {
        self.figures.iter().map(|f| f.path.as_path()).collect()
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A hidden temporary sibling of `path`: `.<name><suffix>`.
fn temp_sibling(path: &Path, suffix: &str) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "report".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}{suffix}"))
}

/// Write `bytes` to `path` atomically (temporary sibling, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let tmp = temp_sibling(path, ".tmp");
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Render a figure to an RGB buffer.
pub fn render_rgb(fig: Figure, d: &ReportData) -> Result<(Vec<u8>, u32, u32), ReportError> {
    let (w, h) = fig.size_px(d);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        fig.draw(d, &root).map_err(|e| ReportError::Draw {
            figure: fig.slug().into(),
            message: e.0,
        })?;
        root.present().map_err(|e| ReportError::Draw {
            figure: fig.slug().into(),
            message: e.to_string(),
        })?;
    }
    Ok((buf, w, h))
}

/// Render a figure and write it as PNG to `path` (atomically).
pub fn write_png(fig: Figure, d: &ReportData, path: &Path) -> Result<PixelStats, ReportError> {
    let (buf, w, h) = render_rgb(fig, d)?;
    let stats = PixelStats::of_rgb(&buf, w, h);
    let tmp = temp_sibling(path, ".tmp.png");
    {
        let draw_err = |e: String| ReportError::Draw {
            figure: fig.slug().into(),
            message: format!("{}: {e}", tmp.display()),
        };
        let mut backend = BitMapBackend::new(&tmp, (w, h));
        backend
            .blit_bitmap((0, 0), (w, h), &buf)
            .map_err(|e| draw_err(e.to_string()))?;
        backend.present().map_err(|e| draw_err(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(io(path))?;
    Ok(stats)
}

/// A figure as a PDF page (SVG): the figure at full text width, its caption below.
pub fn figure_page(fig: Figure, number: usize, d: &ReportData) -> Result<String, ReportError> {
    let (w, h) = fig.size_px(d);
    let fw = PAGE_W - 2.0 * MARGIN_X;
    // Stacked panels take the page height (their drawing adapts); square figures keep their shape.
    let max_h = PAGE_H - pages::TOP - 200.0;
    let fh = match fig {
        Figure::YawPlane | Figure::Correlation => fw * h as f64 / w as f64,
        _ => max_h,
    }
    .min(max_h);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (PAGE_W as u32, PAGE_H as u32)).into_drawing_area();
        root.fill(&style::PAPER).map_err(|e| ReportError::Draw {
            figure: fig.slug().into(),
            message: e.to_string(),
        })?;
        let area = root
            .clone()
            .shrink((MARGIN_X as u32, pages::TOP as u32), (fw as u32, fh as u32));
        fig.draw(d, &area).map_err(|e| ReportError::Draw {
            figure: fig.slug().into(),
            message: e.0,
        })?;
        root.present().map_err(|e| ReportError::Draw {
            figure: fig.slug().into(),
            message: e.to_string(),
        })?;
    }
    let caption = format!("Figure {number}. {}", fig.caption(d));
    pages::append_caption(&mut svg, &caption, pages::TOP + fh, fw);
    Ok(svg)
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

fn date_string(t: [u16; 6]) -> String {
    format!(
        "{:04}-{:02}-{:02} {:02}:{:02}:{:02} UTC",
        t[0], t[1], t[2], t[3], t[4], t[5]
    )
}

fn range_string(r: [f64; 2], decimals: usize) -> String {
    format!("{:.decimals$} to {:.decimals$}", r[0], r[1])
}

/// A residual rms to three significant digits, or "not measured".
fn opt_unit(v: Option<f64>, unit: &str) -> String {
    v.map_or("not measured".into(), |v| {
        let mag = if v > 0.0 { v.log10().floor() as i32 } else { 0 };
        let decimals = (2 - mag).max(0) as usize;
        format!("{v:.decimals$} {unit}")
    })
}

/// The text pages before the figures: title block, statistics, flags, coefficient tables.
fn front_pages(doc: &mut Document, d: &ReportData, made: [u16; 6]) {
    let fit = d.fit;
    let shot = d.shot;
    doc.title(&format!("Shot report: {}", fit.shot));
    doc.paragraph(
        &format!(
            "Made {} by rangefit {} from the fit result of {} (fit time {:.2} s).",
            date_string(made),
            env!("CARGO_PKG_VERSION"),
            fit.tool,
            fit.elapsed_s
        ),
        pages::BODY,
        true,
    );
    let kv = |pairs: &[(&str, String)]| -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    };
    let vx = MARGIN_X + 250.0;
    let n_meas = |c: Channel| shot.count(c);
    doc.heading("Shot");
    doc.key_values(
        &kv(&[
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
        ]),
        vx,
    );
    let b = &fit.body;
    doc.heading("Body");
    doc.key_values(
        &kv(&[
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
        ]),
        vx,
    );
    let a = &fit.atmosphere;
    let air = a.properties();
    doc.heading("Atmosphere");
    doc.key_values(
        &kv(&[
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
        ]),
        vx,
    );
    doc.heading("Flight");
    doc.key_values(
        &kv(&[
            ("Mach range", range_string(fit.mach_range, 3)),
            (
                "Reynolds range (diameter)",
                format!(
                    "{:.4e} to {:.4e}",
                    fit.reynolds_range[0], fit.reynolds_range[1]
                ),
            ),
            (
                "\u{3b1}_t range at the stations",
                format!("{} deg", range_string(fit.alpha_t_range_deg, 2)),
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
        ]),
        vx,
    );
    // The estimates, then how the fit went; headings kept with their tables.
    doc.ensure(
        pages::HEADING * 2.5
            + pages::BODY * 6.0
            + Document::table_height(fit.coefficients.len(), pages::SMALL),
    );
    doc.heading("Aerodynamic coefficients");
    doc.paragraph(
        &format!(
            "C = \u{3a3} c\u{2c7c} \u{3b1}_t^a (M \u{2212} M_ref)^b, \u{3b1}_t in rad, M_ref = {}. \
             \u{3c3}: covariance scaled by the reduced \u{3c7}\u{b2}; \u{3c3} CRB: Cram\u{e9}r\u{2013}Rao \
             bound at the stated measurement \u{3c3}'s; 95 % interval: Student t on {} degrees of \
             freedom.",
            fit.mach_ref, fit.dof
        ),
        pages::BODY,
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
    doc.table(&cols, &rows, pages::SMALL);

    doc.ensure(
        pages::HEADING * 2.5 + Document::table_height(fit.initial_state.values.len(), pages::SMALL),
    );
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
    doc.table(&cols, &rows, pages::SMALL);

    doc.ensure(pages::HEADING * 2.5 + pages::BODY * 1.4 * 8.0);
    doc.heading("Fit statistics");
    let r = &fit.residual_rms;
    doc.key_values(
        &kv(&[
            ("status", format!("{:?}: {}", fit.status, fit.message)),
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
                    opt_unit(r.x_mm, "mm"),
                    opt_unit(r.y_mm, "mm"),
                    opt_unit(r.z_mm, "mm")
                ),
            ),
            (
                "residual rms, angles",
                format!(
                    "pitch {}, yaw {}, roll {}",
                    opt_unit(r.pitch_deg, "deg"),
                    opt_unit(r.yaw_deg, "deg"),
                    opt_unit(r.roll_deg, "deg")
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
                        w.map_or(String::new(), |c| if c.label.contains("wavelength") {
                            format!("; chosen: {}", c.label)
                        } else {
                            format!("; chosen: {} (wavelength {:.2} m)", c.label, c.wavelength_m)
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
        ]),
        vx,
    );
    doc.heading("Flags");
    if fit.flags.is_empty() {
        doc.paragraph("No flags.", pages::BODY, false);
    }
    for f in &fit.flags {
        doc.paragraph(&format!("[{}] {}", f.kind, f.message), pages::BODY, false);
    }
}

/// The per-station residual table.
fn residual_pages(doc: &mut Document, d: &ReportData) {
    doc.break_page();
    doc.heading("Residuals per station");
    doc.paragraph(
        "Measured \u{2212} fitted: \u{394}X, \u{394}Y, \u{394}Z in mm, \u{394}\u{3b8}, \
         \u{394}\u{3c8}, \u{394}\u{3c6} in deg. * beyond the outlier threshold; \u{2020} \
         rejected (left out of the fit). X, \u{3b1}_t, M: the fitted model at the station; \
         max |r/\u{3c3}|: the largest normalised residual of the station.",
        pages::BODY,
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
    doc.table(&cols, &rows, pages::SMALL);
}

/// All PDF pages of a shot report (SVG), in order.
pub fn report_pages(d: &ReportData, made: [u16; 6]) -> Result<Vec<String>, ReportError> {
    let mut doc = Document::new(&format!("rangefit shot report \u{2014} {}", d.fit.shot));
    front_pages(&mut doc, d, made);
    for (i, fig) in Figure::ALL.iter().enumerate() {
        doc.push_page(figure_page(*fig, i + 1, d)?);
    }
    residual_pages(&mut doc, d);
    Ok(doc.finish(&date_string(made)))
}

/// Write the PNG figures and the PDF of one shot into `out_dir` (created if missing).
pub fn write_shot_report(
    fit: &FitResult,
    shot: &Shot,
    out_dir: &Path,
) -> Result<ReportFiles, ReportError> {
    use rayon::prelude::*;
    std::fs::create_dir_all(out_dir).map_err(io(out_dir))?;
    let d = ReportData::new(fit, shot)?;
    let made = utc_now();
    let stem = file_stem(&fit.shot);
    // Figures (PNG) and the PDF are independent: render them side by side.
    let (figures, pdf) = rayon::join(
        || {
            Figure::ALL
                .par_iter()
                .map(|&fig| {
                    let path = out_dir.join(format!("{stem}-{}.png", fig.slug()));
                    let stats = write_png(fig, &d, &path)?;
                    Ok(FigureFile {
                        figure: fig,
                        path,
                        stats,
                    })
                })
                .collect::<Result<Vec<_>, ReportError>>()
        },
        || -> Result<(PathBuf, usize), ReportError> {
            let pages = report_pages(&d, made)?;
            let n = pages.len();
            let info = pdf::DocumentInfo {
                title: format!("rangefit shot report: {}", fit.shot),
                subject: format!("6-DoF fit of shot {} ({})", fit.shot, fit.facility),
                creator: format!("rangefit {}", env!("CARGO_PKG_VERSION")),
                created_utc: Some(made),
            };
            let bytes = pdf::assemble(
                &pages.into_iter().map(pdf::Page::a4).collect::<Vec<_>>(),
                &info,
            )?;
            let path = out_dir.join(format!("{stem}-report.pdf"));
            write_atomic(&path, &bytes)?;
            Ok((path, n))
        },
    );
    let figures = figures?;
    let (pdf, pdf_pages) = pdf?;
    Ok(ReportFiles {
        figures,
        pdf,
        pdf_pages,
    })
}

/// A shot id made safe as a file-name stem (path separators and control characters replaced).
pub fn file_stem(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c == '/' || c == '\\' || c == ':' || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_unix(951_782_400), [2000, 2, 29, 0, 0, 0]);
        assert_eq!(civil_from_unix(1_700_000_000), [2023, 11, 14, 22, 13, 20]);
        assert_eq!(civil_from_unix(0), [1970, 1, 1, 0, 0, 0]);
    }
}

//! The figures of a shot report, one per file, each a [`Figure`] over [`ReportData`]: the kit
//! ([`crate::report::kit`]) gives them their frame, axes and palette.

mod alpha_t;
mod attitude;
mod coefficients;
mod correlation;
mod residuals;
mod swerve;
mod velocity;
mod yaw_plane;

use crate::input::Channel;
use crate::report::data::{ReportData, StationPoint};
use crate::report::kit::axes::{extent, padded, panel, Area, Backend, Chart, Drawn};
use crate::report::kit::frame::Key;
use crate::report::kit::style::{self, fill, stroke};
use crate::report::kit::{Figure, Placement};
use plotters::prelude::*;

/// The figures of a shot report, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShotFigure {
    /// Pitch and yaw (and roll when measured) vs distance.
    Attitude,
    /// α_t vs distance and vs Mach with the amplitude envelope.
    AlphaT,
    /// α vs β, the yaw-plane trace.
    YawPlane,
    /// Y and Z vs distance.
    Swerve,
    /// Speed and Mach vs distance.
    Velocity,
    /// Residuals per channel vs station.
    Residuals,
    /// C_m, C_mqs, C_A, C_N vs α_t with 1σ bands.
    Coefficients,
    /// The correlation matrix as a heat map.
    Correlation,
}

impl ShotFigure {
    /// All figures in report order.
    pub const ALL: [ShotFigure; 8] = [
        ShotFigure::Attitude,
        ShotFigure::AlphaT,
        ShotFigure::YawPlane,
        ShotFigure::Swerve,
        ShotFigure::Velocity,
        ShotFigure::Residuals,
        ShotFigure::Coefficients,
        ShotFigure::Correlation,
    ];
}

impl Figure<ReportData<'_>> for ShotFigure {
    /// File-name part: `<shot>-<slug>.png`.
    fn slug(&self) -> &'static str {
        match *self {
            ShotFigure::Attitude => "attitude",
            ShotFigure::AlphaT => "alpha-t",
            ShotFigure::YawPlane => "yaw-plane",
            ShotFigure::Swerve => "swerve",
            ShotFigure::Velocity => "velocity",
            ShotFigure::Residuals => "residuals",
            ShotFigure::Coefficients => "coefficients",
            ShotFigure::Correlation => "correlation",
        }
    }

    /// Title, drawn in the figure.
    fn title(&self) -> &'static str {
        match *self {
            ShotFigure::Attitude => "Attitude: Euler angles vs distance",
            ShotFigure::AlphaT => "Total angle of attack and its amplitude envelope",
            ShotFigure::YawPlane => "Yaw-plane trace: \u{3b1} vs \u{3b2}",
            ShotFigure::Swerve => "Swerve: lateral and vertical position vs distance",
            ShotFigure::Velocity => "Speed and Mach number vs distance",
            ShotFigure::Residuals => "Residuals (measured \u{2212} fitted) per channel",
            ShotFigure::Coefficients => "Aerodynamic coefficients vs total angle of attack",
            ShotFigure::Correlation => "Correlation matrix of the fitted parameters",
        }
    }

    /// Caption for the PDF page.
    fn caption(&self, d: &ReportData) -> String {
        match *self {
            ShotFigure::Attitude => {
                "Measured Euler angles (Z-Y-X: pitch \u{3b8} nose up, yaw \u{3c8} \
                nose right) with their 1\u{3c3} bars, and the fitted 6-DoF trajectory sampled \
                densely between the first and the last station."
                    .into()
            }
            ShotFigure::AlphaT => format!(
                "Fitted \u{3b1}_t, the 'measured' \u{3b1}_t (measured attitude with the fitted \
                 velocity), and the per-cycle extrema of the fitted \u{3b1}_t: {} peaks (the \
                 amplitude envelope) and {} minima.",
                d.envelope.peaks.len(),
                d.envelope.troughs.len()
            ),
            ShotFigure::YawPlane => "Angle of attack \u{3b1} = atan2(w, u) against sideslip \
                \u{3b2} = asin(v/V) in the fixed plane (axes: the body axis and the horizontal, \
                not turning with the roll, so a spinning body shows its epicyclic arms), equal \
                scales; measured points use the measured pitch and yaw with the fitted velocity."
                .into(),
            ShotFigure::Swerve => {
                "Range-frame Y (right looking downrange) and Z (down) of the centre \
                of gravity, measured with 1\u{3c3} bars, and fitted."
                    .into()
            }
            ShotFigure::Velocity => "Fitted air speed and Mach number. Measured speeds are finite \
                differences of consecutive measured positions (\u{394}s/\u{394}t, at the \
                midpoint); the middle panel compares them with the fitted \u{394}s/\u{394}t \
                over the same intervals, with the 1\u{3c3} from the position \u{3c3}'s."
                .into(),
            ShotFigure::Residuals => "Residuals measured \u{2212} fitted per station in downrange \
                order; grey band \u{b1}1\u{3c3} (the \u{3c3} used in the fit). Circled: beyond \
                the outlier threshold; crossed: rejected (left out of the fit)."
                .into(),
            ShotFigure::Coefficients => format!(
                "Coefficients at the mean Mach number of the shot, M = {:.3} (M_ref = {}), with \
                 the delta-method 1\u{3c3} band g\u{1d40}\u{3a3}g from the term \u{3c3}'s and \
                 correlations; solid over the \u{3b1}_t range the stations covered ({:.2}\u{b0} \
                 to {:.2}\u{b0}), dashed beyond it.",
                d.mean_mach, d.fit.mach_ref, d.alpha_t_covered_deg[0], d.alpha_t_covered_deg[1]
            ),
            ShotFigure::Correlation => {
                "Correlations of the free parameters (aerodynamic terms and \
                initial state) from the scaled covariance; blue negative, vermillion positive."
                    .into()
            }
        }
    }

    /// PNG size in pixels (the PDF page keeps the aspect ratio).
    fn size_px(&self, d: &ReportData) -> (u32, u32) {
        match *self {
            ShotFigure::Attitude if d.measured(Channel::Roll) => (1200, 1200),
            ShotFigure::Velocity => (1200, 1200),
            ShotFigure::Attitude | ShotFigure::AlphaT | ShotFigure::Swerve => (1200, 900),
            ShotFigure::YawPlane => (1000, 1000),
            ShotFigure::Residuals => (1400, 1150),
            ShotFigure::Coefficients => (1400, 1100),
            ShotFigure::Correlation => {
                let n = d.fit.correlation.names.len() as u32;
                let side = (n * 38 + 300).clamp(900, 1400);
                (side + 80, side)
            }
        }
    }

    fn placement(&self) -> Placement {
        Placement::Direct {
            keep_aspect: matches!(self, ShotFigure::YawPlane | ShotFigure::Correlation),
        }
    }

    fn draw_content<DB: Backend>(&self, d: &ReportData, area: &Area<DB>) -> Drawn {
        match *self {
            ShotFigure::Attitude => attitude::attitude(d, area, self.title()),
            ShotFigure::AlphaT => alpha_t::alpha_t(d, area, self.title()),
            ShotFigure::YawPlane => yaw_plane::yaw_plane(d, area, self.title()),
            ShotFigure::Swerve => swerve::swerve(d, area, self.title()),
            ShotFigure::Velocity => velocity::velocity(d, area, self.title()),
            ShotFigure::Residuals => residuals::residuals(d, area, self.title()),
            ShotFigure::Coefficients => coefficients::coefficients(d, area, self.title()),
            ShotFigure::Correlation => correlation::correlation(d, area, self.title()),
        }
    }
}

/// Outlier markers of a station channel at `p`.
fn outlier_marks<DB: Backend>(chart: &mut Chart<DB>, pts: &[((f64, f64), bool, bool)]) -> Drawn {
    chart.draw_series(
        pts.iter()
            .filter(|p| p.1)
            .map(|&(p, _, _)| Circle::new(p, 10, stroke(style::FLAGGED, 2))),
    )?;
    chart.draw_series(
        pts.iter()
            .filter(|p| p.2)
            .map(|&(p, _, _)| Cross::new(p, 9, stroke(style::REJECTED, 2))),
    )?;
    Ok(())
}

/// Keys for outliers, when there are any among `channels`.
fn outlier_keys(d: &ReportData, channels: &[Channel]) -> Vec<(Key, String)> {
    let any = |f: &dyn Fn(&StationPoint, Channel) -> bool| {
        d.stations
            .iter()
            .any(|s| channels.iter().any(|&c| s.obs.get(c).is_some() && f(s, c)))
    };
    let mut k = Vec::new();
    if any(&|s, c| d.flagged(s, c)) {
        k.push((Key::Ring(style::FLAGGED), "flagged outlier".to_string()));
    }
    if any(&|s, c| d.rejected(s, c)) {
        k.push((
            Key::Cross(style::REJECTED),
            "rejected (not fitted)".to_string(),
        ));
    }
    k
}

/// Fitted curve plus measured points with σ bars, one station channel against downrange distance.
/// `scale` converts SI to the plotted unit.
fn channel_vs_x<DB: Backend>(
    d: &ReportData,
    area: &Area<DB>,
    ch: Channel,
    caption: &str,
    y_label: &str,
    scale: f64,
    model: impl Fn(&crate::analysis::FlightSample) -> f64,
) -> Drawn {
    let curve: Vec<(f64, f64)> = d
        .dense
        .samples
        .iter()
        .map(|s| (s.position_m[0], model(s) * scale))
        .collect();
    let meas: Vec<(f64, f64, f64, bool, bool)> = d
        .stations
        .iter()
        .filter_map(|s| {
            let v = s.obs.get(ch)?;
            Some((
                s.x_m,
                v * scale,
                s.obs.sigma[ch.index()] * scale,
                d.flagged(s, ch),
                d.rejected(s, ch),
            ))
        })
        .collect();
    let xr = padded(
        extent(curve.iter().map(|p| p.0).chain(meas.iter().map(|m| m.0))),
        0.02,
    );
    let yr = padded(
        extent(
            curve
                .iter()
                .map(|p| p.1)
                .chain(meas.iter().flat_map(|m| [m.1 - m.2, m.1 + m.2])),
        ),
        0.06,
    );
    let mut chart = panel(area, caption, xr, yr, "downrange distance X (m)", y_label)?;
    chart.draw_series(LineSeries::new(curve, stroke(style::FIT, style::CURVE_W)))?;
    chart.draw_series(meas.iter().map(|&(x, y, s, _, _)| {
        ErrorBar::new_vertical(x, y - s, y, y + s, stroke(style::SIGMA_BAR, 1), 8)
    }))?;
    chart.draw_series(
        meas.iter()
            .map(|&(x, y, _, _, _)| Circle::new((x, y), style::POINT_R, fill(style::MEASURED))),
    )?;
    let marks: Vec<_> = meas.iter().map(|&(x, y, _, f, r)| ((x, y), f, r)).collect();
    outlier_marks(&mut chart, &marks)?;
    Ok(())
}

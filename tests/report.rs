//! The shot report: every figure and the PDF are written, figures are not blank, the PDF has the
//! expected pages and its text holds the term names and values, pages are opaque (no PDF
//! transparency groups), and `rangefit report` finds the shot of a result.
//!
//! The fit result is built from the truth of the reference shot REF-CAP-01 (the true model,
//! propagated to the first station; made-up σ's and correlations; residuals against the real
//! noisy measurements, with one flagged and one rejected channel) so that the report is tested
//! apart from the fitter, quickly and deterministically.
//!
//! The PDF text check needs `pdftotext` (poppler-utils); without it that assertion is skipped with
//! a note.

mod common;
use common::reference_dir;

use rangefit::fit::result::{
    CoefficientEstimate, Correlation, Flag, FlagKind, InitialStateEstimate, ResidualRms, StartInfo,
    StateEstimate, StationResidual,
};
use rangefit::fit::{FitResult, FitStatus};
use rangefit::input::{load_shot, Channel, Shot};
use rangefit::physics::eom::flow_angles;
use rangefit::physics::frames::{euler_from_quat, wrap_pi};
use rangefit::report::kit::format::format_estimate;
use rangefit::report::kit::Figure as _;
use rangefit::report::{pdf, write_shot_report, ReportData, ShotFigure};
use rangefit::simulate::spec::{aero_from_file, AeroTermsFile, InitialStateFile};
use rangefit::simulate::{propagate, IntegratorSettings};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
struct Case {
    aero: AeroTermsFile,
    mach_ref: f64,
    initial: InitialStateFile,
}
#[derive(Deserialize)]
struct Truth {
    case: Case,
}

/// The state names of a fit result, in order.
const STATE_NAMES: [&str; 12] = [
    "x_m",
    "y_m",
    "z_m",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "p_rad_s",
    "q_rad_s",
    "r_rad_s",
];

/// A fit result of REF-CAP-01 built from its truth (see the module comment).
fn truth_fit(shot: &Shot) -> FitResult {
    let text = std::fs::read_to_string(reference_dir().join("REF-CAP-01.truth.json")).unwrap();
    let truth: Truth = serde_json::from_str(&text).unwrap();
    let aero = aero_from_file(&truth.case.aero, truth.case.mach_ref).unwrap();
    let ctx = rangefit::physics::FlightContext::new(
        &shot.body,
        &shot.atmosphere,
        shot.facility.gravity_m_s2,
    );
    let y_truth0 = truth.case.initial.state_vector();
    let t1 = shot.observations[0].t_s;
    let times: Vec<f64> = shot.observations.iter().map(|o| o.t_s).collect();
    let p = propagate(
        &ctx,
        &aero,
        truth.case.initial.t_s,
        y_truth0,
        &times,
        IntegratorSettings::default(),
    )
    .unwrap();
    let init = InitialStateFile::from_state(t1, &p.states[0]);
    let init_values = [
        init.x_m,
        init.y_m,
        init.z_m,
        init.vx_m_s,
        init.vy_m_s,
        init.vz_m_s,
        init.roll_deg,
        init.pitch_deg,
        init.yaw_deg,
        init.p_rad_s,
        init.q_rad_s,
        init.r_rad_s,
    ];
    let coefficients: Vec<CoefficientEstimate> = aero
        .terms
        .iter()
        .map(|t| {
            let sigma = 0.02 * t.value.abs() + 1e-3;
            CoefficientEstimate {
                name: t.name(),
                key: t.key(),
                coefficient: t.coefficient,
                alpha_power: t.alpha_power,
                mach_power: t.mach_power,
                alpha_form: t.alpha_form,
                alpha_deg: None,
                mach: None,
                value: t.value,
                sigma: Some(sigma),
                sigma_crb: Some(0.8 * sigma),
                ci95: Some([t.value - 2.0 * sigma, t.value + 2.0 * sigma]),
                fixed: false,
                at_bound: false,
                sigma_colored: None,
                sigma_data: None,
            }
        })
        .collect();
    let values: Vec<StateEstimate> = STATE_NAMES
        .iter()
        .zip(init_values)
        .map(|(n, v)| StateEstimate {
            name: n.to_string(),
            value: v,
            sigma: Some(1e-3 * v.abs().max(1e-3)),
            fixed: *n == "roll_deg" || *n == "p_rad_s",
        })
        .collect();
    // The fit names aerodynamic terms in the correlation matrix by key (`Cm.a1`).
    let mut names: Vec<String> = coefficients.iter().map(|c| c.key.clone()).collect();
    names.extend(
        STATE_NAMES
            .iter()
            .filter(|n| **n != "roll_deg" && **n != "p_rad_s")
            .map(|s| s.to_string()),
    );
    let n = names.len();
    let mut matrix = vec![vec![0.0; n]; n];
    for (i, row) in matrix.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = if i == j {
                1.0
            } else {
                // A smooth, symmetric, positive-definite pattern with strong neighbours.
                0.85f64.powi((i as i32 - j as i32).abs())
                    * if (i + j) % 3 == 0 { -1.0 } else { 1.0 }
            };
        }
    }
    let deg = 1f64.to_degrees();
    let mut stations = Vec::new();
    let (mut m_lo, mut m_hi, mut a_lo, mut a_hi, mut re_lo, mut re_hi) = (
        f64::INFINITY,
        0.0f64,
        f64::INFINITY,
        0.0f64,
        f64::INFINITY,
        0.0f64,
    );
    let mut chi2 = 0.0;
    let mut n_res = 0;
    for (k, (o, y)) in shot.observations.iter().zip(&p.states).enumerate() {
        let (roll, pitch, yaw) = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
        let model = [y[0], y[1], y[2], pitch, yaw, roll];
        let mut residual = [None; 6];
        let mut normalized = [None; 6];
        let mut sigma = [0.0; 6];
        for ch in Channel::ALL {
            let i = ch.index();
            let scale = if ch.is_angle() { deg } else { 1e3 };
            sigma[i] = o.sigma[i] * scale;
            if let Some(v) = o.get(ch) {
                let r = if ch.is_angle() {
                    wrap_pi(v - model[i])
                } else {
                    v - model[i]
                };
                residual[i] = Some(r * scale);
                normalized[i] = Some(r / o.sigma[i]);
                chi2 += (r / o.sigma[i]).powi(2);
                n_res += 1;
            }
        }
        let f = flow_angles(y, &ctx);
        m_lo = m_lo.min(f.mach);
        m_hi = m_hi.max(f.mach);
        a_lo = a_lo.min(f.alpha_t_rad * deg);
        a_hi = a_hi.max(f.alpha_t_rad * deg);
        re_lo = re_lo.min(ctx.reynolds(f.speed_m_s));
        re_hi = re_hi.max(ctx.reynolds(f.speed_m_s));
        stations.push(StationResidual {
            station: o.station.clone(),
            t_s: o.t_s,
            x_model_m: y[0],
            residual,
            normalized,
            sigma,
            flagged: if k == 9 {
                vec!["pitch_deg".into()]
            } else {
                vec![]
            },
            rejected: if k == 20 { vec!["y_m".into()] } else { vec![] },
            alpha_t_deg: f.alpha_t_rad * deg,
            mach: f.mach,
        });
    }
    let n_free = names.len();
    FitResult {
        tool: "rangefit test helper".into(),
        shot: shot.id.clone(),
        shot_file: shot.path.display().to_string(),
        facility: shot.facility.name.clone(),
        status: FitStatus::Converged,
        message: "built from the truth of the reference shot".into(),
        iterations: 0,
        mach_ref: truth.case.mach_ref,
        chi2,
        n_residuals: n_res,
        n_free,
        dof: n_res - n_free,
        reduced_chi2: chi2 / (n_res - n_free) as f64,
        coefficients,
        tables: vec![],
        initial_state: InitialStateEstimate { t_s: t1, values },
        residual_rms: ResidualRms {
            x_mm: Some(0.5),
            y_mm: Some(0.5),
            z_mm: Some(0.5),
            pitch_deg: Some(0.15),
            yaw_deg: Some(0.15),
            roll_deg: None,
        },
        correlation: Correlation { names, matrix },
        flags: vec![Flag {
            kind: FlagKind::HighCorrelation,
            message:
                "CAa0 and CAm1 are correlated at 0.85: a test flag long enough to wrap onto a \
                      second line of the title page so that wrapping is exercised as well."
                    .into(),
        }],
        mach_range: [m_lo, m_hi],
        reynolds_range: [re_lo, re_hi],
        alpha_t_range_deg: [a_lo, a_hi],
        stations,
        rejected: vec![],
        start: StartInfo::default(),
        history: vec![],
        body: shot.body,
        atmosphere: shot.atmosphere,
        gravity_m_s2: shot.facility.gravity_m_s2,
        elapsed_s: 0.0,
        stability: None,
        whiteness: None,
        selection: None,
        monte_carlo: None,
        trim: vec![],
        priors: vec![],
        prior_test: None,
    }
}

fn reference_shot() -> Shot {
    load_shot(&reference_dir().join("REF-CAP-01.toml")).unwrap()
}

/// PNG width and height from the IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// Page objects in a PDF written by pdf-writer (page dictionaries are not compressed).
fn count_pages(pdf: &[u8]) -> usize {
    let s = String::from_utf8_lossy(pdf);
    s.matches("/Type /Page").count() - s.matches("/Type /Pages").count()
}

fn pdftotext(path: &Path) -> Option<String> {
    let out = std::process::Command::new("pdftotext")
        .args(["-layout"])
        .arg(path)
        .arg("-")
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn report_writes_every_figure_and_the_pdf() {
    let shot = reference_shot();
    let fit = truth_fit(&shot);
    let dir = tempfile::tempdir().unwrap();
    // RANGEFIT_REPORT_KEEP=DIR keeps a copy of the report for looking at.
    if let Some(keep) = std::env::var_os("RANGEFIT_REPORT_KEEP") {
        write_shot_report(&fit, &shot, Path::new(&keep)).unwrap();
    }
    let files = write_shot_report(&fit, &shot, dir.path()).unwrap();

    // Every figure, named <shot>-<figure>.png, a real PNG of the stated size, not blank.
    assert_eq!(files.figures.len(), ShotFigure::ALL.len());
    for f in &files.figures {
        let name = f.path.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(name, format!("REF-CAP-01-{}.png", f.figure.slug()));
        let bytes = std::fs::read(&f.path).unwrap();
        assert_eq!(png_size(&bytes), (f.stats.width, f.stats.height), "{name}");
        // Not blank: axes, text and data cover a few per cent of the canvas in many colours.
        assert!(f.stats.ink_fraction > 0.02, "{name}: {:?}", f.stats);
        assert!(f.stats.distinct_colours > 8, "{name}: {:?}", f.stats);
        // The figures with a fitted curve show it (plotters lines are not anti-aliased).
        let has_curve = !matches!(f.figure, ShotFigure::Residuals | ShotFigure::Correlation);
        if has_curve {
            assert!(f.stats.fit_pixels > 1000, "{name}: {:?}", f.stats);
        }
    }
    // No temporaries left behind.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");

    // The PDF: title + tables, one page per figure, residual table (48 stations fit on one page).
    assert_eq!(
        files.pdf.file_name().unwrap().to_string_lossy(),
        "REF-CAP-01-report.pdf"
    );
    let bytes = std::fs::read(&files.pdf).unwrap();
    assert!(bytes.starts_with(b"%PDF-"));
    let pages = count_pages(&bytes);
    assert_eq!(pages, files.pdf_pages);
    // Title block, coefficient tables and statistics (flowing over 1–3 pages), one page per figure,
    // the dynamic-stability section (one table page and one page per stability figure), the
    // residual table (48 stations fit on one page).
    let stability = 1 + rangefit::report::stability::StabilityFigure::ALL.len();
    assert!(
        (1 + ShotFigure::ALL.len() + stability + 1..=3 + ShotFigure::ALL.len() + stability + 1)
            .contains(&pages),
        "{pages} pages"
    );
    assert!(
        String::from_utf8_lossy(&bytes).contains("/FontFile2"),
        "no embedded font"
    );

    // No text of any page (tables, key-value lines, figures' labels) is drawn over other text.
    if let Some(words) = pdf_words(&files.pdf) {
        let overlaps = overlapping_words(&words);
        assert!(overlaps.is_empty(), "overlapping words: {overlaps:?}");
    }
    match pdftotext(&files.pdf) {
        None => eprintln!(
            "note: pdftotext not found, PDF text not checked (apt-get install poppler-utils)"
        ),
        Some(text) => {
            assert!(text.contains("Shot report: REF-CAP-01"), "title missing");
            for c in &fit.coefficients {
                assert!(text.contains(&c.name), "term {} missing", c.name);
                let (v, s) = format_estimate(c.value, c.sigma);
                assert!(text.contains(&v), "value {v} of {} missing", c.name);
                assert!(text.contains(&s), "sigma {s} of {} missing", c.name);
            }
            for s in [
                "S001",
                "S048",
                "Figure 1.",
                "Figure 8.",
                "downrange distance X (m)",
            ] {
                assert!(text.contains(s), "'{s}' missing from the PDF text");
            }
            // Page by page (pdftotext ends each page with a form feed).
            let by_page: Vec<&str> = text.split('\u{c}').take(pages).collect();
            assert_eq!(by_page.len(), pages);
            assert!(by_page[0].contains("Shot report: REF-CAP-01"));
            let front = by_page
                .iter()
                .position(|p| p.contains("Figure 1."))
                .expect("a page with Figure 1");
            let front_text = by_page[..front].concat();
            for s in [
                "Aerodynamic coefficients",
                "Initial state",
                "Fit statistics",
                "Flags",
            ] {
                assert!(front_text.contains(s), "'{s}' not before the figures");
            }
            for (k, f) in ShotFigure::ALL.iter().enumerate() {
                // Captions are page text; titles are drawn by plotters into the figure.
                let page = by_page[front + k];
                assert!(
                    page.contains(&format!("Figure {}.", k + 1)),
                    "page {}",
                    front + k + 1
                );
                let first_word = f.title().split(':').next().unwrap();
                assert!(
                    page.contains(first_word),
                    "page {}: '{first_word}'",
                    front + k + 1
                );
            }
            // Then the dynamic-stability section: its table page and its three figures.
            let st = front + ShotFigure::ALL.len();
            assert!(by_page[st].contains("Dynamic stability"), "page {}", st + 1);
            for k in 1..stability {
                let n = ShotFigure::ALL.len() + k;
                assert!(
                    by_page[st + k].contains(&format!("Figure {n}.")),
                    "page {}",
                    st + k + 1
                );
            }
            assert_eq!(front + ShotFigure::ALL.len() + stability + 1, pages);
            assert!(by_page[pages - 1].contains("Residuals per station"));
        }
    }
}

#[test]
fn pages_are_opaque_and_parse() {
    let shot = reference_shot();
    let fit = truth_fit(&shot);
    let d = ReportData::new(&fit, &shot).unwrap();
    let pages = rangefit::report::report_pages(&d, [2024, 1, 2, 3, 4, 5]).unwrap();
    for (i, p) in pages.iter().enumerate() {
        // Each translucent element would become its own PDF transparency group (bloat).
        assert_eq!(
            pdf::translucent_elements(p),
            0,
            "page {} is translucent",
            i + 1
        );
    }
    let bytes = pdf::assemble(
        &pages.into_iter().map(pdf::Page::a4).collect::<Vec<_>>(),
        &pdf::DocumentInfo::default(),
    )
    .unwrap();
    // Opaque vector pages with font subsets stay small (measured ~0.4 MB for this shot).
    assert!(bytes.len() < 2_000_000, "{} bytes", bytes.len());
}

#[test]
fn envelope_follows_the_growing_amplitude() {
    // REF-CAP-01's amplitude grows to ~12.6 deg (reference-shots/README.md).
    let shot = reference_shot();
    let fit = truth_fit(&shot);
    let d = ReportData::new(&fit, &shot).unwrap();
    let peaks = &d.envelope.peaks;
    assert!(peaks.len() >= 4, "{} peaks", peaks.len());
    let first = peaks.first().unwrap().alpha_t_rad.to_degrees();
    let last = peaks.last().unwrap().alpha_t_rad.to_degrees();
    assert!(last > 1.5 * first && last > 11.0, "{first} -> {last}");
    // Every peak is at least the fitted α_t at every station next to it in time.
    let max_station = d
        .stations
        .iter()
        .map(|s| s.model.alpha_t_rad)
        .fold(0.0, f64::max);
    let max_peak = peaks.iter().map(|p| p.alpha_t_rad).fold(0.0, f64::max);
    assert!(max_peak >= max_station - 1e-6);
}

#[test]
fn coefficient_band_is_the_delta_method() {
    let shot = reference_shot();
    let fit = truth_fit(&shot);
    let d = ReportData::new(&fit, &shot).unwrap();
    let cm = d
        .curves
        .iter()
        .find(|c| c.coefficient == rangefit::physics::Coefficient::Cm)
        .unwrap();
    // Cm = Cma1 α + Cma3 α³: var = α² σ1² + α⁶ σ3² + 2 α⁴ ρ σ1 σ3.
    let t1 = fit.coefficients.iter().find(|c| c.name == "Cma1").unwrap();
    let t3 = fit.coefficients.iter().find(|c| c.name == "Cma3").unwrap();
    let i1 = fit
        .correlation
        .names
        .iter()
        .position(|n| n == "Cm.a1")
        .unwrap();
    let i3 = fit
        .correlation
        .names
        .iter()
        .position(|n| n == "Cm.a3")
        .unwrap();
    let rho = fit.correlation.matrix[i1][i3];
    let (s1, s3) = (t1.sigma.unwrap(), t3.sigma.unwrap());
    let k = cm.alpha_t_deg.len() / 2;
    let a = cm.alpha_t_deg[k].to_radians();
    let var = a * a * s1 * s1 + a.powi(6) * s3 * s3 + 2.0 * a.powi(4) * rho * s1 * s3;
    // Same arithmetic in another order: rounding only.
    assert!((cm.sigma[k] - var.sqrt()).abs() <= 1e-12 * var.sqrt().max(1e-300));
    assert!((cm.value[k] - (t1.value * a + t3.value * a.powi(3))).abs() < 1e-14);
    assert_eq!(cm.sigma[0], 0.0, "no variance at α_t = 0 for odd terms");
}

#[test]
fn report_command_finds_the_shot_beside_the_result() {
    let shot = reference_shot();
    let mut fit = truth_fit(&shot);
    let dir = tempfile::tempdir().unwrap();
    // Results moved together with their shot files: the recorded path is relative and only
    // resolves beside the JSON.
    for f in ["REF-CAP-01.toml", "REF-CAP-01.csv", "ref-arf-207m.toml"] {
        std::fs::copy(reference_dir().join(f), dir.path().join(f)).unwrap();
    }
    fit.shot_file = "no/such/dir/REF-CAP-01.toml".into();
    let json = dir.path().join("REF-CAP-01.fit.json");
    std::fs::write(&json, serde_json::to_string_pretty(&fit).unwrap()).unwrap();
    let resolved = rangefit::app::report::resolve_shot_file(&json, &fit.shot_file).unwrap();
    assert_eq!(resolved, dir.path().join("REF-CAP-01.toml"));

    let out = dir.path().join("out");
    let code = rangefit::cli::report::run(rangefit::cli::report::ReportArgs {
        fit: json.clone(),
        out: Some(out.clone()),
        shot: None,
        estimate: None,
        up_to: None,
        allow_unconverged: false,
    })
    .unwrap();
    assert_eq!(code, std::process::ExitCode::SUCCESS);
    assert!(out.join("REF-CAP-01-report.pdf").is_file());
    for f in ShotFigure::ALL {
        assert!(out.join(format!("REF-CAP-01-{}.png", f.slug())).is_file());
    }

    // A shot file that is nowhere: the message names the result and what was tried.
    fit.shot_file = "missing.toml".into();
    std::fs::write(&json, serde_json::to_string(&fit).unwrap()).unwrap();
    let err = rangefit::cli::report::run(rangefit::cli::report::ReportArgs {
        fit: json.clone(),
        out: Some(out),
        shot: None,
        estimate: None,
        up_to: None,
        allow_unconverged: false,
    })
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("REF-CAP-01.fit.json") && err.contains("missing.toml"),
        "{err}"
    );
    assert!(err.contains("--shot"), "{err}");
}

/// A real fit of the other reference shot (the Basic Finner: stiff, many short pitch cycles,
/// roll not measured), reported end to end; prints the report time.
#[test]
fn report_of_a_fitted_reference_shot() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shot = load_shot(&reference_dir().join("REF-FIN-01.toml")).unwrap();
    let config =
        rangefit::fit::FitConfig::load(&root.join("tests/data/ref-fin-01.fit.toml")).unwrap();
    let fit = rangefit::fit::fit_shot(&shot, &config).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let files = write_shot_report(&fit, &shot, dir.path()).unwrap();
    eprintln!(
        "REF-FIN-01: fit {:.2} s, report {:.3} s ({} pages)",
        fit.elapsed_s,
        t.elapsed().as_secs_f64(),
        files.pdf_pages
    );
    if let Some(keep) = std::env::var_os("RANGEFIT_REPORT_KEEP") {
        write_shot_report(&fit, &shot, Path::new(&keep)).unwrap();
    }
    for f in &files.figures {
        assert!(f.stats.ink_fraction > 0.02, "{:?}: {:?}", f.figure, f.stats);
    }
    // The dense curve resolves every α_t cycle: consecutive extrema are ≥ 20 samples apart.
    let d = ReportData::new(&fit, &shot).unwrap();
    let n_ext = d.envelope.peaks.len() + d.envelope.troughs.len();
    assert!(n_ext > 4, "{n_ext} extrema");
    assert!(d.dense.samples.len() / (n_ext + 1) >= 20);
    if let Some(text) = pdftotext(&files.pdf) {
        for c in fit.coefficients.iter().filter(|c| !c.fixed) {
            let (v, _) = format_estimate(c.value, c.sigma);
            assert!(
                text.contains(&c.name) && text.contains(&v),
                "{} = {v} missing",
                c.name
            );
        }
    }
}

/// A word of `pdftotext -bbox` output: its box (pt) and text.
#[derive(Debug, Clone)]
struct Word {
    page: usize,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    text: String,
}

/// The words of a PDF with their boxes, from `pdftotext -bbox` (poppler's own text layout, apart
/// from the kit's measurement); `None` without pdftotext.
fn pdf_words(path: &Path) -> Option<Vec<Word>> {
    let out = std::process::Command::new("pdftotext")
        .arg("-bbox")
        .arg(path)
        .arg("-")
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let html = String::from_utf8_lossy(&out.stdout).into_owned();
    let attr = |s: &str, name: &str| -> f64 {
        let k = s.find(&format!("{name}=\"")).expect("attribute") + name.len() + 2;
        s[k..].split('"').next().unwrap().parse().unwrap()
    };
    let mut words = Vec::new();
    for (p, page) in html.split("<page ").skip(1).enumerate() {
        for w in page.split("<word ").skip(1) {
            let (head, rest) = w.split_once('>').unwrap();
            let text = rest.split("</word>").next().unwrap();
            words.push(Word {
                page: p + 1,
                x0: attr(head, "xMin"),
                y0: attr(head, "yMin"),
                x1: attr(head, "xMax"),
                y1: attr(head, "yMax"),
                text: text
                    .replace("&amp;", "&")
                    .replace("&lt;", "<")
                    .replace("&gt;", ">")
                    .replace("&quot;", "\""),
            });
        }
    }
    Some(words)
}

/// Pairs of words of one page whose boxes overlap by more than `OVERLAP_PT` both ways.
fn overlapping_words(words: &[Word]) -> Vec<(String, String, usize)> {
    // Glyph boxes of neighbouring lines touch (ascender over descender) by a fraction of a
    // point; text drawn over other text overlaps by whole glyphs (several pt).
    const OVERLAP_PT: f64 = 0.5;
    let mut out = Vec::new();
    for (i, a) in words.iter().enumerate() {
        for b in &words[i + 1..] {
            let ox = a.x1.min(b.x1) - a.x0.max(b.x0);
            let oy = a.y1.min(b.y1) - a.y0.max(b.y0);
            if a.page == b.page && ox > OVERLAP_PT && oy > OVERLAP_PT {
                out.push((a.text.clone(), b.text.clone(), a.page));
            }
        }
    }
    out
}

/// The kit's table measures its cells and wraps what does not fit: a groups table whose shot
/// lists, names and statuses are far wider than their columns (and a title wider than the page)
/// renders with no two words over each other, and with every word of every cell on the page.
#[test]
fn table_cells_wrap_and_never_overlap() {
    use rangefit::report::kit::document::{Document, MARGIN_X, SMALL};
    use rangefit::report::kit::{Align, Cell, Column};
    let x = |f: f64| MARGIN_X + f;
    let mut doc = Document::new("table layout test");
    doc.title("A title much longer than the width of the page, which must wrap onto a second line");
    let cols = [
        Column::new("group", x(0.0), Align::Left),
        Column::new("formed by", x(190.0), Align::Left),
        Column::new("shots", x(330.0), Align::Left),
        Column::new("status", x(580.0), Align::Left),
        Column::new("Mach", x(780.0), Align::Right),
        Column::new("\u{3c7}\u{b2}_\u{3bd}", x(870.0), Align::Right),
    ];
    // Odd-numbered shots: no run to abbreviate, so the list must wrap.
    let long_list = (1..=23)
        .step_by(2)
        .map(|k| format!("SHOT-{k:03}"))
        .collect::<Vec<_>>()
        .join(", ");
    let rows: Vec<Vec<Cell>> = (0..6)
        .map(|i| {
            vec![
                format!("a long group name number {i} of the campaign").into(),
                "Mach-bin rule 1 of the campaign file".into(),
                long_list.clone().into(),
                "not converged (maximum iterations)".into(),
                "1.47\u{2013}3.50".into(),
                "1.011".into(),
            ]
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
    // A word wider than its column is broken inside, not drawn over its neighbour.
    let cols = [
        Column::new("id", x(0.0), Align::Left),
        Column::new("value", x(200.0), Align::Right),
    ];
    let rows = vec![vec![
        "ABCDEFGHIJKLMNOPQRSTUVWXYZABCDEFGHIJ".into(),
        "-0.120021".into(),
    ]];
    doc.table(&cols, &rows, SMALL);
    let pages = doc.finish("2024-01-02 03:04:05 UTC");
    let bytes = pdf::assemble(
        &pages.into_iter().map(pdf::Page::a4).collect::<Vec<_>>(),
        &pdf::DocumentInfo {
            title: "t".into(),
            ..pdf::DocumentInfo::default()
        },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tables.pdf");
    std::fs::write(&path, &bytes).unwrap();
    let Some(words) = pdf_words(&path) else {
        eprintln!(
            "note: pdftotext not found, table layout not checked (apt-get install poppler-utils)"
        );
        return;
    };
    let overlaps = overlapping_words(&words);
    assert!(overlaps.is_empty(), "overlapping words: {overlaps:?}");
    // Nothing was lost to the wrapping: every word of the shot list is there, six times.
    for k in (1..=23).step_by(2) {
        let id = format!("SHOT-{k:03}");
        let n = words
            .iter()
            .filter(|w| w.text.trim_end_matches(',') == id)
            .count();
        assert_eq!(n, 6, "{id}");
    }
    // The long shot lists did wrap: a shot list line holds fewer than the 12 ids.
    let first_row_y = words
        .iter()
        .find(|w| w.text.starts_with("SHOT-001"))
        .map(|w| w.y0)
        .unwrap();
    let on_first_line = words
        .iter()
        .filter(|w| w.text.starts_with("SHOT-") && (w.y0 - first_row_y).abs() < 1.0)
        .count();
    assert!(on_first_line < 12, "{on_first_line} ids on one line");
    // The title's last word and the unbreakable word's pieces are present.
    assert!(words.iter().any(|w| w.text == "line"));
    let letters: String = words
        .iter()
        .filter(|w| w.text.chars().all(|c| c.is_ascii_uppercase()) && w.text.len() > 3)
        .map(|w| w.text.as_str())
        .collect();
    assert!(
        letters.contains("ABCDEFGHIJKLMNOPQRSTUVWXYZABCDEFGHIJ"),
        "{letters}"
    );
}

/// The typed flag kinds and state parameters keep the result file's strings: flag kinds in snake
/// case (an unknown one reads as `other` instead of failing), state names with their units.
#[test]
fn typed_kinds_keep_the_file_names() {
    use rangefit::fit::StateParam;
    let f = Flag {
        kind: FlagKind::HighCorrelation,
        message: "m".into(),
    };
    assert_eq!(
        serde_json::to_string(&f).unwrap(),
        r#"{"kind":"high_correlation","message":"m"}"#
    );
    let read: Flag = serde_json::from_str(r#"{"kind":"few_stations","message":"m"}"#).unwrap();
    assert_eq!(read.kind, FlagKind::Other);
    assert_eq!(FlagKind::NotConverged.to_string(), "not_converged");
    let names: Vec<&str> = StateParam::ALL.iter().map(|p| p.name()).collect();
    assert_eq!(names, STATE_NAMES);
    for p in StateParam::ALL {
        assert_eq!(StateParam::from_name(p.name()), Some(p));
        assert_eq!(p.in_degrees(), p.name().ends_with("_deg"));
        assert!((p.from_si(p.to_si(12.5)) - 12.5).abs() < 1e-12);
    }
}

/// `rangefit report --up-to` asks the stability pages the question `rangefit stability --up-to`
/// asks: the same range, said as asked, and the same answer as the analysis with that range.
#[test]
fn the_reports_stability_pages_ask_the_question_given() {
    use rangefit::analysis::stability::result::StabilitySource;
    use rangefit::analysis::stability::{analyse, AnalysisSettings, QuestionSettings};
    let shot = reference_shot();
    let fit = truth_fit(&shot);
    let mut d = ReportData::new(&fit, &shot).unwrap();
    let default = rangefit::report::report_pages(&d, [2024, 1, 2, 3, 4, 5])
        .unwrap()
        .concat();
    d.up_to_deg = Some(35.0);
    let asked = rangefit::report::report_pages(&d, [2024, 1, 2, 3, 4, 5])
        .unwrap()
        .concat();
    assert!(asked.contains("as asked (--up-to)"));
    assert!(!default.contains("as asked (--up-to)"));
    let r = analyse(
        &StabilitySource::of_fit(&fit),
        &AnalysisSettings {
            question: QuestionSettings {
                up_to_deg: Some(35.0),
                ..Default::default()
            },
            ..Default::default()
        },
    );
    let q = r.limit_cycle_question.as_ref().unwrap();
    assert_eq!(q.up_to_deg, 35.0);
    for a in &r.limit_cycles_answer {
        // The statement's opening (the figures' text is split at its line breaks).
        let opening: String = a.statement.chars().take(30).collect();
        assert!(asked.contains(&opening), "{opening}");
    }
}

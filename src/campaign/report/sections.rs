//! The text sections of the campaign report, one function per section, in report order.

use super::data::CampaignData;
use crate::campaign::database::{AeroDatabase, SourceKind, COEFFICIENTS};
use crate::campaign::run::{GroupOrigin, Outcome};
use crate::fit::result::group::{GroupFitResult, RepeatabilityTerm, Uncertainty};
use crate::report::kit::document::{Document, BODY, HEADING, MARGIN_X, PAGE_W, SMALL};
use crate::report::kit::format::{
    coefficient_name, date_string, format_estimate, format_number, id_list, range_dash,
    value_to_sigma, Symbol,
};
use crate::report::kit::table::{Cell, Column};
use crate::report::kit::Align;

/// The text pages before the figures.
pub fn front_pages(doc: &mut Document, d: &CampaignData, made: [u16; 6]) {
    title_block(doc, d, made);
    shots_section(doc, d);
    groups_section(doc, d);
    failures_section(doc, d);
    group_terms_section(doc, d);
}

/// The pages after the figures: the aerodynamic database and where each Mach point comes from.
pub fn database_pages(
    doc: &mut Document,
    db: &AeroDatabase,
    step: (f64, f64),
    uncertainty: Uncertainty,
) {
    if database_section(doc, db, step, uncertainty) {
        database_sources_section(doc, db);
    }
}

/// Title, what made the report, the campaign description and overview.
fn title_block(doc: &mut Document, d: &CampaignData, made: [u16; 6]) {
    let run = d.run;
    let c = &run.campaign;
    doc.title(&format!("Campaign report: {}", c.name));
    doc.paragraph(
        &format!(
            "Made {} by rangefit {} from {}.",
            date_string(made),
            env!("CARGO_PKG_VERSION"),
            c.path.display()
        ),
        BODY,
        true,
    );
    if !c.description.is_empty() {
        doc.paragraph(&c.description, BODY, false);
    }
    let n_ok = run.shots.iter().filter(|s| s.outcome.is_success()).count();
    let g_ok = run.groups.iter().filter(|g| g.outcome.is_success()).count();
    let kv: Vec<(String, String)> = vec![
        (
            "shots".into(),
            format!("{} files, {n_ok} converged", run.shots.len()),
        ),
        (
            "groups".into(),
            format!(
                "{} formed ({} explicit, {} by Mach-bin rules), {g_ok} converged",
                run.groups.len(),
                run.groups
                    .iter()
                    .filter(|g| g.origin == GroupOrigin::Explicit)
                    .count(),
                run.groups
                    .iter()
                    .filter(|g| g.origin != GroupOrigin::Explicit)
                    .count()
            ),
        ),
        (
            "fit configuration".into(),
            c.config.path.as_ref().map_or(
                "built-in default (CA.a0, CN.a1, Cm.a1, Cmqs.a0)".into(),
                |p| c.display_path(p),
            ),
        ),
        (
            "per-shot overrides".into(),
            if c.overrides.is_empty() {
                "none".into()
            } else {
                c.overrides
                    .iter()
                    .map(|(id, s)| {
                        format!(
                            "{id}: {}",
                            s.path
                                .as_ref()
                                .map_or("default".into(), |p| c.display_path(p))
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        ),
    ];
    doc.key_values(&kv, MARGIN_X + 230.0);
}

/// One row per shot: status, Mach, α_t, Re, χ², rms, iterations.
fn shots_section(doc: &mut Document, d: &CampaignData) {
    let run = d.run;
    doc.heading("Shots");
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("shot", x(0.0), Align::Left),
        Column::new("status", x(100.0), Align::Left),
        Column::new("Mach", x(330.0), Align::Right),
        Column::new("\u{3b1}_t (deg)", x(450.0), Align::Right),
        Column::new("Re (10\u{2076})", x(570.0), Align::Right),
        Column::new("\u{3c7}\u{b2}_\u{3bd}", x(650.0), Align::Right),
        Column::new("rms \u{3b8}, \u{3c8} (deg)", x(800.0), Align::Right),
        Column::new("iter.", x(870.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = run
        .shots
        .iter()
        .map(|s| {
            let f = s.fit.as_ref();
            let status = match (s.outcome, f) {
                (Outcome::NotConverged, Some(f)) => f.status.to_string(),
                (o, _) => Outcome::as_str(o).into(),
            };
            vec![
                s.id().into(),
                status.into(),
                range_dash(f.map(|f| f.mach_range), 2).into(),
                range_dash(f.map(|f| f.alpha_t_range_deg), 1).into(),
                range_dash(
                    f.map(|f| [f.reynolds_range[0] / 1e6, f.reynolds_range[1] / 1e6]),
                    2,
                )
                .into(),
                f.map_or("\u{2013}".into(), |f| format!("{:.3}", f.reduced_chi2))
                    .into(),
                f.map_or("\u{2013}".into(), |f| {
                    let r = &f.residual_rms;
                    let g = |v: Option<f64>| v.map_or("\u{2013}".into(), |v| format!("{v:.3}"));
                    format!("{}, {}", g(r.pitch_deg), g(r.yaw_deg))
                })
                .into(),
                f.map_or(String::new(), |f| f.iterations.to_string()).into(),
            ]
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
}

/// One row per group: how it was formed, its shots, status, Mach, χ².
fn groups_section(doc: &mut Document, d: &CampaignData) {
    let run = d.run;
    let x = |f: f64| MARGIN_X + f;
    doc.heading("Groups (multiple fits)");
    doc.paragraph(
        "Each group fits its shots together: shared aerodynamic terms, each shot its own initial \
         state, started from the single-shot fits. In the tables of shared terms below, best \
         single \u{3c3} is the smallest \u{3c3} of the term among the members' single-shot fits, \
         and gain is best single \u{3c3} / group \u{3c3}.",
        BODY,
        true,
    );
    let cols = [
        Column::new("group", x(0.0), Align::Left),
        Column::new("formed by", x(190.0), Align::Left),
        Column::new("shots", x(330.0), Align::Left),
        Column::new("status", x(580.0), Align::Left),
        Column::new("Mach", x(780.0), Align::Right),
        Column::new("\u{3c7}\u{b2}_\u{3bd}", x(870.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = run
        .groups
        .iter()
        .map(|g| {
            let r = g.result.as_ref();
            vec![
                g.name.clone().into(),
                match &g.origin {
                    GroupOrigin::Explicit => "campaign file".to_string(),
                    GroupOrigin::MachBin { rule, .. } => format!("Mach-bin rule {}", rule + 1),
                }
                .into(),
                id_list(&g.shots).into(),
                Outcome::as_str(g.outcome).into(),
                range_dash(r.map(|r| r.mach_range), 2).into(),
                r.map_or("\u{2013}".into(), |r| format!("{:.3}", r.reduced_chi2))
                    .into(),
            ]
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
}

/// Failures, warnings and shots not drawn.
fn failures_section(doc: &mut Document, d: &CampaignData) {
    let run = d.run;
    let failures = run.failures();
    doc.heading("Failures and warnings");
    if failures.is_empty() && run.warnings.is_empty() && d.not_drawn.is_empty() {
        doc.paragraph("None: every shot and group converged.", BODY, false);
    }
    for f in &failures {
        doc.paragraph(f, BODY, false);
    }
    for w in &run.warnings {
        doc.paragraph(&format!("warning: {w}"), BODY, false);
    }
    for (id, e) in &d.not_drawn {
        doc.paragraph(&format!("{id}: not drawn: {e}"), BODY, false);
    }
}

/// Terms listed by name in a repeatability sentence at most (the table has them all).
const SCATTER_TERMS_LISTED: usize = 4;

/// The shot-to-shot scatter of a group in a sentence (`fit::result::group::Repeatability`): the
/// terms whose τ interval excludes 0, or that none does, and which σ the downstream products take.
fn repeatability_sentence(r: &GroupFitResult, asked: Uncertainty) -> String {
    let used = r.shared_terms(asked).used;
    let Some(rep) = r.repeatability.as_ref() else {
        return format!(
            " No shot-to-shot scatter was estimated (fewer than two members' single fits give a \
             covariance of the shared terms); the database, figures and stability take {}.",
            used.describe()
        );
    };
    let mut scattered: Vec<&RepeatabilityTerm> =
        rep.terms.iter().filter(|t| t.tau_ci95[0] > 0.0).collect();
    scattered.sort_by(|a, b| b.i2.total_cmp(&a.i2));
    let few = if rep.members.len() < 3 {
        format!(
            " (from {} members \u{3c4} is poorly determined: see its interval)",
            rep.members.len()
        )
    } else {
        String::new()
    };
    let what = if scattered.is_empty() {
        format!(
            "every shared term is consistent with no scatter between shots (each \u{3c4}'s 95\u{a0}% \
             interval reaches 0){few}"
        )
    } else {
        let listed: Vec<String> = scattered
            .iter()
            .take(SCATTER_TERMS_LISTED)
            .map(|t| {
                format!(
                    "{} (\u{3c4}\u{a0}=\u{a0}{}, 95\u{a0}% {}\u{2013}{}, I\u{b2}\u{a0}=\u{a0}{:.0}\u{a0}%, \
                     \u{3c3} total {:.1}\u{d7} statistical)",
                    t.key,
                    format_number_short(t.tau),
                    format_number_short(t.tau_ci95[0]),
                    format_number_short(t.tau_ci95[1]),
                    100.0 * t.i2,
                    t.sigma_statistical
                        .filter(|s| *s > 0.0)
                        .map_or(1.0, |s| t.sigma_total / s)
                )
            })
            .collect();
        let more = scattered.len().saturating_sub(SCATTER_TERMS_LISTED);
        format!(
            "the members scatter beyond their \u{3c3}'s in {}{}{few}",
            listed.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )
    };
    format!(
        " Shot-to-shot scatter (random effects on {} members' single fits, REML): {what}. The \
         database, figures and stability take {}.",
        rep.members.len(),
        used.describe()
    )
}

/// Three significant digits, for a value in running text.
fn format_number_short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        return format!("{v:.2e}");
    }
    format!("{v:.*}", (2 - mag).max(0) as usize)
}

/// Each group's shared terms against the best single-shot σ of its members.
fn group_terms_section(doc: &mut Document, d: &CampaignData) {
    let run = d.run;
    let x = |f: f64| MARGIN_X + f;
    // Group terms against the best single-shot σ of their members.
    for g in &run.groups {
        let Some(r) = g.result.as_ref() else { continue };
        // Keep a group's heading, note and table on one page.
        doc.ensure(
            HEADING * 3.0
                + 7.0 * BODY * 1.45
                + (r.coefficients.len() + 2) as f64 * SMALL * 1.45
                + 20.0,
        );
        doc.heading(&format!("Group {}: shared terms", g.name));
        // The members' agreement before the joint fit (fit::result::group::Consistency).
        let consistency = r.consistency.map_or(String::new(), |c| {
            format!(
                " Members' single fits about their information-weighted mean: \u{3c7}\u{b2} = {:.1} \
                 on {} dof (z\u{a0}=\u{a0}{:.1}): {}.",
                c.chi2,
                c.dof,
                c.z,
                if c.inconsistent() {
                    "inconsistent, no one set of these terms describes them all"
                } else {
                    "consistent"
                }
            )
        });
        let scatter = repeatability_sentence(r, d.run.campaign.uncertainty);
        doc.paragraph(
            &format!(
                "{} shots ({}), Mach {:.2} to {:.2}, \u{3b1}_t {:.1} to {:.1} deg, M_ref = {}, \
                 {}, {} iterations.{consistency}{scatter}",
                r.shots.len(),
                r.shots.join(", "),
                r.mach_range[0],
                r.mach_range[1],
                r.alpha_t_range_deg[0],
                r.alpha_t_range_deg[1],
                format_number(r.mach_ref),
                r.status,
                r.iterations
            ),
            BODY,
            true,
        );
        let cols = [
            Column::new("term", x(0.0), Align::Left),
            Column::new("key", x(95.0), Align::Left),
            Column::new("joint value", x(300.0), Align::Right),
            Column::new("\u{3c3} stat.", x(385.0), Align::Right),
            Column::new("\u{3c4}", x(465.0), Align::Right),
            Column::new("RE value", x(575.0), Align::Right),
            Column::new("\u{3c3} total", x(660.0), Align::Right),
            Column::new("best single \u{3c3}", x(790.0), Align::Right),
            Column::new("gain", x(860.0), Align::Right),
        ];
        let rows: Vec<Vec<Cell>> = r
            .coefficients
            .iter()
            .map(|t| {
                let (v, s) = format_estimate(t.value, t.sigma.filter(|_| !t.fixed));
                let best = g
                    .shots
                    .iter()
                    .filter_map(|id| run.shot(id)?.converged_fit()?.term(&t.key)?.sigma)
                    .fold(f64::INFINITY, f64::min);
                let (best_s, gain) = match (best.is_finite(), t.sigma) {
                    (true, Some(gs)) if gs > 0.0 => (
                        format_estimate(best, Some(best)).1,
                        format!("{:.1}\u{d7}", best / gs),
                    ),
                    (true, _) => (format_estimate(best, Some(best)).1, String::new()),
                    _ => (String::new(), String::new()),
                };
                let rep = r.repeatability.as_ref().and_then(|rep| rep.term(&t.key));
                let (tau, re, total) =
                    rep.map_or((String::new(), String::new(), String::new()), |e| {
                        let (re, total) = format_estimate(e.value, Some(e.sigma_total));
                        (format_number_short(e.tau), re, total)
                    });
                vec![
                    t.name.clone().into(),
                    t.key.clone().into(),
                    v.into(),
                    s.into(),
                    tau.into(),
                    re.into(),
                    total.into(),
                    best_s.into(),
                    gain.into(),
                ]
            })
            .collect();
        doc.table(&cols, &rows, SMALL);
        if let Some(test) = &r.prior_test {
            doc.space(6.0);
            doc.ensure(BODY * 6.0 + Document::table_height(r.priors.len(), SMALL));
            doc.paragraph(
                &format!("Group {}: its priors and what the range added.", g.name),
                BODY,
                true,
            );
            crate::report::sections::priors_block(doc, &r.priors, test, &r.coefficients);
        }
    }
}

/// The database: one table per coefficient (blocks of Mach columns); false when it is empty.
fn database_section(
    doc: &mut Document,
    db: &AeroDatabase,
    step: (f64, f64),
    uncertainty: Uncertainty,
) -> bool {
    doc.break_page();
    doc.heading("Aerodynamic database");
    doc.paragraph(
        &format!(
            "C_A, C_N, C_m and C_mqs on an \u{3b1}_t \u{d7} Mach grid (steps {} deg and {}), also \
             written to database.csv with the 1\u{3c3} of every cell. At each Mach point the fit \
             used is a converged fit whose Mach range contains the point: group fits first, then \
             the fit with the nearest mean Mach. Its model is evaluated at the \u{3b1}_t points \
             within the \u{3b1}_t range its stations covered (widened by half a step); \
             \u{2013}: no fit covers the cell (no extrapolation). A group's cells take {}.",
            format_number(step.1),
            format_number(step.0),
            uncertainty.describe()
        ),
        BODY,
        true,
    );
    if db.mach.is_empty() {
        doc.paragraph("No converged fit: the database is empty.", BODY, false);
        return false;
    }
    // Columns: α_t, then one per Mach point (as many as fit; further Mach points continue in a
    // second block).
    let per_block = 9usize;
    let x0 = MARGIN_X + 70.0;
    for (ic, c) in COEFFICIENTS.iter().enumerate() {
        for (b, chunk) in (0..db.mach.len())
            .collect::<Vec<_>>()
            .chunks(per_block)
            .enumerate()
        {
            let w = (PAGE_W - MARGIN_X - x0) / per_block as f64;
            let mut cols = vec![Column::new("\u{3b1}_t \\ M", MARGIN_X, Align::Left)];
            for (k, &im) in chunk.iter().enumerate() {
                cols.push(Column::new(
                    &format!("{:.2}", db.mach[im]),
                    x0 + (k as f64 + 1.0) * w - 8.0,
                    Align::Right,
                ));
            }
            let rows: Vec<Vec<Cell>> = db
                .alpha_t_deg
                .iter()
                .enumerate()
                .map(|(ia, a)| {
                    let mut r: Vec<Cell> = vec![format!("{} deg", format_number(*a)).into()];
                    for &im in chunk {
                        r.push(match db.cells[ic][ia][im] {
                            Some(cell) => value_to_sigma(cell.value, cell.sigma).into(),
                            None => "\u{2013}".into(),
                        });
                    }
                    r
                })
                .collect();
            doc.heading(&format!(
                "{}{}",
                coefficient_name(*c, Symbol::Subscript),
                if b > 0 { " (continued)" } else { "" }
            ));
            doc.table(&cols, &rows, SMALL);
        }
    }
    true
}

/// The fit used at each Mach point of the database.
fn database_sources_section(doc: &mut Document, db: &AeroDatabase) {
    doc.heading("Fit used at each Mach point");
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("Mach", x(0.0), Align::Left),
        Column::new("fit", x(120.0), Align::Left),
        Column::new("kind", x(420.0), Align::Left),
        Column::new("\u{3b1}_t covered (deg)", x(780.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = db
        .mach
        .iter()
        .zip(&db.sources)
        .map(|(m, s)| match s {
            Some(s) => vec![
                format!("{m:.2}").into(),
                s.name.clone().into(),
                match s.kind {
                    SourceKind::Group => "group (multiple fit)",
                    SourceKind::Single => "single shot",
                }
                .into(),
                format!(
                    "{:.1} to {:.1}",
                    s.alpha_t_cover_deg[0].max(0.0),
                    s.alpha_t_cover_deg[1]
                )
                .into(),
            ],
            None => vec![
                format!("{m:.2}").into(),
                "none".into(),
                String::new().into(),
                String::new().into(),
            ],
        })
        .collect();
    doc.table(&cols, &rows, SMALL);
}

//! What the campaign report shows, computed once.

use crate::analysis::stability::result::StabilitySource;
use crate::campaign::database::{sources, AeroDatabase, FitSource, SourceKind};
use crate::campaign::run::{CampaignRun, GroupOrigin};
use crate::physics::Coefficient;
use crate::report::kit::format::format_number;
use crate::report::stability::AmplitudeOverlay;
use crate::report::ReportData;

/// What the campaign report draws, computed once.
pub struct CampaignData<'a> {
    /// The run.
    pub run: &'a CampaignRun,
    /// The converged fits as coefficient sources (groups first).
    pub sources: Vec<FitSource<'a>>,
    /// Whether each source is an explicit group (same order as `sources`).
    pub explicit: Vec<bool>,
    /// The dense fitted flight and measured flow angles of each converged shot.
    pub shots: Vec<ReportData<'a>>,
    /// Shots whose fitted flight could not be simulated (id, reason).
    pub not_drawn: Vec<(String, String)>,
    /// The (coefficient, α_t power) parts any fit has, in model order.
    pub terms: Vec<(Coefficient, u32)>,
    /// The database.
    pub database: &'a AeroDatabase,
    /// The converged group fits as dynamic-stability sources (limit cycles, stability sections).
    pub stability: Vec<StabilitySource>,
    /// The groups' limit cycles and the shots' predicted envelopes, as the amplitude figure draws
    /// them (computed once for the PNG and the PDF page).
    pub overlay: AmplitudeOverlay,
    /// The sources' stable trims away from 0° inside their data ([`crate::campaign::database::trims`]).
    pub trims: Vec<crate::campaign::database::SourceTrim>,
}

impl<'a> CampaignData<'a> {
    /// Gather the data of the report (simulates each converged shot's fitted flight, in parallel).
    pub fn new(run: &'a CampaignRun, database: &'a AeroDatabase) -> Self {
        use rayon::prelude::*;
        let sources = sources(run);
        let explicit = sources
            .iter()
            .map(|s| {
                s.kind == SourceKind::Group
                    && run
                        .groups
                        .iter()
                        .any(|g| g.name == s.name && g.origin == GroupOrigin::Explicit)
            })
            .collect();
        let made: Vec<Result<ReportData, (String, String)>> = run
            .shots
            .par_iter()
            .filter_map(|s| Some((s.converged_fit()?, s.shot.as_ref()?)))
            .map(|(f, s)| ReportData::new(f, s).map_err(|e| (f.shot.clone(), e.to_string())))
            .collect();
        let mut shots = Vec::new();
        let mut not_drawn = Vec::new();
        for m in made {
            match m {
                Ok(d) => shots.push(d),
                Err(e) => not_drawn.push(e),
            }
        }
        let mut terms: Vec<(Coefficient, u32)> = sources
            .iter()
            .flat_map(|s| {
                s.coefficients
                    .iter()
                    .filter(|c| !c.is_knot() && c.alpha_form.is_power())
                    .map(|c| (c.coefficient, c.alpha_power))
            })
            .collect();
        terms.sort();
        terms.dedup();
        let stability: Vec<StabilitySource> = run
            .groups
            .iter()
            .filter_map(|g| g.converged_fit())
            .filter_map(|g| StabilitySource::of_group(g, run.campaign.uncertainty))
            .collect();
        let overlay = AmplitudeOverlay::new(&shots, &stability);
        let trims = crate::campaign::database::trims(&sources);
        CampaignData {
            run,
            sources,
            explicit,
            shots,
            not_drawn,
            terms,
            database,
            stability,
            overlay,
            trims,
        }
    }

    pub(super) fn singles(&self) -> usize {
        self.sources
            .iter()
            .filter(|s| s.kind == SourceKind::Single)
            .count()
    }

    pub(super) fn groups(&self) -> usize {
        self.sources
            .iter()
            .filter(|s| s.kind == SourceKind::Group)
            .count()
    }

    pub(super) fn mach_ref_text(&self) -> String {
        let mut v: Vec<String> = self
            .sources
            .iter()
            .map(|s| format_number(s.mach_ref))
            .collect();
        v.sort();
        v.dedup();
        if v.is_empty() {
            "not stated".into()
        } else {
            v.join(", ")
        }
    }
}

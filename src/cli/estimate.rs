//! `rangefit estimate GEOMETRY.toml`: the slender-body estimate of a body of revolution
//! ([`crate::analysis::slender`]), optionally beside a fit and written as a `[priors]` block.

use crate::analysis::slender::{load_estimate, ShotConditions, SlenderEstimate};
use crate::fit::FitResult;
use anyhow::{bail, Context};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit estimate`.
#[derive(Debug, clap::Args)]
pub struct EstimateArgs {
    /// The geometry file: `profile = [[x_m, r_m], …]` from the nose, `xcg_m`, optionally
    /// `reference_diameter_m` and `length_m`.
    pub geometry: PathBuf,
    /// A fit result (`<id>.fit.json`) to set beside the estimate: its terms are printed with it
    /// and its α_t, Mach, frequency and trims checked against the theory's validity.
    #[arg(long)]
    pub fit: Option<PathBuf>,
    /// Output folder (default: the geometry file's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write `<name>.priors.toml`, a `[priors]` block of `CN.a1`, `Cm.a1`, `Cmqs.a0` with
    /// σ = this fraction of each value (e.g. 0.3).
    #[arg(long)]
    pub prior_sigma_rel: Option<f64>,
}

/// One printed line: the estimate and, when the fit has it, the fitted term.
fn line(name: &str, v: f64, fit: Option<&FitResult>, key: &str) {
    let beside = fit
        .and_then(|f| f.term(key))
        .map(|c| match c.sigma {
            Some(s) => format!("   fit {key} = {:.5} ± {:.5}", c.value, s),
            None => format!("   fit {key} = {:.5}", c.value),
        })
        .unwrap_or_default();
    outln!("  {name:<14} {v:>12.5} /rad{beside}");
}

fn print(e: &SlenderEstimate, fit: Option<&FitResult>) {
    outln!(
        "{}: L = {} m, D = {} m (L/D = {:.2}), CG {} m aft of the nose; volume {:.4e} m³, centroid {:.5} m, S_b/S_ref {:.3}",
        e.name, e.length_m, e.reference_diameter_m, e.fineness, e.xcg_m, e.volume_m3, e.centroid_m, e.base_area_ratio
    );
    outln!("  slender-body derivatives about the CG, reference length D, rates qD/2V:");
    let c = &e.coefficients;
    line("C_Nα", c.cn_alpha, fit, "CN.a1");
    line("C_mα", c.cm_alpha, fit, "Cm.a1");
    line("C_mq", c.cmq, None, "");
    line("C_mα̇", c.cm_alphadot, None, "");
    line("C_mq + C_mα̇", c.cmqs, fit, "Cmqs.a0");
    if let Some(x) = e.xcp_m {
        outln!("  centre of pressure {x:.5} m aft of the nose");
    }
    outln!("  valid for: {}", e.validity);
    for w in &e.warnings {
        outln!("  warning: {w}");
    }
}

/// Estimate, print and write; exit 0, or 2 for a bad geometry or argument.
pub fn run(args: EstimateArgs) -> anyhow::Result<ExitCode> {
    if let Some(s) = args.prior_sigma_rel {
        if !(s.is_finite() && s > 0.0) {
            bail!("--prior-sigma-rel: must be a number > 0, found {s}");
        }
    }
    let mut e = match load_estimate(&args.geometry) {
        Ok(e) => e,
        Err(err) => {
            errln!("invalid: {err}");
            return Ok(ExitCode::from(2));
        }
    };
    let fit = match &args.fit {
        Some(p) => Some(crate::app::result_file::load_fit(p)?),
        None => None,
    };
    if let Some(f) = &fit {
        e.check_against(
            &ShotConditions::of_fit(f, e.reference_diameter_m),
            &format!("fit {}", f.shot),
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::app::folder_of(&args.geometry));
    std::fs::create_dir_all(&out).with_context(|| format!("{}", out.display()))?;
    let json = out.join(format!("{}.estimate.json", e.name));
    let text = serde_json::to_string_pretty(&e)? + "\n";
    crate::output::write_atomic(&json, text.as_bytes())
        .with_context(|| format!("{}", json.display()))?;
    let mut written = vec![json];
    if let Some(s) = args.prior_sigma_rel {
        let p = out.join(format!("{}.priors.toml", e.name));
        let source = args.geometry.display().to_string();
        crate::output::write_atomic(&p, e.priors_toml(s, &source).as_bytes())
            .with_context(|| format!("{}", p.display()))?;
        written.push(p);
    }
    print(&e, fit.as_ref());
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    outln!("wrote {}", names.join(" and "));
    Ok(ExitCode::SUCCESS)
}

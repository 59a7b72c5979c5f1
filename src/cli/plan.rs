//! `rangefit plan PLAN.toml --out DIR`: predict the σ of every fitted term for planned shots and
//! their multiple fit; write `plan.json`, `plan.csv`, the sweep figures and `plan.pdf`.

use crate::app::plan::write_outputs;
use crate::plan::{evaluate, load_plan, Prediction};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The plan file.
    pub plan: PathBuf,
    /// Output folder.
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

fn print(p: &Prediction) {
    outln!(
        "{}: Mach {:.2}, α_t {:.1}–{:.1}°, condition {:.2e}",
        p.label,
        p.mach,
        p.alpha_t_range_deg[0],
        p.alpha_t_range_deg[1],
        p.condition
    );
    for t in &p.terms {
        outln!(
            "  {:<10} {:>13.5e} ± {:<11}{}",
            t.key,
            t.value,
            t.sigma_predicted
                .map(|s| format!("{s:.3e}"))
                .unwrap_or_else(|| "—".into()),
            match (t.identified, t.sigma_shots_alone) {
                (true, None) => String::new(),
                (true, Some(a)) => format!("  (shots alone ± {a:.3e})"),
                (false, _) => "  NOT identified".into(),
            }
        );
    }
    for t in &p.trims {
        let o = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |v| format!("{v:.d$e}"));
        outln!(
            "  trim at Mach {:.2}: α_eq {:.2}° ± {}°, C_mα {:.4} ± {} /rad, C_mqs {:.3} ± {}",
            t.mach,
            t.alpha_eq_deg,
            o(t.sigma_deg, 2),
            t.cm_alpha,
            o(t.cm_alpha_sigma, 2),
            t.cmqs,
            o(t.cmqs_sigma, 2)
        );
    }
    if let Some(a) = &p.limit_cycles {
        outln!(
            "  limit cycles at Mach {:.2}: the question decided up to {:.1}°; expected answer: {}",
            a.mach,
            a.decided_up_to_deg,
            a.statement
        );
    }
}

/// Evaluate the plan; exit 0 when every term of the combined fit is identified, 1 otherwise,
/// 2 for a bad plan file.
pub fn run(args: PlanArgs) -> anyhow::Result<ExitCode> {
    let plan = match load_plan(&args.plan) {
        Ok(p) => p,
        Err(e) => {
            errln!("invalid: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    crate::app::check_writable(&args.out)?;
    let result = evaluate(&plan, &|_| {})?;
    let files = write_outputs(&result, &args.out)?;
    for p in result.shots.iter().chain(std::iter::once(&result.combined)) {
        print(p);
    }
    super::print_written(&files);
    Ok(if result.combined.terms.iter().all(|t| t.identified) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

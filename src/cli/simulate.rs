//! `rangefit simulate SPEC.toml --out DIR [--seed N]`: simulate a shot from a spec (truth plus
//! seeded noise) and write `<id>.toml`, `<id>.csv` and `<id>.truth.json` into `DIR`.

use crate::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use crate::simulate::write::write_shot;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The simulation spec.
    pub spec: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Noise seed (overrides the spec's).
    #[arg(long, allow_negative_numbers = true, value_parser = super::whole_number)]
    pub seed: Option<u64>,
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// Run the simulation and print what was written.
pub fn run(args: SimulateArgs) -> anyhow::Result<ExitCode> {
    let mut spec = load_spec(&args.spec)?;
    if let Some(seed) = args.seed {
        spec.seed = seed;
    }
    let facility = resolve_facility(&spec)?;
    crate::app::check_writable(&args.out)?;
    let shot = simulate_shot(&spec, &facility)?;
    let written = write_shot(&shot, &spec, &facility, &args.out)?;

    let (m_lo, m_hi) = range(shot.truth.iter().map(|r| r.mach));
    let (a_lo, a_hi) = range(shot.truth.iter().map(|r| r.alpha_t_deg));
    let (t_lo, t_hi) = range(shot.truth.iter().map(|r| r.t_s));
    let cells = shot.rows.len() * spec.channels().len();
    let measured: usize = spec
        .channels()
        .iter()
        .map(|&c| shot.rows.iter().filter(|r| r.get(c).is_some()).count())
        .sum();
    outln!(
        "shot {} in facility {} ({}), seed {}",
        shot.id,
        facility.name,
        facility.path().display(),
        spec.seed
    );
    outln!("  wrote {}", written.shot.display());
    outln!("  wrote {}", written.table.display());
    outln!("  wrote {}", written.truth.display());
    match &written.facility_copy {
        Some(p) => outln!(
            "  wrote {} (copy of the facility, referenced as \"{}\")",
            p.display(),
            written.facility_reference
        ),
        None => outln!(
            "  facility referenced as \"{}\"",
            written.facility_reference
        ),
    }
    outln!(
        "  {} stations ({} .. {}), t = {t_lo:.6} .. {t_hi:.6} s, {measured} of {cells} cells measured",
        shot.rows.len(),
        shot.truth.first().map_or("", |r| r.station.as_str()),
        shot.truth.last().map_or("", |r| r.station.as_str()),
    );
    let first_last = |f: fn(&crate::simulate::synth::TruthRow) -> f64| {
        (
            shot.truth.first().map_or(f64::NAN, f),
            shot.truth.last().map_or(f64::NAN, f),
        )
    };
    let (m_first, m_last) = first_last(|r| r.mach);
    outln!(
        "  Mach {m_first:.3} at the first station, {m_last:.3} at the last (range {m_lo:.3} .. {m_hi:.3})"
    );
    outln!("  alpha_t {a_lo:.2} .. {a_hi:.2} deg");
    outln!(
        "  noise sigma: position {} m, angle {} deg",
        shot.sigma.position_m,
        shot.sigma.angle_rad.to_degrees()
    );
    if let Some(population) = &shot.population {
        outln!(
            "  scatter seed {}: this shot's drawn terms",
            population.seed
        );
        for d in &population.draws {
            outln!(
                "    {} = {} (stated {}, scatter sigma {})",
                d.key,
                d.value,
                d.stated,
                d.sigma
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

//! Range-derived effective damping against a CFD forced-oscillation table (issue 13, item 6).
//!
//! 1. Read the published table `ranges/forced-oscillation/deployable-capsule-45deg-cfd.csv`
//!    (effective damping of a 45° deployable capsule at 2°, 5°, 10°; README beside it).
//! 2. The inverse of the energy method: the local `C_mqs(α_t) = c0 + c1 α_t + c2 α_t²` whose planar
//!    effective damping reproduces the Mach-2.0 row exactly (a quartic in α_t² through the same three
//!    points turns violently unstable just beyond 10°; this form stays bounded over the shots' range).
//! 3. Simulate three range shots of a scaled model (50 mm, the flight vehicle's `m/(ρSD)` at 35 km
//!    kept at sea-level range density) with that damping, at 2°, 6° and 11°, in the 207 m range.
//! 4. Fit each shot and the three together (multiple fit), then run the stability analysis of the
//!    group fit with `--compare` against the table: `<out>/forced-oscillation-*.png`, JSON, CSV.
//!
//! Only the damping comes from the table; the static terms of the scaled model (`C_A0`, `C_Nα`,
//! `C_mα`) are illustrative values for a blunt 45° capsule, not from the study.
//!
//! `cargo run --release --example forced_oscillation -- [OUT_DIR]` (default
//! `target/forced-oscillation`).

use rangefit::analysis::stability::compare::{compare, load_table};
use rangefit::analysis::stability::result::StabilitySource;
use rangefit::analysis::stability::{analyse, local_from_effective, AnalysisSettings};
use rangefit::fit::result::group::Uncertainty;
use rangefit::fit::{fit_group, fit_shot, FitConfig};
use rangefit::input::load_shot;
use rangefit::report::stability::{write_stability, StabilityData};
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The table's Mach number the range shots are flown at.
const MACH: f64 = 2.0;

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("target/forced-oscillation"), PathBuf::from);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let table_path = root.join("ranges/forced-oscillation/deployable-capsule-45deg-cfd.csv");
    let table = load_table(&table_path)?;

    // 2. The inverse at Mach 2.0.
    let row: Vec<_> = table
        .iter()
        .filter(|r| (r.mach - MACH).abs() < 1e-9)
        .map(|r| r.point())
        .collect();
    let local = local_from_effective(&row, &[(0, 0), (1, 0), (2, 0)], MACH)?;
    println!(
        "local C_mqs(α_t) at M = {MACH} from the table (inverse, rms {:.1e}):",
        local.rms
    );
    for (a, _, v) in &local.terms {
        println!("  c{a} = {v:+.4}");
    }

    // 3. Three range shots of a scaled model.
    let mut spec = load_spec(&root.join("ranges/examples/specs/EX-CAP-01.toml"))?;
    spec.model.mass_kg = 1.5;
    spec.model.diameter_m = 0.05;
    // I_y = m (0.3 D)²: a compact capsule's transverse radius of gyration (illustrative).
    spec.model.iyy_kg_m2 = 1.5 * (0.3f64 * 0.05).powi(2);
    spec.model.izz_kg_m2 = None;
    spec.model.ixx_kg_m2 = 1.5 * (0.35f64 * 0.05).powi(2);
    spec.mach_ref = MACH;
    let mut aero = BTreeMap::new();
    aero.insert("CA".to_string(), vec![[1.1, 0.0, 0.0]]);
    aero.insert("CN".to_string(), vec![[0.2, 1.0, 0.0]]);
    aero.insert("Cm".to_string(), vec![[-0.15, 1.0, 0.0]]);
    aero.insert(
        "Cmqs".to_string(),
        local
            .terms
            .iter()
            .map(|&(a, b, v)| [v, f64::from(a), f64::from(b)])
            .collect(),
    );
    spec.aero = aero;
    spec.missing.clear();
    let facility = resolve_facility(&spec)?;
    let shots_dir = out.join("shots");
    let mut shots = vec![];
    for (k, (pitch, yaw)) in [(2.0, 1.0), (6.0, -2.0), (11.0, 3.0)].iter().enumerate() {
        let mut s = spec.clone();
        s.id = format!("FO-{:02}", k + 1);
        s.seed = 1300 + k as u64;
        // Mach 2.2 at the muzzle: the mean over the range is near 2.0.
        s.initial.vx_m_s = 2.2 * 343.2;
        s.initial.vy_m_s = 0.0;
        s.initial.vz_m_s = 0.0;
        s.initial.pitch_deg = *pitch;
        s.initial.yaw_deg = *yaw;
        // Some coning, as in a real launch: α_t stays away from 0 (the α_t¹ term has its kink there).
        s.initial.q_rad_s = 3.0;
        s.initial.r_rad_s = -4.0;
        let syn = simulate_shot(&s, &facility)?;
        let w = write_shot(&syn, &s, &facility, &shots_dir)?;
        shots.push(load_shot(&w.shot)?);
    }

    // 4. Fit each, then together.
    let config = FitConfig::from_file(
        toml::from_str(
            "mach_ref = 2.0\n[terms]\nCA = [\"a0\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\", \"a1\", \"a2\"]\n",
        )?,
        Path::new("forced_oscillation.rs"),
    )?;
    let singles: Vec<_> = shots
        .iter()
        .map(|s| fit_shot(s, &config))
        .collect::<Result<_, _>>()?;
    for f in &singles {
        println!(
            "{}: {}, χ²_ν {:.3}, Mach {:.2}–{:.2}, α_t {:.1}–{:.1}°",
            f.shot,
            f.status,
            f.reduced_chi2,
            f.mach_range[0],
            f.mach_range[1],
            f.alpha_t_range_deg[0],
            f.alpha_t_range_deg[1]
        );
    }
    let refs: Vec<_> = shots.iter().collect();
    let starts: Vec<_> = singles.iter().cloned().map(Some).collect();
    let group = fit_group("forced-oscillation", &refs, &config, &starts)?;
    println!("group: {}, χ²_ν {:.3}", group.status, group.reduced_chi2);
    if !group.status.is_success() {
        anyhow::bail!("the group fit did not converge: {}", group.message);
    }
    for c in &group.coefficients {
        let sigma = c.sigma.map_or("—".to_string(), |s| format!("{s:.4}"));
        println!("  {:8} {:+.4} ± {sigma}", c.key, c.value);
    }
    std::fs::create_dir_all(&out)?;
    std::fs::write(
        out.join("forced-oscillation.group.json"),
        serde_json::to_string_pretty(&group)?,
    )?;
    let src =
        StabilitySource::of_group(&group, Uncertainty::default()).expect("a group with members");
    let mut result = analyse(
        &src,
        &AnalysisSettings {
            machs: vec![MACH],
            amplitudes_deg: vec![2.0, 5.0, 10.0],
            ..Default::default()
        },
    );
    // Every table row is compared at its own Mach number; the rows at Mach numbers the shots do
    // not cover get no z-score and are not drawn (what `rangefit stability --compare` does).
    result.comparison = compare(&src, &table);
    let files = write_stability(
        &StabilityData {
            source: &src,
            result: &result,
            compare: &table,
        },
        "forced-oscillation",
        &out,
    )?;
    println!("range (group fit) vs CFD:");
    for c in result.comparison.iter().filter(|c| !c.outside_mach_range) {
        println!(
            "  M {:.1}, {:>4.1}°: CFD {:+.3}, range {:+.3} ± {:.3}  ({:+.2}σ){}",
            c.mach,
            c.amplitude_deg,
            c.cmqs_table,
            c.cmqs_fit,
            c.cmqs_fit_sigma.unwrap_or(f64::NAN),
            c.difference_sigma.unwrap_or(f64::NAN),
            if c.extrapolated { "  extrapolated" } else { "" }
        );
    }
    let outside = result
        .comparison
        .iter()
        .filter(|c| c.outside_mach_range)
        .count();
    println!(
        "  ({outside} rows at other Mach numbers: outside the shots' Mach range, not compared)"
    );
    for f in files.figures.iter().chain([&files.json, &files.csv]) {
        println!("wrote {}", f.display());
    }
    Ok(())
}

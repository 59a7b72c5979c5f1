//! Model mismatch in Mach: the Basic Finner campaign of `tests/data/basic-finner/` (eight shots,
//! Mach 1.15 → 4.1, coefficients on the DREV-TM-9703 trend) grouped by Mach bins of width 1.0.
//! Without Mach terms every group is flagged `mach_trend` with the remedy; with a linear Mach term
//! per coefficient (and on the bundled capsule campaign, whose model is right) no group is.
//!
//! The shots are simulated here from the specs into a temporary folder.

mod common;
use common::{root, simulate_spec_file};

use rangefit::campaign::{run_campaign, Campaign, CampaignRun, RunOptions, Silent};
use rangefit::fit::group::mach_trend::{trend_tests, TREND_Z_MIN};
use rangefit::fit::{FitResult, FitStatus, FlagKind, GroupFitResult};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Relative agreement of the two-member slope z with its closed form (rounding only).
const Z_CLOSED_FORM_TOLERANCE: f64 = 1e-9;

fn data() -> PathBuf {
    root().join("tests/data/basic-finner")
}

/// Simulate the eight specs into `dir/shots` and copy the campaign and fit files beside them.
fn make_campaign(dir: &Path) {
    for k in 1..=8 {
        simulate_spec_file(
            &data().join(format!("specs/BF-{k:02}.toml")),
            &dir.join("shots"),
        );
    }
    for f in [
        "fit.toml",
        "fit-mach.toml",
        "basic-finner.campaign.toml",
        "mach-terms.campaign.toml",
    ] {
        std::fs::copy(data().join(f), dir.join(f)).unwrap();
    }
}

fn run(path: &Path) -> (CampaignRun, f64) {
    let c = Campaign::load(path).unwrap();
    let t0 = Instant::now();
    let run = run_campaign(&c, RunOptions { jobs: 2 }, &Silent).unwrap();
    (run, t0.elapsed().as_secs_f64())
}

/// The single fits of a group's members, in member order.
fn singles(run: &CampaignRun, g: &GroupFitResult) -> Vec<FitResult> {
    g.shots
        .iter()
        .map(|id| {
            run.shots
                .iter()
                .find_map(|s| s.fit.as_ref().filter(|f| &f.shot == id))
                .unwrap()
                .clone()
        })
        .collect()
}

/// Print each group's outcome (the figures quoted in the report) and return the groups' results.
fn groups(run: &CampaignRun, wall_s: f64) -> Vec<&GroupFitResult> {
    println!("campaign wall {wall_s:.2} s");
    for s in &run.shots {
        if let Some(f) = &s.fit {
            println!(
                "  shot {}: {:?}, {} it, χ²_ν {:.3}, {:.2} s",
                f.shot, f.status, f.iterations, f.reduced_chi2, f.elapsed_s
            );
        }
    }
    let mut out = vec![];
    for g in &run.groups {
        let Some(r) = &g.result else {
            println!("  group {}: {:?} {}", g.name, g.outcome, g.message);
            continue;
        };
        println!(
            "  group {} {:?}: {:?}, {} it, χ²_ν {:.2}, {:.2} s",
            r.name, r.shots, r.status, r.iterations, r.reduced_chi2, r.elapsed_s
        );
        for f in &r.flags {
            println!("    [{}] {}", f.kind, f.message);
        }
        let zs: Vec<String> = trend_tests(&singles(run, r), &r.members[0])
            .iter()
            .map(|t| format!("{} {:+.2}", t.label(), t.z))
            .collect();
        println!("    trend z: {}", zs.join(", "));
        out.push(r);
    }
    out
}

/// Without Mach terms each Mach bin's group is flagged, the flag names a Mach term as the remedy,
/// and the trend test's z of `Cm.a1` (the best-determined term) is far beyond the threshold.
#[test]
fn mach_trend_flag_fires_without_mach_terms() {
    let dir = tempfile::tempdir().unwrap();
    make_campaign(dir.path());
    let (run, wall) = run(&dir.path().join("basic-finner.campaign.toml"));
    let gs = groups(&run, wall);
    // Bins [1, 2), [2, 3), [3, 4) hold 3, 2 and 2 shots; the shot at Mach 4.1 is alone.
    assert_eq!(gs.len(), 3, "groups: {:?}", run.groups.len());
    for g in gs {
        let flag = g
            .flags
            .iter()
            .find(|f| f.kind == FlagKind::MachTrend)
            .unwrap_or_else(|| panic!("group {} has no mach_trend flag: {:?}", g.name, g.flags));
        assert!(
            flag.message.contains("add Mach terms")
                && flag.message.contains("narrow the Mach bins"),
            "{}",
            flag.message
        );
        assert!(flag.message.contains("a1m1"), "{}", flag.message);
        // The test's own figure: the single fits of the members against the group.
        let tests = trend_tests(&singles(&run, g), &g.members[0]);
        let cm = tests
            .iter()
            .find(|t| t.label() == "Cm.a1")
            .expect("Cm.a1 is tested");
        // With two members the weighted slope's z is (d₂ − d₁)/√(σ₁² + σ₂²) in closed form.
        if let [a, b] = cm.members.as_slice() {
            let z2 = ((b.single - b.group) - (a.single - a.group))
                / (a.sigma * a.sigma + b.sigma * b.sigma).sqrt()
                * (b.mach - a.mach).signum();
            assert!(
                (cm.z - z2).abs() <= Z_CLOSED_FORM_TOLERANCE * z2.abs(),
                "{} vs {z2}",
                cm.z
            );
        }
        println!("    {}: z = {:+.1}", g.name, cm.z);
        assert!(cm.z.abs() > TREND_Z_MIN, "{} Cm.a1 z = {}", g.name, cm.z);
    }
}

/// With a linear Mach term on every coefficient the same bins are not flagged.
#[test]
fn no_mach_trend_flag_with_mach_terms() {
    let dir = tempfile::tempdir().unwrap();
    make_campaign(dir.path());
    let (run, wall) = run(&dir.path().join("mach-terms.campaign.toml"));
    let gs = groups(&run, wall);
    assert_eq!(gs.len(), 3);
    for g in gs {
        assert!(
            g.flags.iter().all(|f| f.kind != FlagKind::MachTrend),
            "group {}: {:?}",
            g.name,
            g.flags
        );
    }
}

/// The bundled capsule campaign (right model, Mach 1.5–3.5): none of its five groups is flagged.
#[test]
fn no_mach_trend_flag_on_the_capsule_campaign() {
    let dir = tempfile::tempdir().unwrap();
    for k in 1..=12 {
        simulate_spec_file(
            &root().join(format!("ranges/campaign/specs/C-{k:02}.toml")),
            &dir.path().join("shots"),
        );
    }
    std::fs::copy(
        root().join("ranges/campaign/fit.toml"),
        dir.path().join("fit.toml"),
    )
    .unwrap();
    std::fs::copy(
        root().join("ranges/campaign/capsule.campaign.toml"),
        dir.path().join("capsule.campaign.toml"),
    )
    .unwrap();
    let (run, wall) = run(&dir.path().join("capsule.campaign.toml"));
    let gs = groups(&run, wall);
    assert!(gs.len() >= 2);
    for g in gs {
        assert!(
            g.flags.iter().all(|f| f.kind != FlagKind::MachTrend),
            "group {}: {:?}",
            g.name,
            g.flags
        );
        // The right model: the members' single fits agree on the shared terms.
        let c = g.consistency.expect("every member has a covariance");
        assert!(!c.inconsistent(), "group {}: {c:?}", g.name);
    }
}

/// A group whose model is too simple must still converge to its (poor) minimum (issue 12, item 3).
/// The two narrower mismatches (2 shots each) converge at the default budget with a large χ²_ν.
/// The widest bin, M1.0–2.0 (3 shots, single-fit C_mα −53 to −28 across it), has no one poor
/// minimum to converge to: one pitch frequency cannot follow three, and the joint problem is a
/// field of shallow local minima among which the fit crawls (from five starts it stopped at five
/// different ones, C_mα −39 to −53). It ends at the default 100 iterations as `max_iterations`,
/// flagged `mach_trend` with the remedy, and its `not_converged` flag names the cause: the
/// members' single fits are inconsistent (`consistency`, z ≫ 5). Every mismatch group is
/// inconsistent by that test; the capsule campaign's groups are not
/// ([`no_mach_trend_flag_on_the_capsule_campaign`]).
#[test]
fn mismatched_groups_converge() {
    let dir = tempfile::tempdir().unwrap();
    make_campaign(dir.path());
    let (run, wall) = run(&dir.path().join("basic-finner.campaign.toml"));
    let gs = groups(&run, wall);
    for name in ["M2.0–3.0", "M3.0–4.0"] {
        let g = gs.iter().find(|g| g.name == name).unwrap();
        assert_eq!(
            g.status,
            FitStatus::Converged,
            "group {name}: {}",
            g.message
        );
        assert!(
            g.reduced_chi2 > 3.0,
            "group {name}: χ²_ν {}",
            g.reduced_chi2
        );
    }
    for g in &gs {
        assert!(
            g.flags.iter().any(|f| f.kind == FlagKind::MachTrend),
            "group {}: {:?}",
            g.name,
            g.flags
        );
        let c = g.consistency.expect("every member has a covariance");
        println!(
            "    {}: consistency χ² {:.1} on {} dof, z {:.1}",
            g.name, c.chi2, c.dof, c.z
        );
        assert!(c.inconsistent(), "group {}: {c:?}", g.name);
        if g.status != FitStatus::Converged {
            let f = g
                .flags
                .iter()
                .find(|f| f.kind == FlagKind::NotConverged)
                .expect("a not_converged flag");
            assert!(f.message.contains("disagree"), "{}", f.message);
        }
    }
}

/// Given ten times the iterations the widest mismatch still finds no minimum, but its crawl is
/// recognised and stopped (`no_progress`, after ≈ 250 iterations and 2 s on 2 idle cores) rather
/// than run to the limit; before the damping change of this release (λ₀ 1e-3) it happened to
/// converge after ≈ 300 iterations at another of its poor minima.
#[test]
#[ignore = "long: a 3-shot group crawls ~250 iterations"]
fn widest_mismatch_crawl_is_stopped_with_a_larger_budget() {
    let dir = tempfile::tempdir().unwrap();
    make_campaign(dir.path());
    let fit = std::fs::read_to_string(dir.path().join("fit.toml")).unwrap();
    std::fs::write(
        dir.path().join("fit.toml"),
        format!("{fit}\n[settings]\nmax_iterations = 1000\n"),
    )
    .unwrap();
    let (run, wall) = run(&dir.path().join("basic-finner.campaign.toml"));
    for g in groups(&run, wall) {
        assert!(
            matches!(g.status, FitStatus::Converged | FitStatus::NoProgress),
            "group {}: {:?} {}",
            g.name,
            g.status,
            g.message
        );
    }
}

/// The new kind is written as `mach_trend` and read back; a reader of an older version maps it to
/// `other` (its `#[serde(other)]`), so files stay readable both ways.
#[test]
fn mach_trend_kind_round_trips() {
    let text = serde_json::to_string(&FlagKind::MachTrend).unwrap();
    assert_eq!(text, "\"mach_trend\"");
    assert_eq!(FlagKind::MachTrend.as_str(), "mach_trend");
    let back: FlagKind = serde_json::from_str(&text).unwrap();
    assert_eq!(back, FlagKind::MachTrend);
    let unknown: FlagKind = serde_json::from_str("\"some_later_kind\"").unwrap();
    assert_eq!(unknown, FlagKind::Other);
}

//! Issue 11 (bug): the campaign database's σ must use the fit's correlations. A fit of REF-CAP-01
//! whose `Cm.a1`/`Cm.a3` and `Cmqs.a0`/`Cmqs.a2` are strongly correlated (|ρ| ≈ 0.94–0.98); the σ
//! of each database cell must equal the delta-method σ computed here independently from the fit
//! JSON's σ's and correlation matrix.

use rangefit::campaign::database::{AeroDatabase, FitSource, SourceKind, COEFFICIENTS};
use rangefit::campaign::file::DatabaseFile;
use rangefit::fit::{fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use serde_json::Value;
use std::path::PathBuf;

/// Agreement of two evaluations of the same sum of a few products: rounding only.
const REL_TOL: f64 = 1e-10;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `√(gᵀΣg)` from the JSON alone: terms of `coef` by key, `Σ_jk = ρ_jk σ_j σ_k` with ρ looked up
/// in `correlation.names` by the term key.
fn independent_sigma(json: &Value, coef: &str, alpha_t_rad: f64, mach: f64) -> f64 {
    let mach_ref = json["mach_ref"].as_f64().unwrap();
    let names: Vec<&str> = json["correlation"]["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let matrix = &json["correlation"]["matrix"];
    let terms: Vec<(String, f64, f64)> = json["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["coefficient"] == coef && t["sigma"].is_number())
        .map(|t| {
            let g = alpha_t_rad.powi(t["alpha_power"].as_i64().unwrap() as i32)
                * (mach - mach_ref).powi(t["mach_power"].as_i64().unwrap() as i32);
            (
                t["key"].as_str().unwrap().to_string(),
                g,
                t["sigma"].as_f64().unwrap(),
            )
        })
        .collect();
    let mut var = 0.0;
    for (kj, gj, sj) in &terms {
        for (kk, gk, sk) in &terms {
            let a = names.iter().position(|n| n == kj).unwrap();
            let b = names.iter().position(|n| n == kk).unwrap();
            var += gj * gk * sj * sk * matrix[a][b].as_f64().unwrap();
        }
    }
    var.sqrt()
}

#[test]
fn database_sigma_uses_the_correlations() {
    let shot = load_shot(&root().join("tests/data/reference/REF-CAP-01.toml")).unwrap();
    let config = FitConfig::load(&root().join("tests/data/ref-cap-01.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &config).unwrap();
    assert_eq!(fit.status, FitStatus::Converged, "{}", fit.message);
    let json: Value = serde_json::to_value(&fit).unwrap();
    // The premise: strongly correlated terms of one coefficient.
    let rho = |a: &str, b: &str| {
        let n = &fit.correlation.names;
        let i = n.iter().position(|x| x == a).unwrap();
        let j = n.iter().position(|x| x == b).unwrap();
        fit.correlation.matrix[i][j]
    };
    assert!(rho("Cm.a1", "Cm.a3") < -0.9, "{}", rho("Cm.a1", "Cm.a3"));
    assert!(rho("Cmqs.a0", "Cmqs.a2") < -0.9);

    let source = FitSource {
        name: fit.shot.clone(),
        kind: SourceKind::Single,
        mach_range: fit.mach_range,
        mean_mach: 0.5 * (fit.mach_range[0] + fit.mach_range[1]),
        alpha_t_range_deg: fit.alpha_t_range_deg,
        mach_ref: fit.mach_ref,
        coefficients: std::borrow::Cow::Borrowed(&fit.coefficients),
        correlation: std::borrow::Cow::Borrowed(&fit.correlation),
        tables: &fit.tables,
    };
    let db = AeroDatabase::from_sources(
        &[source],
        &DatabaseFile {
            mach_step: 0.25,
            alpha_t_step_deg: 2.0,
        },
    );
    let mut checked = 0;
    let mut largest_change: f64 = 0.0;
    for (ic, c) in COEFFICIENTS.iter().enumerate() {
        for (ia, a) in db.alpha_t_deg.iter().enumerate() {
            for (im, m) in db.mach.iter().enumerate() {
                let Some(cell) = db.cells[ic][ia][im] else {
                    continue;
                };
                let want = independent_sigma(&json, c.key(), a.to_radians(), *m);
                let got = cell.sigma.unwrap();
                assert!(
                    (got - want).abs() <= REL_TOL * want.max(1e-300),
                    "{c} at α_t = {a}°, M = {m}: database σ {got}, delta method {want}"
                );
                // How much the correlation matters here (for the report).
                let uncorrelated = {
                    let terms: Vec<_> = fit
                        .coefficients
                        .iter()
                        .filter(|t| t.coefficient == *c)
                        .collect();
                    terms
                        .iter()
                        .map(|t| {
                            let g = a.to_radians().powi(t.alpha_power as i32)
                                * (m - fit.mach_ref).powi(t.mach_power as i32);
                            (g * t.sigma.unwrap()).powi(2)
                        })
                        .sum::<f64>()
                        .sqrt()
                };
                largest_change = largest_change.max((uncorrelated / want - 1.0).abs());
                checked += 1;
            }
        }
    }
    println!(
        "{checked} cells checked; σ without correlations differs by up to {:.0} %",
        100.0 * largest_change
    );
    assert!(checked > 20);
    // The test can see the bug: ignoring ρ changes some σ by far more than the tolerance.
    assert!(largest_change > 0.1);
}

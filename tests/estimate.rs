//! The slender-body estimate (`rangefit estimate`, issue 36): the cone–cylinder against its closed
//! form, the slender cone against its classical values, the seed notes' DATCOM forms, bad
//! geometries with file and field, and the command's files (its `[priors]` block reads back as a
//! fit configuration's priors).

mod common;
use common::cli::{code, rangefit, stderr, stdout};
use common::root;

use rangefit::analysis::slender::{estimate, GeometryFile};
use rangefit::fit::config::PriorAt;
use rangefit::fit::FitConfig;

/// Agreement of the estimate with a closed form, relative: the profile integrals are exact on a
/// piecewise-linear profile, so only rounding is left.
const CLOSED_FORM_REL: f64 = 1e-12;

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= CLOSED_FORM_REL * b.abs().max(1e-300),
        "{what}: {a} vs {b} (rel {:e})",
        (a - b).abs() / b.abs()
    );
}

fn geometry(profile: Vec<[f64; 2]>, xcg_m: f64) -> GeometryFile {
    GeometryFile {
        name: None,
        profile,
        length_m: None,
        reference_diameter_m: None,
        xcg_m,
    }
}

#[test]
fn a_cone_cylinder_equals_its_closed_form() {
    let (ln, lc, r) = (0.12, 0.38, 0.025);
    let l = ln + lc;
    let d = 2.0 * r;
    for xcg in [0.0, 0.2, 0.31, l] {
        let e = estimate(&geometry(vec![[0.0, 0.0], [ln, r], [l, r]], xcg), "cc").unwrap();
        // Closed form (module page of analysis::slender): S_b = S_ref = πR².
        let s = std::f64::consts::PI * r * r;
        let vol = s * (ln / 3.0 + lc);
        let moment = s * (ln * ln / 4.0 + (l * l - ln * ln) / 2.0);
        let (h, c, v) = (xcg / l, moment / vol / l, vol / (s * l));
        let k = l / d;
        close(e.volume_m3, vol, "volume");
        close(e.centroid_m, moment / vol, "centroid");
        let c_l = e.coefficients_length_based;
        close(c_l.cn_alpha, 2.0, "C_Nα");
        close(c_l.cm_alpha, 2.0 * (h - 1.0 + v), "C_mα");
        close(c_l.cmq, -4.0 * ((1.0 - h).powi(2) - v * (c - h)), "C_mq");
        if (c - h).abs() > 0.0 {
            close(c_l.cm_alphadot, -4.0 * v * (c - h), "C_mα̇");
        }
        close(c_l.cmqs, -4.0 * (1.0 - h).powi(2), "C_mq + C_mα̇");
        // The seed notes' DATCOM forms (S_b = S_ref), ratio form.
        let cma = 2.0 * (h + v - 1.0);
        let den = (1.0 - h) - v;
        close(
            c_l.cmq,
            2.0 * cma * ((1.0 - h).powi(2) - v * (c - h)) / den,
            "C_mq (DATCOM form)",
        );
        // This tool's conventions: moments on D, rates qD/2V.
        let c_d = e.coefficients;
        close(c_d.cm_alpha, c_l.cm_alpha * k, "C_mα on D");
        close(c_d.cmqs, c_l.cmqs * k * k, "C_mqs on D");
        close(c_d.cmq, c_l.cmq * k * k, "C_mq on D");
    }
}

#[test]
fn a_slender_cone_has_the_classical_slope_and_centre_of_pressure() {
    // Munk 1924, Nielsen 1960 ch. 3: C_Nα = 2 on the base area, x_cp = 2L/3 from the apex.
    let l = 0.4;
    let e = estimate(&geometry(vec![[0.0, 0.0], [l, 0.02]], 0.0), "cone").unwrap();
    close(e.coefficients.cn_alpha, 2.0, "C_Nα");
    close(e.xcp_m.unwrap(), 2.0 * l / 3.0, "x_cp");
    close(
        e.coefficients_length_based.cm_alpha,
        -4.0 / 3.0,
        "C_mα about the apex on L",
    );
    close(e.centroid_m, 0.75 * l, "centroid");
    // A moment reference off the body's own centre of pressure does not change C_Nα; a CG at the
    // centre of pressure makes C_mα vanish.
    let at_cp = estimate(
        &geometry(vec![[0.0, 0.0], [l, 0.02]], 2.0 * l / 3.0),
        "cone",
    )
    .unwrap();
    assert!(at_cp.coefficients.cm_alpha.abs() < 1e-12);
}

#[test]
fn geometries_that_are_not_bodies_of_revolution_are_refused_with_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "profile = [[0.0, 0.0], [0.1, -0.01]]\nxcg_m = 0.05\n",
            vec!["profile[1]", "body of revolution"],
        ),
        (
            "profile = [[0.0, 0.0], [0.2, 0.01], [0.1, 0.01]]\nxcg_m = 0.05\n",
            vec!["profile[2]", "goes back"],
        ),
        (
            "profile = [[0.01, 0.0], [0.2, 0.01]]\nxcg_m = 0.05\n",
            vec!["profile[0]", "nose"],
        ),
        (
            "profile = [[0.0, 0.0], [0.2, 0.01]]\nxcg_m = 0.5\n",
            vec!["xcg_m", "on the body"],
        ),
        (
            "profile = [[0.0, 0.0], [0.2, 0.01]]\nwidth_m = 0.03\nxcg_m = 0.1\n",
            vec!["width_m"],
        ),
        (
            "profile = [[0.0, 0.0], [0.2, 0.01]]\nlength_m = 0.3\nxcg_m = 0.1\n",
            vec!["length_m", "ends at"],
        ),
        (
            "profile = [[0.0, 0.0]]\nxcg_m = 0.0\n",
            vec!["profile", "at least two"],
        ),
    ];
    for (text, want) in cases {
        let p = dir.path().join("body.toml");
        std::fs::write(&p, text).unwrap();
        let o = rangefit(dir.path(), &["estimate", p.to_str().unwrap()]);
        let msg = stderr(&o);
        assert_eq!(code(&o), 2, "{text}: {msg}");
        assert!(msg.contains("body.toml"), "{msg}");
        for w in want {
            assert!(msg.contains(w), "{w:?} not in {msg:?}");
        }
    }
}

#[test]
fn the_estimate_is_written_and_reads_back_as_priors() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("ogive.toml");
    // A 10-calibre body: a 3-calibre conical nose on a cylinder, CG at 55 % of the length.
    std::fs::write(
        &g,
        "name = \"cc10\"\nprofile = [[0.0, 0.0], [0.15, 0.025], [0.5, 0.025]]\nxcg_m = 0.275\n",
    )
    .unwrap();
    let o = rangefit(
        dir.path(),
        &["estimate", g.to_str().unwrap(), "--prior-sigma-rel", "0.3"],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("C_mq + C_mα̇") && out.contains("wrote"),
        "{out}"
    );
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("cc10.estimate.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["coefficients"]["cn_alpha"].as_f64(), Some(2.0));
    let priors = std::fs::read_to_string(dir.path().join("cc10.priors.toml")).unwrap();
    let cfg_path = dir.path().join("fit.toml");
    std::fs::write(
        &cfg_path,
        format!("[terms]\nCA = [\"a0\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\n{priors}"),
    )
    .unwrap();
    let cfg = FitConfig::load(&cfg_path).unwrap();
    assert_eq!(cfg.priors.len(), 3);
    let cm = cfg
        .priors
        .iter()
        .find(|p| matches!(p.at, PriorAt::Term(k) if k.key() == "Cm.a1"))
        .unwrap();
    let want = json["coefficients"]["cm_alpha"].as_f64().unwrap();
    assert!((cm.value - want).abs() <= 1e-6 * want.abs());
    assert!((cm.sigma - 0.3 * want.abs()).abs() <= 1e-6 * want.abs());
}

#[test]
fn a_capsule_fit_beside_a_slender_estimate_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let fit_dir = dir.path().join("fit");
    let shot = root().join("tests/data/reference/REF-CAP-01.toml");
    let cfg = root().join("tests/data/ref-cap-01.fit.toml");
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            shot.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            fit_dir.to_str().unwrap(),
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let g = dir.path().join("capsule.toml");
    std::fs::write(&g, "profile = [[0.0, 0.0], [0.005, 0.02], [0.02, 0.025], [0.03, 0.012]]\nxcg_m = 0.0135\nreference_diameter_m = 0.05\n").unwrap();
    let fit = fit_dir.join("REF-CAP-01.fit.json");
    let o = rangefit(
        dir.path(),
        &[
            "estimate",
            g.to_str().unwrap(),
            "--fit",
            fit.to_str().unwrap(),
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = stdout(&o);
    for w in ["not slender", "beyond the small angles", "fit Cm.a1 ="] {
        assert!(out.contains(w), "{w:?} not in {out}");
    }
}

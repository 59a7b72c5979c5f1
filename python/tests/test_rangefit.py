"""Tests of the Python package `rangefit` (docs/python.md).

Run from anywhere: `pytest -q python/tests`. The comparison with the CLI runs the release binary
(`$CARGO_TARGET_DIR/release/rangefit`, else `target/release/rangefit`; `python/ci.sh` builds it).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import rangefit

ROOT = Path(__file__).resolve().parents[2]
REF = "tests/data/reference/REF-CAP-01.toml"
REF_CONFIG = "tests/data/ref-cap-01.fit.toml"
# Wall times: the only fields of a fit result that differ from run to run.
TIMES = ("elapsed_s",)


def cli_binary() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    exe = target / "release" / "rangefit"
    if not exe.is_file():
        pytest.fail(f"{exe} not found: build it with `cargo build --release --bin rangefit`")
    return exe


def without_times(d):
    """`d` without its wall times, at any depth (a group result holds each shot's)."""
    if isinstance(d, dict):
        return {k: without_times(v) for k, v in d.items() if k not in TIMES}
    if isinstance(d, list):
        return [without_times(v) for v in d]
    return d


@pytest.fixture
def in_root(monkeypatch):
    """Run in the repository root, so relative paths are those the CLI is given."""
    monkeypatch.chdir(ROOT)


@pytest.fixture(scope="module")
def ref_fit():
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        return rangefit.fit(rangefit.load_shot(REF), rangefit.FitConfig(REF_CONFIG))
    finally:
        os.chdir(cwd)


def copy_ref(tmp_path: Path) -> Path:
    for name in ("REF-CAP-01.toml", "REF-CAP-01.csv", "ref-arf-207m.toml"):
        shutil.copy(ROOT / "tests/data/reference" / name, tmp_path / name)
    return tmp_path / "REF-CAP-01.toml"


# --- the fit, against the CLI ----------------------------------------------------------------


def test_fit_matches_cli_json_to_the_last_digit(in_root, tmp_path, ref_fit):
    out = tmp_path / "cli"
    subprocess.run(
        [str(cli_binary()), "fit", REF, "--config", REF_CONFIG, "--out", str(out), "-q"],
        check=True,
        capture_output=True,
    )
    cli = json.loads((out / "REF-CAP-01.fit.json").read_text())
    py = ref_fit.to_dict()
    assert set(py) == set(cli)
    assert without_times(py) == without_times(cli)
    # The coefficients exactly, by name, as the issue asks.
    assert ref_fit.coefficients == {c["key"]: c["value"] for c in cli["coefficients"]}
    assert ref_fit.sigmas == {c["key"]: c["sigma"] for c in cli["coefficients"]}
    # The text too, line for line, but for the wall time.
    strip = lambda t: [l for l in t.splitlines() if '"elapsed_s"' not in l]  # noqa: E731
    assert strip(ref_fit.to_json()) == strip((out / "REF-CAP-01.fit.json").read_text())


def test_fit_result_views(ref_fit):
    r = ref_fit
    assert r.status == "converged" and r.converged
    assert r.shot == "REF-CAP-01"
    d = r.to_dict()
    names = r.parameter_names
    n = len(names)
    assert r.correlation.shape == (n, n) == r.covariance.shape
    np.testing.assert_allclose(np.diag(r.correlation), 1.0, rtol=0, atol=1e-12)
    sig = {c["key"]: c["sigma"] for c in d["coefficients"]}
    i = names.index("Cm.a1")
    assert r.covariance[i, i] == pytest.approx(sig["Cm.a1"] ** 2, rel=1e-12)
    assert np.allclose(r.covariance, r.covariance.T)
    res = r.residuals
    assert res.shape == (len(d["stations"]), 6)
    assert res[0, 0] == d["stations"][0]["residual"][0]
    assert np.isnan(res[:, 5]).all()  # roll is not measured in REF-CAP-01
    assert isinstance(r.flags, list)
    assert [f["kind"] for f in r.flags] == [f["kind"] for f in d["flags"]]


def test_fit_on_two_threads_gives_the_same_results(in_root, ref_fit):
    shot = rangefit.load_shot(REF)
    config = rangefit.FitConfig(REF_CONFIG)
    results: dict = {}

    def work(i: int) -> None:
        results[i] = rangefit.fit(shot, config)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    want = without_times(ref_fit.to_dict())
    assert without_times(results[0].to_dict()) == want
    assert without_times(results[1].to_dict()) == want


def test_the_gil_is_released_during_a_fit(in_root):
    shot = rangefit.load_shot(REF)
    config = rangefit.FitConfig(REF_CONFIG)
    done = threading.Event()
    ticks = 0

    def fit_it() -> None:
        rangefit.fit(shot, config)
        done.set()

    t = threading.Thread(target=fit_it)
    t.start()
    while not done.is_set():
        ticks += 1  # Python code runs while the fit runs
    t.join()
    assert ticks > 1000


def test_config_from_toml_text_and_keywords(in_root, ref_fit):
    text = (ROOT / REF_CONFIG).read_text()
    a = rangefit.fit(REF, rangefit.FitConfig.from_toml(text))
    assert a.coefficients == ref_fit.coefficients
    default = rangefit.FitConfig()
    assert default.free_terms == ["CA.a0", "CN.a1", "Cm.a1", "Cmqs.a0"]
    kw = rangefit.FitConfig(terms={"CA": ["a0"], "CN": ["a1"], "Cm": ["a1", "a3"], "Cmqs": ["a0"]})
    assert kw.free_terms == ["CA.a0", "CN.a1", "Cm.a1", "Cm.a3", "Cmqs.a0"]
    assert rangefit.FitConfig.from_path(REF_CONFIG).free_terms == rangefit.FitConfig(REF_CONFIG).free_terms


# --- shots -----------------------------------------------------------------------------------


def test_shot_arrays_and_dataframe(in_root):
    shot = rangefit.load_shot(REF)
    assert shot.id == "REF-CAP-01" and shot.facility == "ref-arf-207m"
    n = len(shot)
    assert shot.values.shape == (n, 6) and shot.sigma.shape == (n, 6)
    first = (ROOT / "tests/data/reference/REF-CAP-01.csv").read_text().splitlines()[1].split(",")
    assert shot.station[0] == first[0]
    assert shot.t_s[0] == float(first[1])
    assert shot.x_m[0] == float(first[2])
    assert shot.pitch_deg[0] == pytest.approx(float(first[5]), rel=1e-14)
    assert np.isnan(shot.roll_deg).all()
    assert shot.sigma[0, 0] == pytest.approx(0.0005) and shot.sigma[0, 3] == pytest.approx(0.15)
    assert shot.body["mass_kg"] == 0.62
    pd = pytest.importorskip("pandas")
    df = shot.stations
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns)[:3] == ["station", "t_s", "x_m"] and len(df) == n


# --- errors ----------------------------------------------------------------------------------


def test_bad_field_in_a_shot_file(tmp_path):
    path = copy_ref(tmp_path)
    path.write_text(path.read_text().replace("mass_kg = 0.62", "mass_kg = -1"))
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.load_shot(path)
    err = e.value
    assert isinstance(err, ValueError)
    assert err.file == str(path)
    assert err.field == "model.mass_kg"
    assert err.line is None
    assert "expected a number > 0, found -1" in str(err)
    assert str(err).startswith(str(path))


def test_bad_cell_in_a_table(tmp_path):
    path = copy_ref(tmp_path)
    csv = tmp_path / "REF-CAP-01.csv"
    lines = csv.read_text().splitlines()
    cells = lines[3].split(",")
    cells[5] = "n/a"  # pitch_deg of the third station, line 4
    lines[3] = ",".join(cells)
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.load_shot(path)
    assert e.value.file == str(csv)
    assert e.value.line == 4
    assert e.value.field == "pitch_deg"


def test_toml_syntax_error_has_its_line(tmp_path):
    path = copy_ref(tmp_path)
    text = path.read_text().splitlines()
    text[5] = "mass_kg = = 0.62"  # line 6
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.load_shot(path)
    assert (e.value.file, e.value.line, e.value.field) == (str(path), 6, None)


def test_missing_file_and_bad_config(tmp_path):
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.load_shot(tmp_path / "nope.toml")
    assert e.value.file == str(tmp_path / "nope.toml") and e.value.line is None
    cfg = tmp_path / "bad.fit.toml"
    cfg.write_text('[terms]\nCm = ["a1"]\n\n[fixed]\n"Cm.x9" = 1.0\n')
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.FitConfig(cfg)
    assert e.value.file == str(cfg)
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.FitConfig.from_toml("[terms]\nCm = [\"a1\"\n", name="inline.toml")
    assert e.value.file == "inline.toml" and e.value.line is not None
    with pytest.raises(rangefit.RangefitError):
        rangefit.FitConfig(no_such_field=1)


def test_fit_error_is_a_rangefit_error(in_root, tmp_path):
    # Five stations cannot separate the eight free terms of the reference configuration.
    path = copy_ref(tmp_path)
    csv = tmp_path / "REF-CAP-01.csv"
    csv.write_text("\n".join(csv.read_text().splitlines()[:6]) + "\n")
    shot = rangefit.load_shot(path)
    assert len(shot) == 5
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.fit(shot, rangefit.FitConfig(REF_CONFIG))
    assert "too few" in str(e.value)
    assert e.value.file == str(path) and e.value.line is None and e.value.field is None


def test_campaign_is_the_same_on_one_and_two_threads(in_root, tmp_path):
    one = rangefit.campaign("ranges/campaign/capsule.campaign.toml", jobs=1)
    two = rangefit.campaign("ranges/campaign/capsule.campaign.toml", out=tmp_path, jobs=2, report=False)
    assert (len(one.fits), len(one.groups), one.failures) == (12, 5, [])
    assert [without_times(f.to_dict()) for f in one.fits] == [without_times(f.to_dict()) for f in two.fits]
    assert [without_times(g) for g in one.groups] == [without_times(g) for g in two.groups]
    # The files written are the CLI's: the committed report/ holds the same group result.
    g = json.loads((tmp_path / "M1.5-2.0.group.json").read_text())
    committed = json.loads((ROOT / "report/M1.5-2.0.group.json").read_text())
    assert without_times(g) == without_times(committed)


# --- the other commands ----------------------------------------------------------------------


def test_simulate_then_fit(in_root, tmp_path):
    shot = rangefit.simulate("ranges/examples/specs/EX-HFF-01.toml", seed=7, out=tmp_path)
    assert shot.id == "EX-HFF-01" and Path(shot.path).parent == tmp_path
    r = rangefit.fit(shot)
    assert r.converged
    truth = json.loads((tmp_path / "EX-HFF-01.truth.json").read_text())
    assert truth  # written beside the shot, as the CLI does


def test_fragment_trim(in_root):
    fit = rangefit.fit("ranges/fragment/FRAG-01.toml")
    assert fit.converged
    assert "Cm.s2" in fit.coefficients
    (trim,) = fit.trims
    assert trim["stable"]
    assert abs(trim["alpha_eq_deg"] - 120.0) < 4 * trim["sigma_deg"]
    assert any(f["kind"] == "trimmed" for f in fit.flags)


def test_spin_from_the_motion(in_root):
    fit = rangefit.fit("ranges/examples/EX-SHL-01.toml", "ranges/examples/EX-SHL-01.fit.toml")
    assert fit.converged
    assert fit.spin["source"] == "motion"
    # The fitted spin against the launch spin of the truth file, within 4σ plus 1e-3 of it (the
    # spin decays by ~4e-4 over the 5 m before the first station).
    truth = json.loads(Path("ranges/examples/EX-SHL-01.truth.json").read_text())
    p_launch = truth["case"]["initial"]["p_rad_s"]
    (p,) = [v for v in fit.to_dict()["initial_state"]["values"] if v["name"] == "p_rad_s"]
    assert not p["fixed"]
    assert abs(p["value"] - p_launch) < 4 * p["sigma"] + 1e-3 * p_launch


def test_priors(in_root, tmp_path):
    # The terms of the reference capsule with a prior on its nonlinear damping: the result says
    # what the prior and the data each gave (the same numbers as the CLI's fit JSON).
    cfg = tmp_path / "fit.toml"
    cfg.write_text(
        Path("tests/data/ref-cap-01.fit.toml").read_text()
        + '\n[priors]\n"Cmqs.a2" = { value = -8.0, sigma = 2.7 }\n'
    )
    fit = rangefit.fit("tests/data/reference/REF-CAP-01.toml", cfg)
    assert fit.converged
    (q,) = fit.priors
    assert q["name"] == "Cmqs.a2" and q["source"] == "[priors]"
    assert 0.0 < q["data_share"] < 1.0
    assert q["sigma_posterior"] < min(q["sigma"], q["sigma_data"])
    assert fit.prior_test["dof"] == 1
    (c,) = [c for c in fit.to_dict()["coefficients"] if c["key"] == "Cmqs.a2"]
    assert c["sigma_data"] > c["sigma"]
    plain = rangefit.fit("tests/data/reference/REF-CAP-01.toml", "tests/data/ref-cap-01.fit.toml")
    assert plain.priors == [] and plain.prior_test is None


def test_plan(in_root, tmp_path):
    p = rangefit.plan("tests/data/ref-cap-01.plan.toml")
    assert "combined" in p and p["combined"]["terms"]
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.plan(tmp_path / "missing.plan.toml")
    assert e.value.file is not None


def test_stability_and_report(in_root, tmp_path, ref_fit):
    s = rangefit.stability(ref_fit, mach=[1.55], amplitudes=[2, 5, 10], up_to=35, samples=200)
    assert s["source"] == "REF-CAP-01"
    assert s["machs"] == [1.55]
    files = rangefit.report(ref_fit, tmp_path)
    assert any(f.endswith("REF-CAP-01-report.pdf") for f in files)
    assert all(Path(f).is_file() for f in files)
    # A result read back from its JSON gives the same stability answer.
    (tmp_path / "r.fit.json").write_text(ref_fit.to_json())
    again = rangefit.load_fit(tmp_path / "r.fit.json")
    assert again.coefficients == ref_fit.coefficients
    t = rangefit.stability(again, mach=[1.55], amplitudes=[2, 5, 10], up_to=35, samples=200)
    assert without_times(t) == without_times(s)


def test_campaign_error_names_the_file(tmp_path):
    bad = tmp_path / "bad.campaign.toml"
    bad.write_text('name = "x"\nshots = 3\n')
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.campaign(bad)
    assert e.value.file == str(bad)


def test_flight_is_the_clis_and_the_same_on_one_and_two_threads(in_root, tmp_path):
    example = "ranges/flight/mars-entry.flight.toml"
    one = rangefit.flight(example, samples=100, seed=3, jobs=1)
    two = rangefit.flight(example, out=tmp_path / "py", samples=100, seed=3, jobs=2)
    assert one == two
    assert one["stop"]["samples"] == 100 and one["stop"]["p05"] <= one["stop"]["median"] <= one["stop"]["p95"]
    assert (tmp_path / "py" / "flight.pdf").is_file()
    subprocess.run(
        [str(cli_binary()), "flight", example, "--out", str(tmp_path / "cli"), "--samples", "100", "--seed", "3"],
        check=True,
        capture_output=True,
    )
    assert json.loads((tmp_path / "cli" / "flight.json").read_text()) == one


def test_flight_of_a_fragment_is_about_its_trim(in_root):
    r = rangefit.flight("ranges/flight/fragment-descent.flight.toml")
    fit = json.loads((ROOT / "report/fragment/FRAG-01.fit.json").read_text())
    assert abs(r["alpha_eq_deg"] - fit["trim"][0]["alpha_eq_deg"]) < 1e-9
    assert abs(r["peaks"][0]["about_trim_deg"] - 10.0) < 0.05
    assert 0.0 < r["stop"]["amplitude_deg"] < 2.0
    assert "alpha_eq_deg" in r["stop"]


def test_flight_errors_name_file_and_field(tmp_path):
    bad = tmp_path / "bad.flight.toml"
    src = (ROOT / "ranges/flight/mars-entry.flight.toml").read_text()
    bad.write_text(src.replace('source = "', 'source = "missing-'))
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.flight(bad)
    assert (e.value.file, e.value.field) == (str(bad), "aero.source")
    with pytest.raises(rangefit.RangefitError):
        rangefit.flight(bad, samples=10)


def test_stability_of_a_group_file_is_the_clis(in_root, tmp_path):
    group = "report/M1.5-2.0.group.json"
    s = rangefit.stability(group, mach=[1.75], amplitudes=[2, 5, 10], samples=400)
    subprocess.run(
        [str(cli_binary()), "stability", group, "--mach", "1.75", "--amplitudes", "2,5,10",
         "--samples", "400", "--out", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    (cli,) = tmp_path.glob("*.stability.json")
    assert s == json.loads(cli.read_text())
    t = rangefit.stability(group, mach=[1.75], amplitudes=[2, 5, 10], samples=400, uncertainty="statistical")
    assert t != s
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.stability(group, uncertainty="both")
    assert "uncertainty" in str(e.value)
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.stability(tmp_path / "missing.group.json")
    assert e.value.file == str(tmp_path / "missing.group.json")


def test_stability_of_a_fragment_is_about_its_trim(in_root, tmp_path):
    frag = "report/fragment/FRAG-01.fit.json"
    s = rangefit.stability(frag, mach=[0.57], amplitudes=[5], samples=200)
    assert s["about"]["from"] == "data"
    assert abs(s["about"]["alpha_eq_deg"] - 120.0) < 3 * s["about"]["sigma_deg"]
    assert s["limit_cycles"] == []
    subprocess.run(
        [str(cli_binary()), "stability", frag, "--mach", "0.57", "--amplitudes", "5",
         "--samples", "200", "--out", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    (cli,) = tmp_path.glob("*.stability.json")
    assert s == json.loads(cli.read_text())
    with pytest.raises(rangefit.RangefitError) as e:
        rangefit.stability(frag, about=60.0)
    assert "no statically stable trim" in str(e.value)

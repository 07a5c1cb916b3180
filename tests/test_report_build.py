"""The report builder and ``stabtools report``: numbers checked against independent computations and against
the committed paper report ``reports/paper/summary.json`` (numbers, not bytes)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from stabtools.cli import main
from stabtools.report.build import build_report
from stabtools.report.writer import write_report

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "reports" / "paper" / "summary.json"


@pytest.fixture(scope="module")
def reduced(reduced_report):
    # build_report(size="reduced", jobs=1), built once per test session and shared by the xdist workers
    # (tests/conftest.py); the tests here only read it
    return reduced_report


@pytest.fixture(scope="module")
def committed():
    return json.loads(COMMITTED.read_text())["summary"]


def test_sections_and_outputs(reduced, tmp_path):
    titles = [s.title for s in reduced.sections]
    for t in ("Parameters", "Paper vs ours", "Linearisation and single-vehicle criteria", "Attack regions",
              "Worst-case and stealthiest attacks", "Mixed-ring prediction", "Space-time diagrams",
              "Time-to-collision risk (Table 2)", "Fundamental diagrams (Figs 7 and 9)", "Prediction vs simulation",
              "Paper errata"):
        assert t in titles
    out = write_report(reduced, tmp_path / "rep")
    for name in ("report.md", "report.html", "summary.json"):
        assert (out / name).stat().st_size > 0
    assert list((out / "figures").glob("*.png")) and list((out / "data").glob("*.csv"))
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and 'src="figures/' not in html


def test_wall_clock_values_go_to_timings_json_not_summary(reduced, tmp_path):
    # summary.json must be byte-identical for the same spec and seed: no wall-clock value in it.
    def keys(obj):
        if isinstance(obj, dict):
            for k, v in obj.items():
                yield k
                yield from keys(v)
        elif isinstance(obj, list):
            for v in obj:
                yield from keys(v)

    assert not {"solve_time", "timings_s"} & set(keys(reduced.summary))
    assert reduced.timings["analyses_s"]["total"] > 0
    assert any(k.endswith(".solve_time") for k in reduced.timings["solve_time_s"])
    out = write_report(reduced, tmp_path / "rep", formats=("md",))
    timings = json.loads((out / "timings.json").read_text())
    assert set(timings) == {"analyses_s", "analyses_cpu_s", "solve_time_s", "jobs"} and timings["jobs"] == 1
    assert set(timings["analyses_cpu_s"]) == set(timings["analyses_s"]) - {"total"}


def test_pop_wall_clock_moves_nested_values_by_path():
    from stabtools.report.build import _pop_wall_clock

    s = {"a": {"solve_time": 0.1, "x": 1}, "b": [{"solve_time": 0.2}, {"y": 2}], "solve_time": {"kept": 1}}
    assert _pop_wall_clock(s) == {"summary.a.solve_time": 0.1, "summary.b[0].solve_time": 0.2}
    assert s == {"a": {"x": 1}, "b": [{}, {"y": 2}], "solve_time": {"kept": 1}}


@pytest.mark.slow
def test_same_spec_gives_byte_identical_summary_json(reduced, tmp_path):
    # also across worker counts: the fixture ran its units in one process, this build on 2
    again = build_report(size="reduced", jobs=2)
    a = write_report(reduced, tmp_path / "a", formats=("md",))
    b = write_report(again, tmp_path / "b", formats=("md",))
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()
    for csv in (a / "data").glob("*.csv"):
        assert csv.read_bytes() == (b / "data" / csv.name).read_bytes(), csv.name


def test_energy_section_degrading_type1_gains_raise_energy(reduced):
    # Issue 13: the report says whether the paper's degrading attacks raise the ring's energy use.  The sign
    # is checked against the simulation itself (the unattacked ring of the same batch is the reference).
    titles = [s.title for s in reduced.sections]
    assert "Energy" in titles
    e = reduced.summary["energy"]
    assert e["model"] == "vt-cpem"
    t2 = e["type1-table2"]
    deltas = [float(lbl.split("=")[1]) for lbl in t2["settings"]]
    for d, ch, collided in zip(deltas, t2["ring_change"], t2["collided"], strict=True):
        if d == 0:
            assert ch == 0.0
        elif not collided:
            assert ch > 0, (d, ch)
    assert any("raise the ring's energy use" in v for v in t2["verdicts"])


def test_single_vehicle_numbers(reduced):
    sv = reduced.summary["single_vehicle"]
    assert sv["acc"]["lambda2"] == pytest.approx(19 / 25, rel=1e-14)  # eq. 3.17, Table 1 (exact: 19/25)
    assert sv["acc"]["beta"] == pytest.approx([0.05, 0.10, -0.125])
    # Independent ring equilibrium: 32 IDM + 8 OVRV gaps fill 1400 - 40*5 m.
    def idm_gap(v):
        return (2 + 1.5 * v) / math.sqrt(1 - (v / 30) ** 4)

    v = brentq(lambda v: 32 * idm_gap(v) + 8 * (21.51 + 2.5 * v) - 1200, 0, 29.9, xtol=1e-13)
    assert sv["hdv"]["speed"] == pytest.approx(v, rel=1e-10)


def test_closed_form_comparisons(reduced):
    cf = reduced.summary["attack_regions"]["closed_form"]
    k1, k2, tau = 0.05, 0.10, 2.5
    assert cf["delta_star"] == pytest.approx(tau * k1 + k2 - math.sqrt(k2**2 + 2 * k1), abs=1e-14)  # eq. 3.8
    assert cf["tau_k1"] == pytest.approx(0.125) and cf["parameter_condition"] == pytest.approx(0.125)
    rows = {r["quantity"]: r for r in reduced.summary["paper_comparison"]}
    # τk1 is a formula in the paper, not a printed number: labelled as our evaluation, no self-difference
    assert rows["τk1 (eq. 3.6: r < τk1)"]["paper"].startswith("formula (eq. 3.6), evaluated by us")
    assert rows["τk1 (eq. 3.6: r < τk1)"]["difference"] is None
    for r in reduced.summary["paper_comparison"]:
        assert r["difference"] != 0 or not str(r["paper"]).startswith("formula"), r["quantity"]
    ring = rows["lower end of the destabilising set (ring vs the paper's δ*, eq. 3.8)"]
    assert "entire sweep" not in ring["why"] and "crosses zero" in ring["why"]


def test_table2_values_sit_beside_ours(reduced):
    cells = reduced.summary["ttc_table"]["type1-table2"]["paper_vs_ours"]
    assert cells
    # The paper's printed Table 2 row for delta = 0.12 (1.5 s ... 4.0 s): 0.09, 1, 1, 2, 3, 4 %.
    printed = [c["paper"] for c in cells if c["delta"] == 0.12]
    assert printed == [0.09, 1.0, 1.0, 2.0, 3.0, 4.0]
    # one side-by-side matrix, not one comparison row per cell
    assert sum(r["quantity"].startswith("Table 2") for r in reduced.summary["paper_comparison"]) == 1


def test_prediction_agrees_with_simulation(reduced):
    pv = reduced.summary["prediction_vs_simulation"]
    assert pv["all_classifications_agree"] is True  # rates: see the committed paper-size report below
    # the reference rings make the check able to fail both ways: stable and unstable rings are both present
    assert {r["predicted_class"] for r in pv["rings"]} == {"stable", "unstable"}


def _size_independent(summary):
    """Numbers that do not depend on the spec's size (analytic results at exact roots)."""
    out = {"single_vehicle": summary["single_vehicle"], "closed_form": summary["attack_regions"]["closed_form"],
           "mixed_baseline": summary["mixed_ring"]["baseline"]}
    for name in ("type1-fig3a", "type1-fig3b"):
        out[name] = {k: summary["attack_regions"][name][k]["intervals"] for k in ("destabilizing", "degrading")}
    wc = summary["worst_case"]["type1-fig3a"]
    out["worst"] = {k: wc[k]["delta"] for k in ("worst λ2", "stealthiest destabilising")}
    return out


#: Wall-clock measurements inside results: they vary run to run and are not part of the reproduction.
VOLATILE = {"solve_time", "timings_s", "warnings"}
#: Relative tolerances of figures that amplify last-bit differences of the linear algebra (another CPU or
#: OpenBLAS build: eigenvalues differ by ~1e-14): the residual scatter of the growth-rate fit of the
#: near-neutral reference rings (|Re λ| = 5e-4 1/s, whose δ is itself a root of an eigenvalue) moved by 3.5e-6
#: relative between two machines while every other number agreed to 1e-9.  On one machine the report is
#: identical for any --jobs (test_units_split_per_attack_and_merge_identically_for_any_jobs).
SENSITIVE = {"residual_std": 1e-4}


def _close(a, b, path="$", rel=1e-7):
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            if k not in VOLATILE:
                _close(a[k], b[k], f"{path}.{k}", SENSITIVE.get(k, rel))
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{path}[{i}]", rel)
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=rel, abs=1e-9), path
    else:
        assert a == b, path


def test_regenerated_report_matches_committed_numbers(reduced, committed):
    # The committed reports/paper/ was generated at paper size; the analytic numbers are size independent.
    _close(_size_independent(reduced.summary), _size_independent(committed))
    # The committed simulation numbers obey the identities they must: p_r non-decreasing in the threshold,
    # and every prediction-vs-simulation classification agrees.
    rr = np.array(committed["ttc_table"]["type1-table2"]["risk_ratio_percent"], dtype=float)
    ok = np.all(np.isfinite(rr), axis=1)
    assert np.all(np.diff(rr[ok], axis=1) >= -1e-12)
    assert committed["prediction_vs_simulation"]["all_classifications_agree"] is True
    assert committed["prediction_vs_simulation"]["all_agree"] is True  # every fitted rate within tolerance


@pytest.mark.slow
def test_full_paper_report_reproduces_committed_summary(committed):
    # Deterministic: the same spec gives the same numbers (timings and warnings aside).
    full = build_report().summary
    for key in committed:
        if key in VOLATILE:
            continue
        _close(json.loads(json.dumps(_jsonable(full[key]))), committed[key], key)


def _jsonable(obj):
    from stabtools.report.data import to_jsonable

    return to_jsonable(obj)


def test_cli_report_and_bad_spec_keeps_previous_output(tmp_path, capsys):
    # the CLI path on the TINY spec below (the default spec's build is checked through `reduced`), in this
    # process (--jobs 1: the multi-process build is test_units_split_per_attack_and_merge_identically_for_any_jobs's)
    out, spec = tmp_path / "rep", tmp_path / "tiny.toml"
    spec.write_text(TINY)
    assert main(["report", str(spec), "--out", str(out), "--format", "md", "--quiet", "--jobs", "1"]) == 0
    assert (out / "report.md").exists() and not (out / "report.html").exists()
    before = (out / "summary.json").read_bytes()
    bad = tmp_path / "bad.toml"
    bad.write_text("[attacks]\nname = 1\n")
    capsys.readouterr()
    assert main(["report", str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("stabtools: error: attacks") and err.count("\n") == 1
    assert (out / "summary.json").read_bytes() == before
    assert main(["report", "--out", str(out), "--format", "pdf"]) == 2


@pytest.mark.parametrize("labels", [  # the settings labels of the paper report's energy sections
    ["delta=0", "delta=0.1"], [f"delta={d:g}" for d in (-0.1, -0.08, -0.06, -0.04, -0.02, 0, 0.02, 0.04)],
    [f"delta1={a:g}, delta2={b:g}" for a in (-0.3, 0.8) for b in (-0.7, 0.4)]])
def test_energy_figure_with_flat_labels_fits_inside_unclipped(labels):
    # Up to ENERGY_FLAT_LABELS settings the report saves the energy figure as laid out by tight_layout() (no
    # bbox_inches="tight", one draw): every text, the legend right of the axes included, must lie inside it.
    from test_plotting_simulation import assert_texts_inside_and_apart  # pixel boxes after an Agg draw

    from stabtools.report.simsections import ENERGY_FLAT_LABELS, _energy_figure

    assert len(labels) <= ENERGY_FLAT_LABELS
    n = len(labels)
    changes = {c: np.linspace(-0.02, 0.05 * (k + 1), n) for k, c in enumerate(("ring", "HDV", "ACC", "attacked ACC"))}
    fig = _energy_figure(labels, changes, "Energy per 100 km under table2-type1 (vt-cpem)")
    assert_texts_inside_and_apart(fig, at_least=n + 4)


def test_packaged_errata_equals_reports_copy():
    from importlib import resources

    packaged = resources.files("stabtools.data").joinpath("paper-errata.md").read_text(encoding="utf-8")
    assert packaged == (ROOT / "reports" / "paper-errata.md").read_text(encoding="utf-8")


# Slow (CI runs them with -m slow): each is a further full report build at reduced size (custom_acc's law also
# compiles its own ring kernel, ~30 s once per cache); the default run checks the same build path on the paper
# spec (`reduced`, once per session) and the TINY spec.
@pytest.mark.slow
@pytest.mark.parametrize("name", ["calibration", "custom_acc"])
def test_other_shipped_specs_build(name, tmp_path):
    rep = build_report(ROOT / "reports" / f"{name}.toml", size="reduced")
    out = write_report(rep, tmp_path / name)
    assert (out / "report.html").exists()
    s = rep.summary
    # the ring prediction in the report is the library's own analysis of the spec's unattacked ring
    from stabtools.linear.ring import analyze_ring
    from stabtools.report.spec import load_spec

    spec = load_spec(ROOT / "reports" / f"{name}.toml", size="reduced")
    assert s["mixed_ring"]["baseline"]["max_real_eig"] == pytest.approx(analyze_ring(spec.ring_at()).max_real_eig)
    if name == "custom_acc":
        assert "unstructured" in s["simulations"] and "unstructured" in s["ttc_table"]


# A 10-vehicle ring with two simulated attacks (the per-attack units), a TTC table, fundamental diagrams and the
# energy section: seconds per build.
TINY = """
schema = 1
[ring]
vehicles = 10
length = 350.0
acc_every = 2
[simulation]
dt = 0.2
duration = 60.0
warmup = 20.0
[[attacks]]
name = "t1"
attack = "type1"
delta = [0.0, 0.1]
[[attacks]]
name = "t2"
attack = "type2"
delta1 = [0.0, 0.3]
delta2 = [0.0]
[analyses]
single_vehicle = false
attack_regions = false
worst_case = false
mixed_ring = false
prediction_vs_simulation = false
[analyses.fundamental_diagrams]
lengths = [300.0, 400.0]
duration = 60.0
warmup = 20.0
"""


def test_units_split_per_attack_and_merge_identically_for_any_jobs(tmp_path):
    from stabtools.report.build import plan_units
    from stabtools.report.spec import load_spec

    spec = load_spec(TINY)
    units = plan_units(spec)
    assert units == [("simulations", "t1"), ("simulations", "t2"), ("ttc_table", None),
                     ("fundamental_diagrams", "t1"), ("fundamental_diagrams", "t2"), ("energy", "t1"),
                     ("energy", "t2")]
    one = build_report(spec, jobs=1)
    a = write_report(one, tmp_path / "a", formats=("md",))
    # jobs=2: this process and one worker; jobs=3: two workers racing this process for the next unit
    for jobs in (2, 3):
        b = write_report(build_report(spec, jobs=jobs), tmp_path / f"b{jobs}", formats=("md",))
        assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes(), jobs
        assert (a / "report.md").read_bytes() == (b / "report.md").read_bytes(), jobs
    # merged in attack order, as one serial section would have written them
    assert list(one.summary["fundamental_diagrams"]) == ["t1", "t2"]
    assert list(one.summary["energy"])[-2:] == ["t1", "t2"]
    titles = [s.title for s in one.sections]
    assert titles.count("Space-time diagrams") == 1 and one.timings["jobs"] == 1
    sim = next(s for s in one.sections if s.title == "Space-time diagrams")
    assert sum(getattr(blk, "markdown", "").startswith("Simulation choices") for blk in sim.blocks) == 1
    # the merged units equal one serial call of each section over the whole spec (blocks, numbers, comparisons)
    from stabtools.report.context import ReportContext
    from stabtools.report.simsections import SECTIONS as SIM

    for name, title in (("simulations", "Space-time diagrams"), ("energy", "Energy")):
        ctx = ReportContext(spec)
        serial = SIM[name](ctx)
        merged = next(s for s in one.sections if s.title == title)
        assert merged.blocks == serial.blocks, name
        assert json.dumps(one.summary[name], default=str) == json.dumps(ctx.summary[name], default=str)


def test_jobs_errors_are_one_line(capsys):
    from stabtools.cli.report import MAX_JOBS as CLI_MAX
    from stabtools.report.build import MAX_JOBS, check_jobs
    from stabtools.report.spec_sections import _MAX_JOBS

    assert CLI_MAX == MAX_JOBS == _MAX_JOBS
    with pytest.raises(ValueError, match=r"'jobs' parameter must be an integer in \[1, 256\]\. Got 0"):
        build_report(TINY, jobs=0)
    assert check_jobs(None) is None and check_jobs(3) == 3
    for argv in (["--jobs", "0"], ["--jobs", "x"], ["--scheduler", "tcp://h:1", "--dask-local", "2"]):
        assert main(["report", "--size", "reduced", "--quiet", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_report(tmp_path):
    pytest.importorskip("distributed", reason="the optional extra stabtools[dask] is not installed")
    from stabtools.report.spec import load_spec

    spec = load_spec(TINY)
    a = write_report(build_report(spec, jobs=1), tmp_path / "a", formats=("md",))
    b = write_report(build_report(spec, dask_local=2), tmp_path / "b", formats=("md",))
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()


def test_packaged_spec_source_does_not_depend_on_the_install_path(tmp_path):
    # summary.json's meta.spec names a packaged spec relative to the package (a wheel in site-packages and an
    # editable checkout write the same text); any other file keeps its own path.
    from importlib.resources import files

    from stabtools.report.build import _source_label

    packaged = str(files("stabtools") / "data" / "paper.toml")
    assert _source_label(packaged) == "stabtools/data/paper.toml"
    other = tmp_path / "mine.toml"
    assert _source_label(str(other)) == str(other)


def test_sensitivity_study_takes_the_first_type1_ttc_attack(monkeypatch):
    # the study varies δ: a TTC table whose first attack is Type II (δ1, δ2) used to fail with KeyError 'delta'
    import stabtools.report.simsections as simsections
    from stabtools.report.context import ReportContext
    from stabtools.report.spec import load_spec

    only_t2 = load_spec(TINY + '[analyses.ttc_table]\nattacks = ["t2"]\n')
    section = simsections._sensitivity_block(ReportContext(only_t2))
    assert "No Type I TTC sweep" in section.blocks[0].markdown
    seen = {}

    def fake(sim_deltas, ttc_deltas, *args, **kwargs):
        seen["ttc"] = list(ttc_deltas)
        raise RuntimeError("stop: the arguments are what this test checks")

    monkeypatch.setattr(simsections, "sensitivity", fake)
    both = load_spec(TINY + '[analyses.ttc_table]\nattacks = ["t2", "t1"]\n')
    with pytest.raises(RuntimeError, match="stop"):
        simsections._sensitivity_block(ReportContext(both))
    assert seen["ttc"] == [0.0, 0.1]  # t1's δ values (TINY)

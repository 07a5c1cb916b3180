"""Scenario specs: the shipped specs load, the paper spec is §5.1/Table 1, every error names its key path."""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import fields
from pathlib import Path

import pytest

from stabtools.core.errors import SpecError
from stabtools.linear.ring import ATTACKED, analyze_ring, mixed_ring
from stabtools.models.laws import idm, ovrv
from stabtools.report import spec_types
from stabtools.report.spec import SpecWarning, default_spec_path, load_spec

REPORTS = Path(__file__).resolve().parents[1] / "reports"
SPECS = ("paper.toml", "calibration.toml", "custom_acc.toml")


@pytest.fixture(scope="module")
def paper():
    return load_spec(REPORTS / "paper.toml")


def load(text: str, **kw):
    return load_spec(text, check=kw.pop("check", False), **kw)


# -- the shipped specs ---------------------------------------------------------------------------------------


def test_packaged_paper_spec_is_identical_to_reports_copy():
    assert default_spec_path().read_bytes() == (REPORTS / "paper.toml").read_bytes()


@pytest.mark.parametrize("name", SPECS)
@pytest.mark.parametrize("size", ["paper", "reduced"])
def test_shipped_specs_load_without_warnings(name, size):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spec = load_spec(REPORTS / name, size=size)
    assert spec.size == size
    assert "reduced" in spec.sizes
    assert spec.analyses.enabled()
    for attack in spec.attacks:
        for setting, ring in spec.rings(attack):
            assert ring.labels.count(ATTACKED) == len(spec.ring.attacked_indices)
            assert set(setting) <= set(attack.params)


def test_default_spec_is_the_paper(paper):
    assert load_spec().to_dict() == {**paper.to_dict(), "source": str(default_spec_path())}


def test_paper_table1_parameters(paper):
    # Table 1 of the paper (IDM exponent 4 from eq. 2.13).
    assert paper.hdv_model.defaults == idm().defaults
    assert paper.acc_model.defaults == {"k1": 0.05, "k2": 0.10, "eta": 21.51, "tau": 2.5}
    assert paper.hdv_model.length == paper.acc_model.length == 5.0


def test_paper_ring_is_section_5_1(paper):
    # §5.1: 40 vehicles, 1400 m, 30 m initial gaps, 20 % ACCs evenly spread, half of them attacked, 30 m/s.
    r = paper.ring
    assert (r.vehicles, r.length, r.initial_gap, r.speed_limit) == (40, 1400.0, 30.0, 30.0)
    assert len(r.acc_indices) == 8 and len(r.attacked_indices) == 4
    assert r.acc_indices == (4, 9, 14, 19, 24, 29, 34, 39)
    assert r.attacked_indices == (4, 14, 24, 34)  # alternate ACCs
    # 40 × (5 m + 30 m) = 1400 m: the stated initial gap fills the ring exactly.
    assert r.vehicles * (5.0 + r.initial_gap) == r.length


def test_paper_ring_equals_mixed_ring(paper):
    # The spec's ring builder and ring.mixed_ring (the paper layout) are independent constructions.
    assert paper.ring_at() == mixed_ring(40, 1400.0, hdv=idm(), acc=ovrv())
    ring = paper.ring_at("type1-fig6", {"delta": 0.06})
    assert ring == mixed_ring(
        40, 1400.0, hdv=idm(), acc=ovrv(), attack="type1", attack_params={"delta": 0.06}
    )
    ring2 = paper.ring_at("type2-fig8", {"delta1": 0.4, "delta2": -0.3}, length=2000.0)
    assert ring2 == mixed_ring(
        40, 2000.0, hdv=idm(), acc=ovrv(), attack="type2", attack_params={"delta1": 0.4, "delta2": -0.3}
    )


def test_paper_attack_values(paper):
    # Fig. 6, Table 2, Fig. 7 and Figs 8–9 of the paper.
    assert [s["delta"] for s in paper.attack("type1-fig6").settings] == [-0.10, 0.0, 0.06, 0.10]
    assert [s["delta"] for s in paper.attack("type1-table2").settings] == [
        0.0,
        0.02,
        0.04,
        0.06,
        0.08,
        0.10,
        0.12,
    ]
    assert [s["delta"] for s in paper.attack("type1-fig7").settings] == [
        -0.10,
        -0.08,
        -0.06,
        -0.04,
        -0.02,
        0.0,
        0.02,
    ]
    pairs = [(s["delta1"], s["delta2"]) for s in paper.attack("type2-fig8").settings]
    assert len(pairs) == 20
    assert pairs[:5] == [(-0.3, -0.7), (-0.3, -0.3), (-0.3, 0.0), (-0.3, 0.4), (-0.3, 0.8)]  # Fig. 8(a)-(e)
    assert (0.0, 0.0) in pairs and pairs[-1] == (0.8, 0.8)
    # Fig. 3 windows and Fig. 4's box.
    assert paper.attack("type1-fig3a").bounds == {"delta": (-0.5, 1.0)}
    assert paper.attack("type1-fig3b").bounds == {"delta": (-4.0, 5.0)}
    assert paper.attack("type2-fig4").bounds == {"delta1": (-1.0, 1.0), "delta2": (-1.0, 1.0)}
    assert paper.analyses.ttc_table.thresholds == (1.5, 2.0, 2.5, 3.0, 3.5, 4.0)  # Table 2 columns
    assert paper.report.paper_comparison


def test_reduced_size_overlays(paper):
    red = paper.with_size("reduced")
    assert red.simulation.duration == 200.0 and paper.simulation.duration == 300.0
    assert [s["delta"] for s in red.attack("type1-table2").settings] == [0.0, 0.06, 0.12]
    assert len(red.attack("type2-fig8").settings) == 4
    assert red.analyses.fundamental_diagrams.lengths == (600.0, 1400.0, 2600.0)
    assert red.ring == paper.ring and red.attack("type1-fig6") == paper.attack("type1-fig6")


def test_custom_acc_spec():
    spec = load_spec(REPORTS / "custom_acc.toml")
    m = spec.acc_model
    assert m.name == "cth" and m.length == 4.5
    assert m.param("k1").lower == 0.0
    # tanh'(0) = 1: at dv = 0 and s = s0 + h v the law is zero, and its slope in s is k1.
    assert m.accel(5.0 + 1.5 * 10.0, 0.0, 10.0) == pytest.approx(0.0)
    # acc_share 0.2 of 30 vehicles: 6 ACCs at ⌊(k+1)·30/6⌋ − 1, all attacked (attacked_every = 1).
    assert spec.ring.acc_indices == (4, 9, 14, 19, 24, 29) == spec.ring.attacked_indices
    u = spec.attack("unstructured")
    assert u.stochastic and u.settings == ()
    assert u.schedule == spec_types.ScheduleSpec(
        "piecewise_uniform", 100.0, math.inf, {"delta": -0.05}, {"delta": 0.04}, 10.0, 7
    )
    assert "unstructured" in spec.analyses.simulations.attacks
    assert "unstructured" not in spec.analyses.prediction_vs_simulation.attacks  # needs constant values


def test_acc_share_matches_acc_every():
    a = load("[ring]\nacc_share = 0.2")
    b = load("[ring]\nacc_every = 5")
    assert a.ring.acc_indices == b.ring.acc_indices == (4, 9, 14, 19, 24, 29, 34, 39)


def test_minimal_spec_defaults():
    spec = load_spec("schema = 1")
    assert spec.ring == spec_types.RingSpec(
        acc_indices=spec.ring.acc_indices, attacked_indices=spec.ring.attacked_indices
    )
    assert spec.simulation == spec_types.SimulationSpec()
    assert spec.attacks == ()
    assert spec.analyses.enabled() == spec_types.ANALYSES
    assert spec.analyses.attack_regions.attacks == ()
    assert spec.hdv_model == idm() and spec.acc_model == ovrv()


def test_range_forms():
    spec = load("[[attacks]]\nattack = 'type1'\ndelta = {start = -0.1, stop = 0.1, num = 5}")
    assert [s["delta"] for s in spec.attacks[0].settings] == [-0.1, -0.05, 0.0, 0.05, 0.1]
    spec = load("[[attacks]]\nattack = 'type1'\ndelta = 0.03")
    assert spec.attacks[0].settings == ({"delta": 0.03},)


def test_zip_and_defaults_of_unvaried_parameters():
    spec = load("[[attacks]]\nattack = 'type2'\ndelta1 = [0.1, 0.2]\ndelta2 = [0.3, 0.4]\ncombine = 'zip'")
    assert spec.attacks[0].settings == ({"delta1": 0.1, "delta2": 0.3}, {"delta1": 0.2, "delta2": 0.4})
    spec = load("[[attacks]]\nattack = 'combined'\ndelta = [0.01, 0.02]")
    assert spec.attacks[0].settings == (
        {"delta": 0.01, "delta1": 0.0, "delta2": 0.0},
        {"delta": 0.02, "delta1": 0.0, "delta2": 0.0},
    )


def test_analysis_shorthand_and_default_attack_selection():
    text = """
[[attacks]]
name = "b"
attack = "type1"
bounds = { delta = [-0.1, 0.1] }
[[attacks]]
name = "v"
attack = "type1"
delta = [0.0]
[analyses]
ttc_table = false
"""
    spec = load(text)
    assert not spec.analyses.ttc_table.enabled
    assert spec.analyses.attack_regions.attacks == ("b",)
    assert spec.analyses.simulations.attacks == ("v",)
    assert spec.analyses.mixed_ring.attacks == ("b", "v")


def test_readme_documents_every_key():
    readme = (REPORTS / "README.md").read_text(encoding="utf-8")
    undocumented = (spec_types.ModelSpec, spec_types.AttackSpec)
    sections = [getattr(spec_types, name) for name in spec_types.__all__]
    classes = [c for c in sections if isinstance(c, type) and c not in undocumented]
    derived = {"acc_indices", "attacked_indices"}
    for cls in classes:
        for f in fields(cls):
            if f.name not in derived:
                assert re.search(rf"[`.]{f.name}`", readme), f"{cls.__name__}.{f.name} is not documented"
    for key in (
        "model",
        "expression",
        "params",
        "length",
        "units",
        "domains",
        "max_speed_param",
        "attack",
        "delta",
        "delta1",
        "delta2",
        "combine",
        "bounds",
        "schedule",
        "schema",
        "sizes",
    ):
        assert f"`{key}`" in readme, key
    assert {f.name for f in fields(spec_types.ModelSpec)} >= {"builtin", "expression"}
    assert {f.name for f in fields(spec_types.AttackSpec)} >= {"settings", "bounds"}


# -- errors: one line, starting with the key path ------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        # unknown keys
        ("[ring]\nlenght = 1400", r"^ring\.lenght: unknown key; expected one of acc, acc_every, "),
        ("foo = 1", r"^foo: unknown key; expected one of "),
        ("[[attacks]]\nattack = 'type1'\ndelat = 0.1", r"^attacks\[0\]\.delat: unknown key"),
        (
            "[analyses.ttc]\nenabled = true",
            r"^analyses\.ttc: unknown analysis; expected one of single_vehicle",
        ),
        ("[analyses.ttc_table]\nthreshold = [1.0]", r"^analyses\.ttc_table\.threshold: unknown key"),
        (
            "[simulation.perturbation]\nkind = 'speed_dip'\nsize = 1",
            r"^simulation\.perturbation\.size: unknown",
        ),
        # wrong types
        ("[ring]\nvehicles = '40'", r"^ring\.vehicles: must be an integer\. Got '40' \(string\) instead\.$"),
        ("[ring]\nvehicles = 40.0", r"^ring\.vehicles: must be an integer\. Got 40\.0 \(float\) instead\.$"),
        ("[ring]\nlength = true", r"^ring\.length: must be a number\. Got True \(boolean\) instead\.$"),
        ("ring = 3", r"^ring: must be a table\. Got 3 \(integer\) instead\.$"),
        (
            "[report]\nformats = ['pdf']",
            r"^report\.formats\[0\]: must be one of md, html\. Got 'pdf' instead\.$",
        ),
        ("[simulation]\nscheme = 'rk4'", r"^simulation\.scheme: must be one of euler, ballistic\. Got 'rk4'"),
        ("[[attacks]]\nattack = 'type1'\ndelta = 'big'", r"^attacks\[0\]\.delta: must be a number, an array"),
        ("[[attacks]]\nattack = 'type1'\ndelta = [0.1, 'x']", r"^attacks\[0\]\.delta\[1\]: must be a number"),
        ("attacks = {attack = 'type1'}", r"^attacks: must be an array of tables"),
        ("[analyses]\nsimulations = 3", r"^analyses\.simulations: must be a table\. Got 3"),
        # missing required values
        ("[[attacks]]\nname = 'x'", r"^attacks\[0\]\.attack: missing required value$"),
        ("[models.acc]\nparams = {k1 = 0.1}", r"^models\.acc\.model: missing required value"),
        (
            "[[attacks]]\nattack = 'type1'\ndelta = {start = 0.0, step = 0.1}",
            r"^attacks\[0\]\.delta\.stop: missing",
        ),
        (
            "[[attacks]]\nattack = 'type1'\nschedule = {kind = 'piecewise_uniform', lo = 0.0, hi = 0.1}",
            r"^attacks\[0\]\.schedule\.hold: missing required value$",
        ),
        # attack domains (eq. 4.4: δj > −1) and other bounds
        (
            "[[attacks]]\nattack = 'type2'\ndelta1 = -1.5",
            r"^attacks\[0\]\.delta1: must be > -1\. Got -1\.5 instead\.$",
        ),
        (
            "[[attacks]]\nattack = 'type1'\ndelta = [0.0]\n[[attacks]]\nattack = 'type2'\ndelta1 = -1.5",
            r"^attacks\[1\]\.delta1: must be > -1\. Got -1\.5 instead\.$",
        ),
        (
            "[[attacks]]\nattack = 'type2'\ndelta2 = [0.0, -1.0]",
            r"^attacks\[0\]\.delta2\[1\]: must be > -1\. Got -1 instead\.$",
        ),
        (
            "[[attacks]]\nattack = 'type2'\nbounds = {delta1 = [-2.0, 1.0]}",
            r"^attacks\[0\]\.bounds\.delta1\[0\]: must be >= -1\. Got -2 instead\.$",
        ),
        (
            "[[attacks]]\nattack = 'type1'\nbounds = {delta = [1.0, -1.0]}",
            r"^attacks\[0\]\.bounds\.delta: lower bound must be < upper bound\. Got \[1, -1\] instead\.$",
        ),
        (
            "[[attacks]]\nattack = 'type1'\ndelta1 = 0.1",
            r"^attacks\[0\]\.delta1: does not apply to a type1 attack",
        ),
        ("[[attacks]]\nattack = 'type3'", r"^attacks\[0\]\.attack: must be one of type1, type2, combined\."),
        (
            "[[attacks]]\nname = 'a'\nattack = 'type1'\n[[attacks]]\nname = 'a'\nattack = 'type2'",
            r"^attacks\[1\]\.name: duplicate attack name 'a'$",
        ),
        (
            "[[attacks]]\nattack = 'type2'\ndelta1 = [0.1, 0.2]\ndelta2 = [0.1]\ncombine = 'zip'",
            r"^attacks\[0\]\.combine: 'zip' needs equally many values",
        ),
        (
            "[[attacks]]\nattack = 'type1'\nschedule = {kind = 'constant', hold = 1.0}",
            r"^attacks\[0\]\.schedule\.hold: does not apply to a constant schedule$",
        ),
        (
            "[[attacks]]\nattack = 'type1'\n"
            "schedule = {kind = 'piecewise_uniform', lo = 0.1, hi = 0.0, hold = 1.0}",
            r"^attacks\[0\]\.schedule\.hi: must be > schedule\.lo \(0\.1\)\. Got 0 instead\.$",
        ),
        (
            "[[attacks]]\nattack = 'type2'\n"
            "schedule = {kind = 'piecewise_uniform', lo = -1.0, hi = 0.5, hold = 1.0}",
            r"^attacks\[0\]\.schedule\.lo: must be > -1\. Got -1 instead\.$",
        ),
        (
            "[[attacks]]\nattack = 'type1'\ndelta = 0.1\n"
            "schedule = {kind = 'piecewise_uniform', lo = 0.0, hi = 0.1, "
            "hold = 1.0}",
            r"^attacks\[0\]\.delta: constant values do not apply to a piecewise_uniform schedule",
        ),
        (
            "[[attacks]]\nattack = 'type1'\ndelta = {start = 0.0, stop = 0.1, step = -0.1}",
            r"^attacks\[0\]\.delta\.step: must be > 0\. Got -0\.1 instead\.$",
        ),
        # model parameters (Param domains) and names
        (
            "[models.acc]\nmodel = 'ovrv'\nparams = {k1 = -0.1}",
            r"^models\.acc\.params\.k1: must be > 0\. Got -0\.1 instead\.$",
        ),
        (
            "[models.acc]\nmodel = 'ovrv'\nparams = {k3 = 0.1}",
            r"^models\.acc\.params\.k3: unknown parameter for model ovrv; choose from k1, k2, eta, tau$",
        ),
        ("[models.acc]\nmodel = 'ovrv'\nparams = {k1 = 'x'}", r"^models\.acc\.params\.k1: must be a number"),
        (
            "[models.acc]\nmodel = 'ovrw'",
            r"^models\.acc\.model: unknown model 'ovrw'; choose from fvdm, idm, ovm",
        ),
        ("[models.acc]\nmodel = 'ovrv'\nexpression = 'k*s'", r"^models\.acc: give either 'model'"),
        (
            "[models.acc]\nmodel = 'ovrv'\nunits = {k1 = '1/s'}",
            r"^models\.acc\.units: only applies to a custom 'expression' model$",
        ),
        (
            "[models.acc]\nmodel = 'ovrv'\nlength = -1.0",
            r"^models\.acc\.length: must be >= 0\. Got -1 instead\.$",
        ),
        (
            "[ring]\nacc = 'mine'",
            r"^ring\.acc: unknown model 'mine'; define \[models\.mine\] or use a built-in",
        ),
        (
            "[analyses.single_vehicle]\nmodels = ['hdv']",
            r"^analyses\.single_vehicle\.models\[0\]: unknown model",
        ),
        # custom expressions the safe parser rejects, and their parameters
        (
            "[models.acc]\nexpression = \"__import__('os').system('true')\"\nparams = {}",
            r"^models\.acc\.expression: ",
        ),
        ("[models.acc]\nexpression = 'k*s + q*v'\nparams = {k = 0.1}", r"^models\.acc\.expression: .*q"),
        (
            "[models.acc]\nexpression = 'k*s'\nparams = {k = 0.1, unused = 1.0}",
            r"^models\.acc\.params: parameters declared but not used by model acc: unused$",
        ),
        (
            "[models.acc]\nexpression = 'k*(s - 10) - v'\nparams = {k = -0.1}\ndomains = {k = [0.0, inf]}",
            r"^models\.acc\.params\.k: must be > 0\. Got -0\.1 instead\.$",
        ),
        (
            "[models.acc]\nexpression = 'k*s'\nparams = {k = 0.1}\ndomains = {j = [0.0, 1.0]}",
            r"^models\.acc\.domains\.j: no parameter 'j' in models\.acc\.params$",
        ),
        # impossible rings
        (
            "[ring]\nvehicles = 40\nlength = 150.0",
            r"^ring\.length: 40 vehicles of total length 200 m do not fit in 150 m$",
        ),
        (
            "[ring]\nvehicles = 40\nlength = 1500.0\ninitial_gap = 30.0",
            r"^ring\.initial_gap: 40 vehicles of total length 200 m with 30 m gaps need 1400 m, "
            r"but ring\.length is "
            r"1500 m$",
        ),
        ("[ring]\nvehicles = 1", r"^ring\.vehicles: must be >= 2\. Got 1 instead\.$"),
        ("[ring]\nacc_every = 5\nacc_share = 0.2", r"^ring\.acc_share: give either acc_share or acc_every"),
        (
            "[ring]\nvehicles = 30\nacc_share = 0.25",
            r"^ring\.acc_share: 0\.25 x 30 vehicles is not a whole number",
        ),
        (
            "[analyses.fundamental_diagrams]\nlengths = [150.0, 1400.0]",
            r"^analyses\.fundamental_diagrams\.lengths\[0\]: "
            r"40 vehicles of total length 200 m do not fit in 150 m$",
        ),
        ("[simulation.perturbation]\nvehicle = 40", r"^simulation\.perturbation\.vehicle: must be < 40"),
        (
            "[simulation]\nwarmup = 2000.0",
            r"^simulation\.warmup: must be < duration \(1800 s\)\. Got 2000 instead",
        ),
        ("[simulation]\ndt = 0.0", r"^simulation\.dt: must be > 0\. Got 0 instead\.$"),
        ("[simulation]\ndt = nan", r"^simulation\.dt: must be finite\. Got nan instead\.$"),
        ("[simulation]\ninitial_speed = 'rest'", r"^simulation\.initial_speed: must be a speed \[m/s\] or "),
        # analyses referring to attacks
        (
            "[analyses.ttc_table]\nattacks = ['nope']",
            r"^analyses\.ttc_table\.attacks\[0\]: no attack named 'nope'",
        ),
        (
            "[[attacks]]\nname = 'v'\nattack = 'type1'\ndelta = 0.1\n"
            "[analyses.attack_regions]\nattacks = ['v']",
            r"^analyses\.attack_regions\.attacks\[0\]: attack 'v' has no bounds$",
        ),
        (
            "[[attacks]]\nname = 'b'\nattack = 'type1'\nbounds = {delta = [0.0, 0.1]}\n"
            "[analyses.prediction_vs_simulation]\nattacks = ['b']",
            r"^analyses\.prediction_vs_simulation\.attacks\[0\]: attack 'b' has no constant values$",
        ),
        ("[analyses.single_vehicle]\nspeed = 'fast'", r"^analyses\.single_vehicle\.speed: must be a speed"),
        # sizes and the schema version
        ("[report]\nsize = 'tiny'", r"^report\.size: unknown size 'tiny'; choose from paper$"),
        ("[sizes.paper]\nsimulation = {dt = 0.2}", r"^sizes\.paper: 'paper' is the base spec itself"),
        (
            "[sizes.small]\nsimulation = {dtt = 0.2}\n[report]\nsize = 'small'",
            r"^sizes\.small\.simulation\.dtt: unknown key",
        ),
        (
            "[sizes.small]\nsimulation = {dt = -0.2}\n[report]\nsize = 'small'",
            r"^sizes\.small\.simulation\.dt: must be > 0\. Got -0\.2 instead\.$",
        ),
        (
            "[[attacks]]\nname = 'a'\nattack = 'type2'\n"
            "[sizes.small.attacks.a]\ndelta1 = -3.0\n[report]\nsize = 'small'",
            r"^sizes\.small\.attacks\.a\.delta1: must be > -1\. Got -3 instead\.$",
        ),
        (
            "[sizes.small.attacks.zz]\ndelta = 0.1\n[report]\nsize = 'small'",
            r"^sizes\.small\.attacks\.zz: no attack",
        ),
        ("schema = 2", r"^schema: must be 1\. Got 2 instead\.$"),
    ],
)
def test_spec_errors_name_the_key_path(text, message):
    with pytest.raises(SpecError, match=message) as info:
        load(text)
    assert "\n" not in str(info.value)


def test_impossible_ring_at_standstill():
    # 40 OVRV ACCs with η = 40 m need 40·40 = 1600 m of gaps at standstill, but only 1400 − 40·5 = 1200 m are
    # free (independent arithmetic): the vehicles fit bumper to bumper, yet no equilibrium exists.
    text = "[models.acc]\nmodel = 'ovrv'\nparams = {eta = 40.0}\n[ring]\nacc = 'acc'\nacc_every = 1"
    with pytest.raises(SpecError, match=r"^ring: impossible ring: at standstill the gaps need 1600 m"):
        load(text, check=True)


def test_errors_for_files_and_toml_syntax(tmp_path):
    with pytest.raises(SpecError, match=r"^cannot read spec '.*nope\.toml': No such file or directory$"):
        load_spec(str(tmp_path / "nope.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[ring\nvehicles = 3\n", encoding="utf-8")
    with pytest.raises(SpecError, match=r"bad\.toml: invalid TOML: .*line 1"):
        load_spec(bad)


def test_size_argument_overrides_report_size():
    with pytest.raises(SpecError, match=r"^size: unknown size 'huge'; choose from paper, reduced$"):
        load_spec(REPORTS / "paper.toml", size="huge")


# -- warnings: outside the admissible set (RDC, eq. 3.1), the analyses keep it ----------------------------------


def test_type1_delta_beyond_rdc_warns_with_path():
    # OVRV under Type I: β̃3 = δ − τ k1 (eq. 3.5), so the RDC needs δ < τ k1 = 0.125 (eq. 3.6).
    text = "[[attacks]]\nattack = 'type1'\ndelta = [0.12, 0.13]"
    with pytest.warns(
        SpecWarning,
        match=r"^attacks\[0\]\.delta: delta = 0\.13 is outside the admissible set: "
        r"RDC violated: beta3 < 0",
    ) as record:
        spec = load(text, check=True)
    assert len(record) == 1  # 0.12 is admissible
    assert str(record[0].message).endswith(  # every analysis that takes constant values, in report order
        "; analyses.mixed_ring, analyses.simulations, analyses.ttc_table, analyses.fundamental_diagrams, "
        "analyses.prediction_vs_simulation and analyses.energy still include it")
    assert len(spec.attacks[0].settings) == 2  # and the run continues with both values


def test_piecewise_schedule_corners_warn():
    # A piecewise-uniform process draws from [lo, hi]: its corners are checked (0.2 > τk1 = 0.125, eq. 3.6).
    text = (
        "[[attacks]]\nattack = 'type1'\n"
        "schedule = {kind = 'piecewise_uniform', lo = -0.1, hi = 0.2, hold = 5.0}"
    )
    with pytest.warns(SpecWarning, match=r"^attacks\[0\]\.delta: delta = 0\.2 is outside the admissible set"):
        load(text, check=True)


def test_no_equilibrium_warns():
    # Type I on OVRV: s_e = η + (τ − δ/k1) v (issue 3); at the unattacked ring speed v* ≈ 13.9 m/s and
    # δ = 0.3, s_e = 21.51 − 3.5·13.9 < 0.  Only the analytic mixed-ring scan uses it here: a warning (a
    # simulation from its missing ring equilibrium is an error: tests/test_spec_physical.py).
    text = "[[attacks]]\nattack = 'type1'\ndelta = 0.3\n[analyses]\nmixed_ring = true\n" + "".join(
        f"{a} = false\n" for a in ("simulations", "ttc_table", "fundamental_diagrams", "prediction_vs_simulation",
                                    "energy"))
    with pytest.warns(
        SpecWarning,
        match=r"^attacks\[0\]\.delta: delta = 0\.3 is outside the admissible set: "
        r"the attacked ACC has no equilibrium gap at the ring's equilibrium speed 13\.92 m/s; "
        r"analyses\.mixed_ring still includes it$",
    ):
        load(text, check=True)


def test_attacked_model_is_built_once_per_attack_class():
    # A fundamental-diagram batch builds a thousand rings under one attack: the attacked model (a sympy
    # substitution) is built once per class and shared; a pickled spec (a report worker's) rebuilds it.
    import pickle

    spec = load_spec()
    a, b = spec.attacked_model("type2-fig8"), spec.attacked_model("type2-fig4")
    assert a is b and a is not spec.attacked_model("type1-fig6")
    r1 = spec.ring_at("type2-fig8", {"delta1": 0.4, "delta2": -0.3}, length=1000.0)
    assert r1.vehicles[spec.ring.attacked_indices[0]].model is a
    copy = pickle.loads(pickle.dumps(spec))
    assert "_attacked_models" not in copy.__dict__ and copy == spec
    r2 = copy.ring_at("type2-fig8", {"delta1": 0.4, "delta2": -0.3}, length=1000.0)
    assert analyze_ring(r2).max_real_eig == analyze_ring(r1).max_real_eig

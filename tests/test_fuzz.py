"""Fuzz suite (issue 12): mutated shipped constants, restart and equations
files, hostile API calls and deliberately broken user code.  Every outcome is
a finished run or one clean project error; never a traceback, a crash of this
process, a hang or an unreadable file (tests/fuzzing.py classifies).

Seeded (hypothesis derandomize) and budgeted for CI inside `make test`;
`make fuzz` sets ABHV_FUZZ_SCALE (x12: more than 2000 inputs) and prints the
tally.
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from abhv_auto.engine.build import load_equations
from abhv_auto.engine.constants import KEYS, parse_constants
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.engine.runner import run

from fuzzing import TALLY, mutate, mutations, outcome, record

REPO = Path(__file__).resolve().parents[1]
AB = REPO / "examples" / "ab.c"
CRASHY = REPO / "tests" / "models" / "crashy.c"
SHIPPED = sorted((REPO / "constants").glob("c.*"))
AB_TEXT = ("NDIM=2, IPS=1, IRS=0, ILP=1, ICP=[1], NMX=60, NPR=20, RL0=0.0, RL1=0.15\n"
           "DS=0.01, DSMIN=0.005, DSMAX=0.05, UZR={1: 0.1}, ISP=2, ISW=1\n"
           "EPSL=1e-7, EPSU=1e-7, EPSS=1e-5, ITMX=9, ITNW=5, NWTN=3, JAC=0, MXBF=10\n")
# cut records in mutated restart files are expected; their warning is no news
pytestmark = pytest.mark.filterwarnings("ignore::abhv_auto.engine.errors.FormatWarning")
SCALE = float(os.environ.get("ABHV_FUZZ_SCALE", "1"))
TIMEOUT = 20.0   # per run, seconds: a mutated run that long is stopped (counted "slow")
NMX_CAP = 40     # mutated shipped cases run at most this many steps per branch


def budget(n: int, cap: int = 10**9) -> settings:
    return settings(max_examples=max(1, min(cap, int(n * SCALE))), derandomize=True, deadline=None,
                    database=None, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much,
                                           HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def ab():
    return load_equations(AB)


@pytest.fixture(scope="module")
def crashy():
    return load_equations(CRASHY)


@pytest.fixture(scope="module")
def abhv():
    return load_equations(ndim=4)


@pytest.fixture(scope="module")
def ab_restart(tmp_path_factory, ab):
    out = tmp_path_factory.mktemp("fuzz-restart")
    res = run(AB_TEXT, ab, outdir=out, name="ab")
    return res.files["s"].read_bytes(), [p.lab for p in res.labelled]


def _capped(path: Path):
    c = parse_constants(path)
    if int(c.get("NMX")) > NMX_CAP:
        c["NMX"] = NMX_CAP
    return c


def _check(kind: str):
    assert kind not in ("traceback", "hang", "unreadable"), TALLY.bugs[-1]


# ------------------------------------------------------------ constants files
@budget(60)
@given(ops=mutations())
def test_fuzz_ab_constants(ab, tmp_path_factory, ops):
    f = tmp_path_factory.mktemp("c") / "c.fz"
    f.write_bytes(mutate(AB_TEXT.encode(), ops))
    _check(outcome(lambda out: run(_capped(f), ab, outdir=out, name="fz", timeout=TIMEOUT),
                   timeout=TIMEOUT, what=f"constants {f.read_bytes()!r}"))


@budget(30)
@given(base=st.sampled_from(SHIPPED), ops=mutations())
def test_fuzz_shipped_constants(abhv, tmp_path_factory, base, ops):
    """The shipped case files, mutated, on the generated ABHV model (NMX capped)."""
    f = tmp_path_factory.mktemp("c") / base.name
    f.write_bytes(mutate(base.read_bytes(), ops))

    def call(out):
        run(_capped(f), abhv, outdir=out, timeout=TIMEOUT)
    _check(outcome(call, timeout=TIMEOUT, what=f"{base.name} {ops}"))


# ------------------------------------------------------------ restart files
@budget(40)
@given(ops=mutations(), pick=st.sampled_from([1, 2, 3, 4, -1, "LP1", "HB1", "UZ2", "EP1"]),
       isw=st.sampled_from([1, -1, 2]))
def test_fuzz_restart_file(ab, ab_restart, tmp_path_factory, ops, pick, isw):
    data, _labels = ab_restart
    s = tmp_path_factory.mktemp("s") / "s.ab"
    s.write_bytes(mutate(data, ops))
    _check(outcome(lambda out: run(AB_TEXT, ab, restart=s, outdir=out, name="fz", IRS=pick,
                                   ISW=isw, NMX=NMX_CAP, timeout=TIMEOUT),
                   timeout=TIMEOUT, what=f"restart IRS={pick} {ops}"))


# ------------------------------------------------------------ equations files
@budget(2, cap=6)   # each mutant that compiles costs a kernel build
@given(ops=mutations(max_ops=2))
def test_fuzz_equations_file(tmp_path_factory, ops):
    """Mutated ab.c: a compile error (BuildError), a run, or a crash in the child.
    The build is not timed (a kernel compile on a loaded machine takes minutes)."""
    e = tmp_path_factory.mktemp("e") / "abfz.c"
    e.write_bytes(mutate(AB.read_bytes(), ops))
    what = f"equations {ops}"
    try:
        load_equations(e, kernel=False)   # cheap: the user file alone must compile first
        eq = load_equations(e)
    except AbhvAutoError:
        record("error")
        return
    except Exception as exc:  # noqa: BLE001
        record("traceback", f"{what}: build: {exc!r}")
        _check("traceback")
    _check(outcome(lambda out: run(AB_TEXT, eq, outdir=out, name="fz", timeout=TIMEOUT),
                   timeout=TIMEOUT, what=what))


# ------------------------------------------------------------ broken user code
@budget(12)
@given(mode=st.sampled_from(["func:segv", "func:abort", "func:fpe", "func:exit0", "func:exit3",
                             "func:stack", "func:loop", "stpnt:segv", "pvls:abort", ""]),
       nmx=st.integers(1, 30), isolate_loop=st.booleans())
def test_fuzz_crashing_user_code(crashy, monkeypatch, mode, nmx, isolate_loop):
    monkeypatch.setenv("ABHV_TEST_CRASH", mode)
    text = f"NDIM=1, IPS=1, ICP=[1], NMX={nmx}, NPR=5, DS=0.01, DSMAX=0.01"
    kind = outcome(lambda out: run(text, crashy, outdir=out, name="cr", timeout=2.0),
                   timeout=2.0, what=f"crash {mode} NMX={nmx}")
    _check(kind)
    if mode and nmx > 7:   # the failure comes after the 7th point
        assert kind in ("error", "slow")


# ------------------------------------------------------------ the Python API
VALUES = st.one_of(
    st.integers(-2**64, 2**64), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8), st.none(), st.booleans(),
    st.lists(st.integers(-5, 2**40), max_size=3),
    st.dictionaries(st.one_of(st.integers(-3, 2**33), st.text(max_size=3)),
                    st.one_of(st.floats(), st.integers(), st.text(max_size=2)), max_size=2),
    st.recursive(st.integers(0, 3), lambda x: st.lists(x, max_size=2), max_leaves=30),
)


@budget(40)
@given(key=st.sampled_from(KEYS), value=VALUES)
def test_fuzz_api_overrides(ab, key, value):
    _check(outcome(lambda out: run(AB_TEXT, ab, outdir=out, name="fz", timeout=TIMEOUT,
                                   **{key: value}),
                   timeout=TIMEOUT, what=f"run(**{{{key!r}: {value!r}}})"))


def test_fuzz_tally():
    """Printed for `make fuzz` (run with -s); zero bugs over everything above."""
    print("\nfuzz: " + TALLY.summary())
    for b in TALLY.bugs:
        print("  " + b.replace("\n", "\n  "))
    assert not TALLY.bugs
    if SCALE >= 12:
        assert TALLY.inputs >= 2000

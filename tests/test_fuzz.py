"""Fuzz suite (issues 12 and 20): mutated shipped constants, restart, equations
(C and Fortran), script and study files; the CLI, `abhv-auto script`, serial sweeps,
reruns over existing output, header widths at the fixed-width limits, user functions
named like the kernel's internals, stops of runs stuck in user code, hostile API
calls.  Every outcome is a finished run or one clean project error: never a
traceback, a crash of this process, a hang, an unreadable file, a lost earlier
set of files or a silently wrong result (tests/fuzzing.py classifies and files each
bug with a reproducer; its PENDING list names the classes fixed on other branches).

Seeded (hypothesis derandomize) and budgeted for CI inside `make test`;
`make fuzz` sets ABHV_FUZZ_SCALE (x12: more than 3000 inputs) and prints the
tally.  The surfaces' tests live in tests/fuzz_surfaces.py and run from here, so
that the tally below comes last.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from abhv_auto.engine.build import load_equations
from abhv_auto.engine.constants import KEYS, parse_constants
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.engine.runner import run

import fuzz_inputs as fi
from fuzz_settings import AB, AB_TEXT, CRASHY, F90, REPO, SCALE, TIMEOUT, budget, check
from fuzzing import TALLY, mutate, mutations, outcome

SHIPPED = sorted((REPO / "constants").glob("c.*"))
# cut records in mutated restart files are expected; their warning is no news
pytestmark = pytest.mark.filterwarnings("ignore::abhv_auto.engine.errors.FormatWarning")
NMX_CAP = 40     # mutated shipped cases run at most this many steps per branch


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


def _check(kind: str, surface: str = "api"):
    check(surface, kind)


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
        TALLY.add("api", "error", what)
        return
    except Exception as exc:  # noqa: BLE001
        _check(TALLY.add("api", "traceback", f"{what}: build: {exc!r}"))
        return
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
                   timeout=2.0, what=f"crash {mode} NMX={nmx}", may_time_out=mode == "func:loop")
    _check(kind)
    if mode and nmx > 7:   # the failure comes after the 7th point
        assert kind == "error"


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


@pytest.fixture(scope="module")
def models(tmp_path_factory, ab, crashy):
    """Everything the surfaces share, built once: the models, a first ab run with its
    HB1, a complete b./s./d. set to rerun over, the kernel's internal names."""
    d = tmp_path_factory.mktemp("fuzz-models")
    first = run(REPO / "examples" / "c.ab.1", ab, outdir=d / "first", name="ab1")
    clean = run(AB_TEXT, ab, outdir=d / "set", name="ab")
    return _Shared({
        "ab": ab, "crashy": crashy, "first": first,
        "nan": load_equations(fi.NAN_START), "linear": load_equations(fi.linear_model()),
        "singular": load_equations(REPO / "tests" / "models" / "singular_start.c"),
        "f90": load_equations(F90),
        "set": d / "set", "s_ab": clean.files["s"], "s_bytes": first.files["s"].read_bytes(),
        "internal": fi.kernel_internal_names(),
    })


class _Shared(dict):
    """The models fixture; a short repr for hypothesis' report of a failing input."""

    def __repr__(self) -> str:
        return "<fuzz models>"


@pytest.fixture(scope="module")
def workdir(tmp_path_factory, models):
    """The files a CLI input finds in its current directory (copied per input)."""
    d = tmp_path_factory.mktemp("fuzz-cwd")
    for f in [AB, F90, REPO / "examples" / "c.ab.1", REPO / "examples" / "c.ab.2", CRASHY]:
        shutil.copy(f, d / f.name)
    return d


from fuzz_surfaces import *  # noqa: E402,F401,F403 - collected here, before the tally


@pytest.mark.parametrize("source,key", [(AB, b"f[1] ="), (AB, b"#include"), (F90, b"F(2) =")],
                         ids=["C-stray", "C-quoted", "Fortran"])
def test_build_error_quotes_bytes_that_are_no_utf8(tmp_path, source, key):
    """A compile error on a line holding bytes that are no UTF-8 (the compiler quotes
    the line raw): one BuildError naming the file, not a UnicodeDecodeError (found by
    the Fortran fuzz: b'\\xfe\\xff' inserted into an assignment; gcc escapes a stray
    byte but quotes an #error line as it is)."""
    text = source.read_bytes()
    bad = tmp_path / f"abutf{source.suffix}"
    assert key in text
    broken = (key[:-1] + b"\xfe\xff=" if key.endswith(b"=")
              else b"#error no \xfe\xff UTF-8\n" + key)
    bad.write_bytes(text.replace(key, broken, 1))
    with pytest.raises(AbhvAutoError) as e:
        load_equations(bad)
    assert bad.name in str(e.value)


def test_fuzz_sources_compile_without_warnings():
    """The fuzz files themselves: no invalid escape sequence (issue 21 item 7), no other
    compile-time warning, so a run of the suite shows none of ours."""
    import warnings
    for f in sorted((REPO / "tests").glob("*fuzz*.py")):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            compile(f.read_text(), str(f), "exec")


def test_fuzz_tally():
    """Printed for `make fuzz` (run with -s): no bug outside PENDING over everything above,
    and at scale 12 at least 3000 inputs."""
    print("\nfuzz: " + TALLY.summary())
    for cls, bugs in sorted(TALLY.bugs.items()):
        for b in bugs[:3]:
            print(f"  {cls}: " + b.replace("\n", "\n    "))
    assert not TALLY.open_bugs(), sorted(TALLY.open_bugs())
    if SCALE >= 12:
        assert TALLY.inputs >= 3000, TALLY.inputs

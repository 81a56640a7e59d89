"""The fuzz of issue 20's surfaces: the CLI, `abhv-auto script`, sweeps, Fortran,
reruns over existing output, header widths, symbol clashes, --in-process stops and
the API's argument checks.  Collected through tests/test_fuzz.py (its fixtures and
budget), so `make fuzz` counts them all in one tally."""
from __future__ import annotations

import os
import shutil
import warnings
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from abhv_auto.engine import io as aio
from abhv_auto.engine.build import load_equations
from abhv_auto.engine.errors import AbhvAutoError, FormatWarning
from abhv_auto.engine.runner import run

import fuzz_inputs as fi
from fuzz_cli import AFTER_SIGTERM, abhv_auto, classify, forked
from fuzz_settings import AB, AB_TEXT, F90, REPO, SCALE, TIMEOUT, budget, check, fresh
from fuzzing import (TALLY, file_set, lost_previous, mutate, mutations, outcome,
                     short, unreadable_files)

CLI_TIMEOUT = 90.0   # a CLI input still running after this is a hang (builds are cached)
C_TOKENS = ["0", "-1", "1e999", "nan", ";", "{", "}", "(", ")", "*", "/", "return 1;",
            "exit(3);", "abort();", "for(;;);", "\\", "#include <nosuch.h>"]
F_TOKENS = ["0", "-1", "1D999", "(", ")", "END", "RETURN", "STOP 3", "CALL ABORT()",
            "DO WHILE (.TRUE.)", "&", "!", "'", "IMPLICIT NONE"]


# ------------------------------------------------------------ the CLI
@budget(15)
@given(ops=mutations(), eq=st.sampled_from(["ab.c", "ab.f90"]),
       cname=st.sampled_from(["c.ab.1", "c.odd name", "c.\u00e9t\u00e9", "c.a.b.c",
                              "c." + "n" * 200]),
       outname=st.sampled_from(["out", "o u t", "\u00fcn\u00ef/deep/er", "c.ab.1", "-dash",
                                "x" * 240]),
       flags=st.lists(st.sampled_from(["--in-process", "--auto-table", "--timeout=40"]),
                      unique=True, max_size=2))
def test_fuzz_cli_run(workdir, ops, eq, cname, outname, flags):
    d = fresh(workdir)
    (d / cname).write_bytes(mutate((REPO / "examples" / "c.ab.1").read_bytes(), ops))
    child = abhv_auto(["run", cname, "-e", eq, *flags, "-o", outname], d, CLI_TIMEOUT)
    kind, note = classify(child, outdirs=[d / outname, d])
    if kind == "error" and "--timeout=40" in flags and child.seconds >= 40:
        kind = "hang"   # our own timeout stopped it: no pass
    check("cli", TALLY.add("cli", kind, f"{note} | {cname}: {short((d / cname).read_bytes())}"))
    shutil.rmtree(d, ignore_errors=True)


@budget(6)
@given(ops=mutations(), irs=st.sampled_from(["7", "'HB1'", "2", "-1", "99", "0"]))
def test_fuzz_cli_restart(models, workdir, ops, irs):
    """`run c.ab.2 -s s.fz`: a corrupt restart file is one error, never a traceback."""
    d = fresh(workdir)
    (d / "s.fz").write_bytes(mutate(models["s_bytes"], ops))
    (d / "c.fz").write_text((REPO / "examples" / "c.ab.2").read_text()
                            .replace("IRS = 0", f"IRS = {irs}").replace("NMX = 40", "NMX = 10"))
    child = abhv_auto(["run", "c.fz", "-e", "ab.c", "-s", "s.fz", "-o", "out"], d, CLI_TIMEOUT)
    kind, note = classify(child, outdirs=[d / "out"])
    check("cli", TALLY.add("cli", kind, f"{note} | IRS={irs}, s.fz mutated by {ops}"))
    shutil.rmtree(d, ignore_errors=True)


ARGV_TOKENS = ["run", "script", "sweep", "trim", "modal", "-e", "-s", "-o", "--timeout",
               "--in-process", "--phi", "--de", "--gamma", "--json", "--serial", "--limit",
               "c.ab.1", "ab.c", "ab.f90", "s.nosuch", "nosuch", "", "-", "--", "0", "-1",
               "nan", "inf", "1e999", "0.3", "--help", "--nosuch", "\u00e9", "x" * 300,
               "/dev/null", "/", "."]


@budget(10)
@given(argv=st.lists(st.sampled_from(ARGV_TOKENS), min_size=0, max_size=6))
def test_fuzz_cli_argv(workdir, argv):
    """Any command line: exit 0, 1 or 2 with one line, never a traceback."""
    if "sweep" in argv and "--serial" not in argv:
        argv = argv + ["--serial"]    # no local Dask cluster per input
    d = fresh(workdir)
    child = abhv_auto(argv, d, CLI_TIMEOUT)
    kind, note = classify(child, outdirs=[d])
    check("cli", TALLY.add("cli", kind, note))
    shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------ abhv-auto script
@budget(6)
@given(which=st.one_of(st.sampled_from(fi.SCRIPT_LINES), mutations(max_ops=3)))
def test_fuzz_script(workdir, which):
    d = fresh(workdir)
    if isinstance(which, str):
        text = (fi.SCRIPT_HEAD + which + "\n").encode()
    else:
        text = mutate((REPO / "examples" / "ab.auto").read_bytes(), which)
    (d / "fz.auto").write_bytes(text)
    child = abhv_auto(["script", "fz.auto"], d, CLI_TIMEOUT)
    kind, note = classify(child, outdirs=[d])
    check("script", TALLY.add("script", kind, f"{note} | fz.auto: {short(text, 200)}"))
    shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------ reruns over existing output
def _hostile_start(kind: str, ops, models):
    """(constants text, equations, run keywords, environment) of a run that the kernel
    or the start refuses (issue 20 item 1), or a mutated one."""
    ab, crashy, nan, singular = models["ab"], models["crashy"], models["nan"], models["singular"]
    one = "NDIM=1, IPS=1, ICP=[1], NMX=20, NPR=5, DS=0.01, DSMAX=0.05, RL1=1"
    return {
        "dsmin>dsmax": (AB_TEXT.replace("DSMIN=0.005", "DSMIN=0.5"), ab, {}, {}),
        "nan at start": (one, nan, {}, {}),
        "singular start": (one, singular, {}, {}),
        "segv in stpnt": (one, crashy, {}, {"ABHV_TEST_CRASH": "stpnt:segv"}),
        "abort in stpnt": (one, crashy, {}, {"ABHV_TEST_CRASH": "stpnt:abort"}),
        "wrong NDIM restart": (one, crashy, {"restart": models["s_ab"], "IRS": 2}, {}),
        "no such label": (AB_TEXT, ab, {"restart": models["s_ab"], "IRS": 77}, {}),
        "mutated": (mutate(AB_TEXT.encode(), ops).decode("utf-8", "replace"), ab,
                    {"NMX": 40}, {}),
    }[kind]


IN_PROCESS_SAFE = {"dsmin>dsmax", "nan at start", "singular start", "no such label"}
START_KINDS = ["dsmin>dsmax", "nan at start", "singular start", "segv in stpnt",
               "abort in stpnt", "wrong NDIM restart", "no such label", "mutated"]


def _previous_set(models, outdir: Path, name: str) -> dict:
    for k in "bsd":
        shutil.copy(models["set"] / f"{k}.ab", outdir / f"{k}.{name}")
    return file_set(outdir, name)


def _lost_check(before, name):
    def verdict(outdir: Path, kind: str) -> str:
        if kind == "ok":
            return ""
        lost = lost_previous(outdir, name, before)
        return f"lost: {lost}" if lost else ""
    return verdict


@budget(15)
@given(start=st.sampled_from(START_KINDS), ops=mutations(), isolate=st.booleans())
def test_fuzz_rerun_api(models, tmp_path_factory, start, ops, isolate):
    """A rerun into a directory holding a complete set of the same name: a failure
    before its first accepted point leaves that set byte-identical."""
    text, eq, kw, env = _hostile_start(start, ops, models)
    if start not in IN_PROCESS_SAFE:
        isolate = True   # a crash in user code (or a wrong NDIM's overrun) would end pytest
    out = tmp_path_factory.mktemp("rerun")
    before = _previous_set(models, out, "ab")
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        kind = outcome(lambda o: run(text, eq, outdir=o, name="ab", timeout=TIMEOUT,
                                     isolate=isolate, **kw),
                       timeout=TIMEOUT, what=f"rerun {start} isolate={isolate} {short(text, 200)}",
                       surface="rerun", outdir=out, check=_lost_check(before, "ab"))
    finally:
        for k, v in old.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
    check("rerun", kind)
    shutil.rmtree(out, ignore_errors=True)


@budget(6)
@given(start=st.sampled_from(START_KINDS[:5] + ["mutated"]), ops=mutations(),
       in_process=st.booleans())
def test_fuzz_rerun_cli(models, workdir, start, ops, in_process):
    text, eq, kw, env = _hostile_start(start, ops, models)
    d = fresh(workdir)
    (d / "out").mkdir()
    before = _previous_set(models, d / "out", "fz")
    (d / "c.fz").write_text(text)
    flags = ["--in-process"] if in_process else []
    child = abhv_auto(["run", "c.fz", "-e", str(eq.source_path), "-o", "out", *flags], d,
                      CLI_TIMEOUT, env=env)
    # a crash in user code under --in-process ends the interpreter (README): a signal
    allowed = (0, 1, 2) + ((-6, -11) if in_process and env else ())
    kind, note = classify(child, outdirs=[d / "out"], allowed=allowed)
    if kind not in ("ok", "hang", "traceback"):
        lost = lost_previous(d / "out", "fz", before)
        if lost:
            kind, note = "lost", f"{note} | {lost}"
    check("rerun", TALLY.add("rerun", kind, f"{note} | rerun {start}: {short(text, 200)}"))
    shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------ header widths
def _relabelled(data: bytes, lab: int, d: Path) -> Path:
    """The ab restart file with its labels moved up to `lab` (..., lab - 1, lab): the
    widest label the s. header's I6 holds is 99999, the file itself must be writable."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        sols = aio.read_s(_write(d / "s.orig", data))
    for i, s in enumerate(sols):
        s.lab = lab - (len(sols) - 1) + i
    f = d / "s.wide"
    aio.write_solutions(f, sols)
    return f


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


HEADER_CASES = (["ntst"] * 4 + ["index", "label", "ndim", "labels9999"]
                + (["ntot"] if SCALE >= 4 else []))


@budget(10)
@given(case=st.sampled_from(HEADER_CASES), ntst=st.sampled_from(fi.WIDE_NTST),
       ncol=st.sampled_from([4, 7]), index=st.sampled_from(fi.WIDE_INDEX),
       ndim=st.sampled_from(fi.WIDE_NDIM))
def test_fuzz_header_widths(models, tmp_path_factory, case, ntst, ncol, index, ndim):
    """Sizes at the fixed-width limits of b./s./d.: a run either refuses them with one
    error before it starts or writes files our own reader reads back."""
    ab, first = models["ab"], models["first"]
    d = tmp_path_factory.mktemp("wide")
    if case == "ntst":      # periodic orbits from HB1: NTST/NCOL in the s. header
        call = lambda o: run(REPO / "examples" / "c.ab.2", ab, restart=first, IRS="HB1",
                             outdir=o, name="w", NTST=ntst, NCOL=ncol, NMX=3, NPR=0,
                             timeout=TIMEOUT)
        what = f"run(c.ab.2, IRS='HB1', NTST={ntst}, NCOL={ncol}, NMX=3)"
    elif case == "index":   # a parameter index at AUTO's limit
        call = lambda o: run(AB_TEXT, ab, outdir=o, name="w", NPAR=index,
                             UZR={index: 0.5, 1: 0.1}, NMX=20, timeout=TIMEOUT)
        what = f"run(ab, NPAR={index}, UZR={{{index}: 0.5}})"
    elif case == "label":   # restart labels near 9999
        s = _relabelled(models["s_bytes"], index, d)
        call = lambda o: run(AB_TEXT, ab, restart=s, IRS=index, outdir=o, name="w", NMX=20,
                             NPR=4, timeout=TIMEOUT)
        what = f"restart from labels {index}.. (IRS={index}, NPR=4)"
    elif case == "labels9999":   # NMX/NPR giving labels up to the limit
        call = lambda o: run({"NDIM": 1, "IPS": 1, "ICP": [1], "NMX": index, "NPR": 1,
                              "DS": 1e-3, "DSMIN": 1e-3, "DSMAX": 1e-3, "RL1": 1e9, "JAC": 1},
                             models["linear"], outdir=o, name="w", timeout=TIMEOUT)
        what = f"run(linear, NMX={index}, NPR=1)"
    elif case == "ndim":
        call = lambda o: run({"NDIM": ndim, "IPS": 1, "ICP": [1], "NMX": 4, "JAC": 1,
                              "DS": 0.01, "DSMAX": 0.05, "UZR": {1: 0.02}}, models["linear"],
                             outdir=o, name="w", timeout=TIMEOUT)
        what = f"run(linear, NDIM={ndim}, NMX=4)"
    else:                   # NTOT past 99999: the PT field of b. rows
        call = lambda o: run({"NDIM": 1, "IPS": 1, "ICP": [1], "NMX": 100002, "NPR": 0,
                              "JAC": 1, "DS": 1e-7, "DSMIN": 1e-7, "DSMAX": 1e-7,
                              "RL1": 1e9}, models["linear"], outdir=o, name="w",
                             timeout=4 * TIMEOUT)
        what = "run(linear, NMX=100002)"
    check("header", outcome(call, timeout=TIMEOUT, what=what, surface="header"))
    shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------ symbol clashes
def _same_rows(path: Path, want: list) -> bool:
    try:
        got = [np.asarray(br.data) for br in aio.read_b(path)]
    except Exception:  # noqa: BLE001 - missing or unreadable: not the clean run's rows
        return False
    return len(got) == len(want) and all(a.shape == b.shape and np.array_equal(a, b)
                                         for a, b in zip(got, want))


def _clash_runs(d: Path, equations: str, periodic: bool) -> list:
    """(argv, b. file to compare) of the CLI runs of a clash input in d: AB_TEXT, and
    for the periodic solver's names c.ab.1 then c.ab.2 from its HB (label 7)."""
    (d / "c.clash").write_text(AB_TEXT)
    runs = [(["run", "c.clash", "-e", equations, "-o", "out"], "b.clash")]
    if periodic:
        (d / "c.clash1").write_text((REPO / "examples" / "c.ab.1").read_text())
        (d / "c.clash2").write_text((REPO / "examples" / "c.ab.2").read_text()
                                    .replace("IRS = 0", "IRS = 7").replace("NMX = 40", "NMX = 10"))
        runs += [(["run", "c.clash1", "-e", equations, "-o", "out"], None),
                 (["run", "c.clash2", "-e", equations, "-s", "out/s.clash1", "-o", "out"],
                  "b.clash2")]
    return runs


def _clash_truth(models, workdir) -> dict:
    """The same CLI runs with the plain ab.c: the rows every clash input must give."""
    if "clash_truth" not in models:
        d = fresh(workdir)
        truth = {}
        for argv, bfile in _clash_runs(d, "ab.c", periodic=True):
            child = abhv_auto(argv, d, CLI_TIMEOUT)
            assert child.rc == 0, child.repro()
            if bfile is not None:
                truth[bfile] = [np.asarray(br.data) for br in aio.read_b(d / "out" / bfile)]
        models["clash_truth"] = truth
        shutil.rmtree(d, ignore_errors=True)
    return models["clash_truth"]


@budget(4, cap=60)   # each input compiles a user file (~0.3 s) and starts 1-2 CLI runs
@given(picks=st.lists(st.integers(0, 10**6), min_size=1, max_size=3, unique=True),
       form=st.sampled_from(fi.CLASH_FORMS))
def test_fuzz_symbol_clash(models, workdir, picks, form):
    """ab.c with functions or data named like kernel internals (ae_eval, ...), run by the
    CLI in a fresh process (where the user library is the first one loaded, so the
    dynamic linker would let its names win): the b. rows equal the clean run's, bit
    for bit (the model's values are the same)."""
    names = models["internal"]
    chosen = sorted({names[i % len(names)] for i in picks})
    truth = _clash_truth(models, workdir)
    d = fresh(workdir)
    (d / "abclash.c").write_text(fi.clash_source(chosen, form))
    runs = _clash_runs(d, "abclash.c", periodic=any(n.startswith("bvp_") for n in chosen))
    what = f"ab.c + {form} {chosen}"
    kind, note = "ok", ""
    for argv, bfile in runs:
        child = abhv_auto(argv, d, CLI_TIMEOUT)
        kind, note = classify(child, outdirs=[d / "out"])
        if kind in ("traceback", "hang", "unreadable"):
            break
        if kind == "error" and "compil" in child.err.lower():
            break   # a name the C compiler refuses (a clash with a header): no run
        if bfile is not None and not _same_rows(d / "out" / bfile, truth[bfile]):
            kind, note = "wrong", f"{note} | {bfile}: the b. rows differ from the clean run's"
            break
        if kind == "error":
            kind, note = "wrong", f"{note} | the clean run of this input finishes"
            break
    check("symbols", TALLY.add("symbols", kind, f"{what}: {note}"))
    shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------ --in-process stops
@budget(4, cap=4)
@given(mode=st.sampled_from(["timeout", "sigterm"]), in_process=st.booleans())
def test_fuzz_stop_in_user_code(workdir, mode, in_process):
    """A run stuck in user code (func loops forever) stops on --timeout 2 (exit 1) and on
    SIGTERM (exit 143, 130 before issue 20), also with --in-process, within seconds."""
    d = fresh(workdir)
    (d / "c.cr").write_text("NDIM=1, IPS=1, ICP=[1], NMX=50, NPR=5, DS=0.01, DSMAX=0.01\n")
    args = ["run", "c.cr", "-e", "crashy.c"] + (["--in-process"] if in_process else [])
    env = {"ABHV_TEST_CRASH": "func:loop"}
    looping = lambda: (d / "b.cr").is_file()   # noqa: E731 - points written, then the loop
    if mode == "timeout":
        child = abhv_auto(args + ["--timeout", "2"], d, 10.0, env=env, started=looping)
        allowed = (1, 2) if in_process else (1,)   # 2: the combination refused (issue 20)
    else:
        child = abhv_auto(args, d, 8.0, env=env, started=looping, term=True)
        allowed = AFTER_SIGTERM
    surface = "inprocess" if in_process else "cli"
    kind, note = classify(child, outdirs=[d], allowed=allowed)
    check(surface, TALLY.add(surface, kind, f"{note} ({mode}, func loops forever)"))
    shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------ sweeps
def _study_dir(tmp_path_factory, text: str, files: dict) -> Path:
    d = tmp_path_factory.mktemp("study")
    for name, content in files.items():
        (d / name).write_text(content)
    (d / "fz.toml").write_text(text)
    return d


def _warns(text: str) -> bool:
    """Does this say that sampling has nothing to sample (however it is worded)?"""
    low = text.lower()
    return "warn" in low or "nothing to sample" in low or "no parameters to sample" in low


def _serial_sweep(d: Path):
    """(variant statuses, warnings) of a serial sweep; a warning is a Python warning or
    a line saying so on stdout/stderr (or the log), whichever way the study gives it."""
    import contextlib
    import io
    import logging

    from abhv_auto.study.sweep import sweep
    text = io.StringIO()
    handler = logging.StreamHandler(text)
    logging.getLogger().addHandler(handler)
    try:
        with warnings.catch_warnings(record=True) as caught, \
                contextlib.redirect_stderr(text), contextlib.redirect_stdout(text):
            warnings.simplefilter("always")
            res = sweep(d / "fz.toml", "serial", outdir=d / "out", progress=False)
    finally:
        logging.getLogger().removeHandler(handler)
    said = [ln for ln in text.getvalue().splitlines() if _warns(ln)]
    return (list(res.variants["status"]), [str(w.message) for w in caught] + said)


@budget(8)
@given(which=st.one_of(st.integers(0, len(fi.STUDY_CONFIG_ERRORS)),
                       mutations(max_ops=3, tokens=fi.STUDY_TOKENS)))
def test_fuzz_sweep_api(tmp_path_factory, which):
    """Serial sweeps (in a forked child: a study that never ends is a hang, not a stuck
    suite): configuration errors raise one project error before any variant runs."""
    config_error = isinstance(which, int) and which < len(fi.STUDY_CONFIG_ERRORS)
    if config_error:
        label, text, files = fi.STUDY_CONFIG_ERRORS[which]
    elif isinstance(which, int):
        label, text, files = ("nothing to sample", fi.STUDY_NOTHING_TO_SAMPLE,
                              {"c.rate": fi.RATE_CONSTANTS})
    else:
        label = f"mutated {which}"
        text = mutate(fi.study_text().encode(), which).decode("utf-8", "replace")
        files = {"c.rate": fi.RATE_CONSTANTS}
    d = _study_dir(tmp_path_factory, text, files)
    status, value = forked(lambda: _serial_sweep(d), 6 * TIMEOUT)
    what = f"sweep {label}: {short(text, 240)}"
    if status == "hang":
        kind, note = "hang", f"still running after {value:.0f} s"
    elif status == "raised":
        name, ours, msg, tb = value
        kind, note = ("error", msg) if ours else ("traceback", tb or f"{name}: {msg}")
    else:
        statuses, warned = value
        kind, note = "ok", ""
        if config_error:
            kind, note = "wrong", f"no error, variants {statuses}"
        elif label == "nothing to sample" and not warned:
            kind, note = "wrong", f"samples = 2 with nothing to sample: no warning, {statuses}"
    bad = [] if kind in ("traceback", "hang") else unreadable_files(d / "out")
    if bad:
        kind, note = "unreadable", str(bad)
    check("sweep", TALLY.add("sweep", kind, f"{what} -> {note}"))
    shutil.rmtree(d, ignore_errors=True)


@budget(2, cap=len(fi.STUDY_CONFIG_ERRORS) + 1)
@given(which=st.integers(0, len(fi.STUDY_CONFIG_ERRORS)))
def test_fuzz_sweep_cli(tmp_path_factory, which):
    """`abhv-auto sweep --serial`: a configuration error exits 1 with one line; sampling
    with nothing to sample warns."""
    if which < len(fi.STUDY_CONFIG_ERRORS):
        label, text, files = fi.STUDY_CONFIG_ERRORS[which]
    else:
        label, text, files = ("nothing to sample", fi.STUDY_NOTHING_TO_SAMPLE,
                              {"c.rate": fi.RATE_CONSTANTS})
    d = _study_dir(tmp_path_factory, text, files)
    child = abhv_auto(["sweep", "fz.toml", "--serial", "--no-figures", "--quiet", "--out", "o"],
                      d, CLI_TIMEOUT)
    kind, note = classify(child, outdirs=[d / "o"])
    if kind == "ok" and label != "nothing to sample":
        kind, note = "wrong", f"{note} (exit 0 for a configuration error: {label})"
    elif kind == "ok" and not _warns(child.err + child.out):
        kind, note = "wrong", f"{note} (samples = 2 with nothing to sample: no warning)"
    check("sweep-cli", TALLY.add("sweep-cli", kind, note))
    shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------ Fortran
@budget(2, cap=16)   # each mutant is a gfortran compile
@given(ops=mutations(max_ops=2, tokens=F_TOKENS))
def test_fuzz_fortran_file(tmp_path_factory, ops):
    d = tmp_path_factory.mktemp("f")
    f = d / "abfz.f90"
    f.write_bytes(mutate(F90.read_bytes(), ops))
    what = f"mutated ab.f90 {ops}"
    try:
        eq = load_equations(f)
    except AbhvAutoError:
        check("fortran", TALLY.add("fortran", "error", what))
        return
    except Exception as exc:  # noqa: BLE001
        check("fortran", TALLY.add("fortran", "traceback", f"{what}: build: {exc!r}"))
        return
    check("fortran", outcome(lambda o: run(AB_TEXT, eq, outdir=o, name="fz", timeout=TIMEOUT),
                             timeout=TIMEOUT, what=what, surface="fortran",
                             may_time_out=True))   # a mutant may loop (DO WHILE): ours stops it
    shutil.rmtree(d, ignore_errors=True)


@budget(12)
@given(ops=mutations())
def test_fuzz_fortran_constants(models, ops):
    text = mutate(AB_TEXT.encode(), ops)
    check("fortran", outcome(lambda o: run(text.decode("utf-8", "replace"), models["f90"],
                                           outdir=o, name="fz", timeout=TIMEOUT, NMX=40),
                             timeout=TIMEOUT, what=f"ab.f90 constants {short(text)}",
                             surface="fortran"))


# ------------------------------------------------------------ API arguments
ARG_VALUES = st.one_of(
    st.integers(-5, 2**40), st.floats(allow_nan=True), st.none(), st.booleans(),
    st.lists(st.integers(-3, 5), max_size=3), st.just(object()), st.just(b"bytes"),
    st.just(Path("/nonexistent/s.x")), st.text(alphabet="ab/.\u00e9 \x00", max_size=6),
    st.dictionaries(st.integers(0, 3), st.floats(), max_size=2))


@budget(20)
@given(arg=st.sampled_from(["restart", "outdir", "name", "timeout", "isolate", "params",
                            "writer", "progress", "IRS"]), value=ARG_VALUES)
def test_fuzz_api_arguments(models, tmp_path_factory, arg, value):
    """run()'s own arguments: a project error or a run, never a raw TypeError."""
    cwd = tmp_path_factory.mktemp("args")
    here = os.getcwd()
    os.chdir(cwd)   # an outdir= or name= of text lands here, not in the repo
    try:
        kw = {"outdir": "o", "timeout": TIMEOUT}
        kw[arg] = value
        kind = outcome(lambda o: run(AB_TEXT, models["ab"], **kw),
                       timeout=TIMEOUT, what=f"run(ab, {arg}={value!r})", surface="api-args",
                       may_time_out=arg == "timeout",   # timeout=-1 is its own RunTimeout
                       cls=f"api-args:{arg}")
    finally:
        os.chdir(here)
    check("api-args", kind, arg)
    shutil.rmtree(cwd, ignore_errors=True)


@budget(6, cap=40)
@given(key=st.one_of(st.sampled_from(["HB0", "UZ0", "LP0", "HB", "XX", "", "HB-1", "UZ99999",
                                      "0", "HB1.5", " HB1"]),
                     st.integers(-2, 10), st.none(), st.floats(allow_nan=True)))
def test_fuzz_result_index(models, key):
    """Result[key]: a point, or a project error/KeyError; index 0 of a type is refused."""
    res = models["first"]
    what = f"Result[{key!r}]"
    cls = "index"
    try:
        p = res[key]
        note = f"returned label {getattr(p, 'lab', p)}"
        kind = "ok"
        if isinstance(key, str) and key.endswith("0") and key[:-1].isalpha():
            kind = "wrong"      # index 0 of a type: there is no 0th HB
        elif isinstance(key, float) and key != int(key):
            kind, cls = "wrong", "index-float"   # label 1.5 is no label
    except (AbhvAutoError, KeyError):
        kind, note = "error", ""
    except Exception as exc:  # noqa: BLE001
        kind, note = "traceback", f"{type(exc).__name__}: {exc}"
    check("api-args", TALLY.add("api-args", kind, f"{what}: {note}", cls=f"api-args:{cls}:{kind}"),
          cls)


def test_fuzz_params_with_user_file(tmp_path):
    """params= applies to the generated model only: with a user file it is an error."""
    from abhv_auto.vehicle.model import Parameters
    kind = outcome(lambda o: run(AB_TEXT, str(AB), params=Parameters(), outdir=o, name="p"),
                   timeout=TIMEOUT, what="run(ab, 'examples/ab.c', params=Parameters())",
                   surface="api-args", cls="api-args:params",
                   check=lambda o, k: "wrong: params= was silently ignored" if k == "ok" else "")
    check("api-args", kind, "params")


__all__ = [n for n in list(globals()) if n.startswith("test_fuzz_")]

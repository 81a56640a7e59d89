"""What a new user meets first (issue 9, item 6): names in Result.column, a short
print(res), tables in one unit system, checked CLI input with help on every option,
the first-compile progress line (kept out of the run's time), the hint to pass -e,
and AUTO's "NOTE:" tag written once in d. files."""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import abhv_auto
from abhv_auto import cli
from abhv_auto.engine import build
from abhv_auto.engine.errors import ConstantsError
from abhv_auto.engine.runner import run
from abhv_auto.vehicle.model import NOMINAL_TRIM

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
DEG = 180.0 / math.pi


def cli_run(*args, env=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "abhv_auto", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600,
                          env=None if env is None else {**os.environ, **env})


@pytest.fixture(scope="module")
def bru():
    return run(EXAMPLES / "c.brusselator.1")


# ------------------------------------------------------------------ Result.column by name
def test_column_accepts_the_constants_names_and_period(bru):
    assert np.array_equal(bru.column("b"), bru.column("PAR(2)"))      # parnames {2: 'b'}
    assert np.array_equal(bru.column("x"), bru.column("U(1)"))        # unames {1: 'x'}
    assert np.array_equal(bru.column("PERIOD"), [p.par[10] for p in bru.points])
    with pytest.raises(KeyError) as e:
        bru.column("nope")
    assert "b, x, y" in str(e.value) and "PERIOD" in str(e.value)
    assert "gamma" not in str(e.value)          # the vehicle's names are not this run's


def test_user_names_win_over_the_vehicle_quantities():
    """'alpha' of a user's file is what its constants call 'alpha' (here PAR(2)), not the
    vehicle's angle of attack U(2) in deg."""
    c = abhv_auto.parse_constants(EXAMPLES / "c.brusselator.1")
    c["ICP"] = [2]
    c["UZR"] = {}
    c["parnames"] = {1: "a", 2: "alpha"}
    res = run(c, EXAMPLES / "brusselator.c")
    assert np.array_equal(res.column("alpha"), res.column("PAR(2)"))
    abhv = run(SHORT_ABHV)
    assert np.allclose(abhv.column("alpha"), abhv.column("U(2)") * DEG)


# ------------------------------------------------------------------ print(res)
def test_print_result_is_a_short_summary(bru, tmp_path):
    res = run(EXAMPLES / "c.brusselator.1", outdir=tmp_path)
    text, rep = str(res), repr(res)
    assert len(text) < 1200 and len(rep) < 400
    assert "'brusselator.1'" in text and "40 points" in text
    assert "2 EP, 1 HB, 1 UZ" in text
    assert str(tmp_path / "b.brusselator.1") in text
    assert "HB2" in rep and "40 points" in rep
    assert "Point(" not in text + rep


# ------------------------------------------------------------------ tables in one unit system
SHORT_ABHV = """e = 'abhv'
parnames = {1: 'de', 2: 'phi', 3: 'gamma_c', 4: 'gamma', 5: 'alpha_deg', 6: 'theta_deg', 7: 'phi_out'}
unames = {1: 'Ma', 2: 'alpha', 3: 'theta', 4: 'Q'}
NDIM = 4, IPS = 1, IRS = 0, ICP = ['de', 'gamma'], NMX = 5, NPR = 0
DS = -0.01, DSMAX = 0.05, JAC = 1
"""


def test_abhv_run_table_is_in_degrees_and_explains_blanks(tmp_path):
    c = tmp_path / "c.short"
    c.write_text(SHORT_ABHV)
    r = cli_run("run", c, "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    head = next(ln for ln in r.stdout.splitlines() if ln.startswith("run"))
    for title in ("de[deg]", "alpha[deg]", "theta[deg]", "Q[deg/s]", "gamma[deg]", "period[s]"):
        assert title in head
    ep = next(ln for ln in r.stdout.splitlines() if ln.startswith("short") and " EP " in ln)
    alpha_deg = NOMINAL_TRIM.u[1] * DEG
    assert f"{alpha_deg:.5f}" in ep                       # 1.64736 deg, not 2.87519E-02 rad
    assert "Blank 'st'" in r.stdout and "Blank 'period[s]'" in r.stdout
    auto = cli_run("run", c, "-o", tmp_path, "--auto-table")
    assert "2.87519E-02" in auto.stdout and "alpha[deg]" not in auto.stdout


# ------------------------------------------------------------------ CLI input and help
def test_cases_only_rejects_unknown_cases_naming_the_valid_ones():
    r = cli_run("cases", "--only", "6", "--out", "unused")
    assert r.returncode == 2
    assert "'6'" in r.stderr and "1, 2, 3, 4, 5, model" in r.stderr
    assert "Traceback" not in r.stderr
    from abhv_auto.study.cases import run_cases
    with pytest.raises(ValueError, match="valid: 1, 2, 3, 4, 5, model"):
        run_cases(Path("unused"), only=["1", "6"])


def _actions(parser: argparse.ArgumentParser, path: str = "abhv-auto"):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _actions(sub, f"{path} {name}")
        elif not isinstance(action, argparse._HelpAction):
            yield path, action


def test_every_cli_option_has_help_text():
    missing = [f"{path} {'/'.join(a.option_strings) or a.dest}"
               for path, a in _actions(cli.build_parser()) if not (a.help or "").strip()]
    assert not missing, f"options without help: {missing}"


def test_forgotten_e_with_a_non_abhv_constants_file_says_pass_e(tmp_path):
    c = tmp_path / "c.bru"
    c.write_text("NDIM = 2, IPS = 1, ICP = [2]\nNMX = 10\n")
    with pytest.raises(ConstantsError) as e:
        run(c)
    assert "-e FILE.c" in str(e.value) and "NDIM = 2" in str(e.value)
    assert e.value.key == "NDIM" and e.value.line == 1
    r = cli_run("run", c, "-o", tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "-e FILE.c" in r.stderr and len(r.stderr.strip().splitlines()) == 1


# ------------------------------------------------------------------ the first compile
def test_build_progress_is_silent_by_default_and_once_per_compile(tmp_path, monkeypatch, capfd):
    monkeypatch.setenv("ABHV_AUTO_CACHE", str(tmp_path / "cache"))
    src = tmp_path / "tiny.c"
    src.write_text((EXAMPLES / "brusselator.c").read_text())
    build.build_library(src, kernel=False)                   # no callback: nothing printed
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    lines = []
    previous = build.set_build_progress(lines.append)
    try:
        src.write_text(src.read_text() + "\n/* changed: a new compile */\n")
        build.build_library(src, kernel=False)
        build.build_library(src, kernel=False)               # cache hit: no line
    finally:
        build.set_build_progress(previous)
    assert lines == ["building tiny.c ..."]


def test_cli_prints_one_build_line_on_a_fresh_cache_only(tmp_path):
    env = {"ABHV_AUTO_CACHE": str(tmp_path / "cache")}
    args = ("run", EXAMPLES / "c.brusselator.1", "-e", EXAMPLES / "brusselator.c", "-o", tmp_path)
    first = cli_run(*args, env=env)
    assert first.returncode == 0, first.stderr
    assert first.stderr.splitlines() == ["abhv-auto: building kernel + brusselator.c ..."]
    again = cli_run(*args, env=env)
    assert again.returncode == 0 and again.stderr == ""
    assert first.stdout.split(" Total Time")[0] == again.stdout.split(" Total Time")[0]


def test_build_time_is_not_counted_into_the_run_time(monkeypatch, tmp_path, capsys):
    """A fake clock that only moves while the model is 'built' (100 s): the run's figure
    that `cases` prints stays at 0, the build is reported beside it."""
    import time as _time

    from abhv_auto.study import cases
    clock = [1000.0]
    monkeypatch.setattr(_time, "perf_counter", lambda: clock[0])
    real_build = build._build

    def slow_build(*a, **k):
        clock[0] += 100.0
        return real_build(*a, **k)

    monkeypatch.setattr(build, "_build", slow_build)
    results: dict = {}
    monkeypatch.setitem(cases.CASES, "t", [cases.CaseRun("case1a")])
    monkeypatch.setattr(cases, "constants_dir", lambda: tmp_path)
    (tmp_path / "c.case1a").write_text(SHORT_ABHV)
    cases.run_case_runs("t", tmp_path, results)
    assert results["case1a"].build_seconds == pytest.approx(100.0)
    line = capsys.readouterr().out
    assert "points in 0.00 s (+ 100.0 s building the model)" in line


# ------------------------------------------------------------------ d. files: NOTE: once
RETRY = """NDIM = 2, IPS = 1, ICP = [1], NMX = 40, RL0 = 0.0, RL1 = 0.15
DS = 0.05, DSMIN = 0.001, DSMAX = 0.05, ITNW = 2, EPSL = 1e-12, EPSU = 1e-12, EPSS = 1e-6, NPR = 0
"""


@pytest.mark.parametrize("writer", ["c", "python"])
def test_d_file_notes_carry_the_note_tag_once(tmp_path, writer):
    """Two Newton iterations cannot meet EPSL = 1e-12 from a 0.05 step on ab: the step is
    halved down to DSMIN (AUTO's "Retrying step" notes), then the run stops (MX)."""
    c = tmp_path / "c.retry"
    c.write_text(RETRY)
    res = run(c, EXAMPLES / "ab.c", outdir=tmp_path, writer=writer)
    assert [n[3] for n in res.notes if n[0] >= 1][:2] == ["Retrying step", "Retrying step"]
    lines = (tmp_path / "d.retry").read_text().splitlines()
    notes = [ln for ln in lines if "NOTE" in ln]
    assert notes and all(ln.count("NOTE:") == 1 for ln in notes)
    assert "   1     1 NOTE:Retrying step" in notes
    assert notes[-1] == "   1     1 NOTE:No convergence using minimum step size"


def test_modal_report_names_its_units_and_explains_dashes():
    from abhv_auto.vehicle.modal import modal_report
    text = modal_report(abhv_auto.modal(abhv_auto.trim(phi=0.268, gamma=0.0)))
    header = next(ln for ln in text.splitlines() if ln.startswith("Eigenvectors"))
    assert "alpha, theta [rad]" in header and "Q [rad/s]" in header
    assert "('-': no such time" in text


def test_kernel_message_texts_carry_no_note_tag():
    """The d. writers add "NOTE:"; a kernel text that has it too would print it twice."""
    tagged = [f"{f.name}:{n}" for f in sorted((REPO / "csrc").glob("*.c"))
              for n, line in enumerate(f.read_text().splitlines(), 1)
              if "abk_msg(" in line and '"NOTE:' in line]
    assert not tagged, f"abk_msg texts with a NOTE: tag: {tagged}"

"""What a user gets wrong gets one clear line (issue 20 item 7, issue 21 items 6-7):
run() arguments of the wrong type, params= with a user file, 'HB0', errors in the
user's own script, a closed stdout, junk after an s. file's records, --version."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from abhv_auto.engine.errors import (ArgumentError, ConstantsError, FormatWarning,
                                     OutputError, RestartError)
from abhv_auto.engine.io import read_b, read_s
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"


def cli(*args, cwd=None, **kw):
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    env.pop("ABHV_AUTO_DEBUG", None)
    env.pop("PYTHONUNBUFFERED", None)   # stdout into a file is block-buffered, as for a user
    streams = {} if kw else {"capture_output": True}
    return subprocess.run([sys.executable, "-m", "abhv_auto", *map(str, args)], cwd=cwd,
                          text=True, timeout=300, env=env, **streams, **kw)


@pytest.fixture
def abdir(tmp_path):
    for f in ("ab.c", "c.ab.1"):
        shutil.copy(EXAMPLES / f, tmp_path / f)
    return tmp_path


@pytest.fixture(scope="module")
def ab1():
    return run(EXAMPLES / "c.ab.1", EXAMPLES / "ab.c")


# ------------------------------------------------------------------ run() arguments

@pytest.mark.parametrize("restart, match", [
    (42, r"restart=42: expected an s\. file path, a Result or a list of solutions, not int"),
    ([1, 2, 3], r"item 0 of the list is int 1, not a solution"),
    ({"lab": 1}, r"not dict"),
])
def test_restart_of_the_wrong_type_is_one_line(abdir, restart, match):
    with pytest.raises(RestartError, match=match) as info:
        run(abdir / "c.ab.1", abdir / "ab.c", restart=restart, IRS=1)
    assert "\n" not in str(info.value)


def test_outdir_of_the_wrong_type_is_one_line(abdir):
    with pytest.raises(OutputError, match=r"outdir=123: expected a directory path") as info:
        run(abdir / "c.ab.1", abdir / "ab.c", outdir=123)
    assert "\n" not in str(info.value)
    assert not list(abdir.glob("b.*"))


@pytest.mark.parametrize("kw, error, match", [
    ({"name": "a\x00b"}, OutputError, r"name='a\\x00b': expected the run's name"),
    ({"name": "x/"}, OutputError, r"no '/' or NUL"),
    ({"name": 7}, OutputError, r"name=7"),
    ({"timeout": [1]}, ArgumentError, r"timeout=\[1\]: expected seconds"),
    ({"timeout": "x"}, ArgumentError, r"timeout='x'"),
    ({"timeout": float("nan")}, ArgumentError, r"timeout=nan"),
    ({"writer": 42}, ArgumentError, r"writer=42: expected 'c'"),
    ({"progress": 42}, ArgumentError, r"progress=42: expected a function"),
])
def test_other_run_arguments_of_the_wrong_type_are_one_line(abdir, kw, error, match):
    """The fuzz found raw TypeError/ValueError/FileNotFoundError from deep inside for these."""
    with pytest.raises(error, match=match) as info:
        run(abdir / "c.ab.1", abdir / "ab.c", outdir=abdir / "o", **kw)
    assert "\n" not in str(info.value)
    assert not (abdir / "o").exists() or not list((abdir / "o").glob("b.*"))


def test_a_missing_constants_file_is_a_project_error(tmp_path):
    from abhv_auto.engine.errors import AbhvAutoError
    with pytest.raises(AbhvAutoError, match=r"constants file .*c\.nosuch.* does not exist") as info:
        run(str(tmp_path / "c.nosuch"))
    assert isinstance(info.value, FileNotFoundError)   # what callers caught before


@pytest.mark.parametrize("key", [None, float("nan"), float("inf"), 1.5, "", "0"])
def test_a_point_is_picked_by_an_int_label_or_a_type_only(ab1, key):
    """res[1.5] returned label 1; res[None] / res[nan] / res[inf] / res['0'] raised raw
    TypeError / ValueError / OverflowError / IndexError."""
    with pytest.raises(RestartError) as info:
        ab1[key]
    assert "\n" not in str(info.value)


def test_a_label_given_as_digits_or_numpy_int_is_that_label(ab1):
    import numpy as np
    lab = ab1.labelled[1].lab
    assert ab1[str(lab)] is ab1[lab] is ab1[np.int64(lab)]


def test_restart_list_of_solutions_still_works(abdir, ab1):
    res = run(abdir / "c.ab.1", abdir / "ab.c", restart=list(ab1.solutions), IRS=2, NMX=5)
    assert res.points[0].par[0] == pytest.approx(ab1[2].par[0], abs=1e-9)


def test_params_with_a_user_file_is_refused(abdir):
    """params= sets the ABHV model's parameters (docs/guide.md); with a user file it
    changed nothing, silently."""
    with pytest.raises(ConstantsError, match=r"params= sets the built-in ABHV model's "
                                             r"parameters, but the run uses the user "
                                             r"equations file .*ab\.c"):
        run(abdir / "c.ab.1", abdir / "ab.c", params={"m": 2.0})
    # e='ab' finds ab.c beside the constants: the same
    with pytest.raises(ConstantsError, match="params="):
        run(abdir / "c.ab.1", params={"m": 2.0})
    with pytest.raises(ConstantsError, match="given as C text"):
        run(abdir / "c.ab.1", (abdir / "ab.c").read_text(), params={"m": 2.0})


def test_type_count_zero_is_refused(ab1):
    """AUTO counts from 1: 'HB0' is no point (it returned the first HB)."""
    hb = ab1["HB1"]
    assert hb.type_name == "HB" and ab1["HB"] is hb
    with pytest.raises(RestartError, match="'HB0': type counts start at 1"):
        ab1["HB0"]
    from abhv_auto.engine.results import SolutionFile
    sols = SolutionFile(ab1.solutions)
    with pytest.raises(RestartError, match="type counts start at 1"):
        sols.by_spec("HB0")
    assert sols.by_spec("HB1").lab == hb.lab


# ------------------------------------------------------------------ scripts

def test_error_in_the_users_script_names_file_and_line(abdir):
    (abdir / "bad.auto").write_text("print('before the error')\n"
                                    "def f(x):\n"
                                    "    return x / 0\n"
                                    "\n"
                                    "f(2)\n")
    r = cli("script", "bad.auto", cwd=abdir)
    assert r.returncode == 1
    assert r.stderr.strip() == ("abhv-auto: error: bad.auto line 3: ZeroDivisionError: "
                                "division by zero")
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr


def test_error_line_comes_after_the_scripts_output(abdir):
    """stdout and stderr into one file: the script's output first, then the error."""
    (abdir / "late.auto").write_text("ab = run(e='ab', c='ab.1')\n"
                                     "print('computed', len(ab.labelled), 'labels')\n"
                                     "ab('XX9')\n")
    with open(abdir / "both.txt", "w") as both:
        r = cli("script", "late.auto", cwd=abdir, stdout=both, stderr=subprocess.STDOUT)
    lines = (abdir / "both.txt").read_text().splitlines()
    assert r.returncode == 1
    assert lines[-1].startswith("abhv-auto: error:") and "XX9" in lines[-1]
    assert any(ln.startswith("computed ") for ln in lines[:-1])


# ------------------------------------------------------------------ the command line

def test_version():
    from abhv_auto import __version__
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"abhv-auto {__version__}"
    text = (REPO / "pyproject.toml").read_text()
    assert f'version = "{__version__}"' in text


def test_closed_stdout_exits_quietly_with_141(abdir):
    """`abhv-auto run ... | head -c 20`: the reader is gone before the table is written:
    no traceback, no message, status 141 (128 + SIGPIPE) as a tool killed by SIGPIPE."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    proc = subprocess.Popen([sys.executable, "-m", "abhv_auto", "run", "c.ab.1", "-e", "ab.c"],
                            cwd=abdir, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        proc.stdout.close()   # no reader at all: every write to stdout is EPIPE
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert err.decode() == ""
    assert proc.returncode == 141
    assert read_b(abdir / "b.ab.1")   # the run itself completed and wrote its files


# ------------------------------------------------------------------ s. files

def test_s_file_with_junk_after_its_records(abdir, ab1, tmp_path):
    clean = tmp_path / "s.clean"
    run(abdir / "c.ab.1", abdir / "ab.c", outdir=tmp_path / "o")
    shutil.copy(tmp_path / "o" / "s.ab.1", clean)
    good = read_s(clean)
    for n, junk in enumerate([b"hello world\n", b"1 2 3\n4 5\n", b"\xff\xfe\x00garbage\n",
                              b"garbage without newline"]):
        f = tmp_path / f"s.junk{n}"
        f.write_bytes(clean.read_bytes() + junk)
        with pytest.warns(FormatWarning, match=rf"s\.junk{n}: line"):
            sols = read_s(f)
        assert sols.labels() == good.labels() and len(good) >= 5
        assert sols[-1].par[0] == good[-1].par[0]
    # a restart from such a file: the same run as from the clean one
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        a = run(abdir / "c.ab.1", abdir / "ab.c", restart=tmp_path / "s.junk0", IRS=4, NMX=20)
    b = run(abdir / "c.ab.1", abdir / "ab.c", restart=clean, IRS=4, NMX=20)
    assert [p.par[0] for p in a.points] == [p.par[0] for p in b.points]


def test_s_file_damage_inside_the_records_is_still_refused(tmp_path, abdir):
    run(abdir / "c.ab.1", abdir / "ab.c", outdir=tmp_path)
    data = (tmp_path / "s.ab.1").read_bytes()
    lines = data.split(b"\n")
    lines[1] = lines[1][:20] + b"\xff" + lines[1][21:]
    f = tmp_path / "s.bad"
    f.write_bytes(b"\n".join(lines))
    from abhv_auto.engine.errors import FormatError
    with pytest.raises(FormatError, match="line 2: not UTF-8"):
        read_s(f)


# ------------------------------------------------------------------ typos

def test_typo_in_a_constants_key_suggests_the_key(abdir):
    text = (abdir / "c.ab.1").read_text()
    assert "DSMAX = 0.05" in text
    (abdir / "c.typo").write_text(text.replace("DSMAX = 0.05", "DSMX = 0.05"))
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "DSMAX" in ln)
    with pytest.raises(ConstantsError) as info:
        run(abdir / "c.typo", abdir / "ab.c")
    assert str(info.value) == (f"Unknown AUTO constant DSMX (did you mean DSMAX?) on line "
                               f"{line} of {abdir / 'c.typo'}")
    (abdir / "c.case").write_text(text.replace("DSMAX = 0.05", "dsmax = 0.05"))
    with pytest.raises(ConstantsError, match=r"dsmax \(did you mean DSMAX\?\)"):
        run(abdir / "c.case", abdir / "ab.c")
    with pytest.raises(ConstantsError, match=r"NTSTT \(did you mean NTST\?\)"):
        run(abdir / "c.ab.1", abdir / "ab.c", NTSTT=3)
    with pytest.raises(ConstantsError) as info:
        run(abdir / "c.ab.1", abdir / "ab.c", QQQQQQ=3)
    assert "did you mean" not in str(info.value)
    r = cli("run", "c.typo", "-e", "ab.c", cwd=abdir)
    assert r.returncode == 1 and "did you mean DSMAX?" in r.stderr


def test_typo_in_a_parameter_name_suggests_the_name():
    with pytest.raises(ConstantsError, match=r"Unknown parameter name 'bb' in ICP "
                                             r"\(did you mean b\?\)"):
        run(EXAMPLES / "c.brusselator.1", EXAMPLES / "brusselator.c", ICP=["bb"])


# ------------------------------------------------------------------ a wrong NDIM

ONE_STATE_STPNT = r"""
#include "auto_f2c.h"
/* two equations, but stpnt sets U(1) only (U(2) = 0 from the zeroed array) */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    f[0] = par[0] - u[0] * u[0];
    f[1] = -u[1];
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    par[0] = 1.0; u[0] = 1.0;
    return 0;
}
int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
"""


def _ndim_constants(abdir, ndim, name):
    text = (abdir / "c.ab.1").read_text()
    assert "NDIM = 2," in text
    path = abdir / f"c.{name}"
    path.write_text(text.replace("NDIM = 2,", f"NDIM = {ndim},"))
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "NDIM" in ln)
    return path, line


@pytest.mark.parametrize("isolate", [True, False])
def test_ndim_too_small_is_named_not_a_heap_corruption(abdir, isolate):
    """ab.c has 2 states; NDIM = 1: stpnt writes U(2) past the array (before: a
    'free(): invalid next size' abort in stpnt, or silent corruption in-process)."""
    c, line = _ndim_constants(abdir, 1, "nd1")
    with pytest.raises(ConstantsError) as info:
        run(c, abdir / "ab.c", isolate=isolate)
    assert str(info.value) == (f"NDIM = 1 does not fit ab.c: stpnt writes U(2) beyond it (the "
                               f"file has at least 2 states) on line {line} of {c}")
    assert info.value.key == "NDIM"
    # func writing past NDIM where stpnt does not
    (abdir / "one.c").write_text(ONE_STATE_STPNT)
    with pytest.raises(ConstantsError, match=r"NDIM = 1 does not fit one\.c: func writes F\(2\) "
                                             r"beyond it \(the file has at least 2 equations\)"):
        run(c, abdir / "one.c", isolate=isolate)
    # and NDIM = 2 runs
    assert run(c, abdir / "one.c", NDIM=2, JAC=0, NMX=3, isolate=isolate).points


def test_ndim_too_large_is_named_not_a_singular_jacobian(abdir):
    c, line = _ndim_constants(abdir, 3, "nd3")
    with pytest.raises(ConstantsError) as info:
        run(c, abdir / "ab.c")
    assert str(info.value) == (f"NDIM = 3 does not fit ab.c: func sets no value of F(3) (the "
                               f"file has 2 equations?) on line {line} of {c}")
    r = cli("run", c.name, "-e", "ab.c", cwd=abdir)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [f"abhv-auto: error: {info.value}".replace(
        str(c), c.name)]


def test_restart_record_of_another_ndim_names_ndim(abdir, tmp_path):
    run(abdir / "c.ab.1", abdir / "ab.c", outdir=tmp_path)
    c, _ = _ndim_constants(abdir, 3, "ndr")
    from abhv_auto.engine.errors import KernelError
    with pytest.raises(KernelError, match=r"has 2 values per point but NDIM = 3"):
        run(c, abdir / "ab.c", restart=tmp_path / "s.ab.1", IRS=2)


def test_closed_stdout_in_a_script_exits_quietly_with_141(tmp_path):
    """A script printing into a closed pipe: the same quiet 141, not a script error."""
    (tmp_path / "chatty.auto").write_text("for i in range(100000):\n    print('line', i)\n")
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    proc = subprocess.Popen([sys.executable, "-m", "abhv_auto", "script", "chatty.auto"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env)
    try:
        proc.stdout.close()
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert err.decode() == "" and proc.returncode == 141


def test_ndim_probe_knows_npar_beyond_36(abdir):
    """With NPAR = 40 the kernel's dfdp has 40 columns: a func filling column 40 fits."""
    src = (abdir / "ab.c").read_text()
    assert "dfdp[5] = -u2;" in src
    (abdir / "ab40.c").write_text(src.replace("dfdp[5] = -u2;",
                                              "dfdp[5] = -u2;\n    dfdp[2 * 39 + 1] = 0.0;"))
    res = run(abdir / "c.ab.1", abdir / "ab40.c", NPAR=40, JAC=1, NMX=5)
    assert len(res.points) == 5

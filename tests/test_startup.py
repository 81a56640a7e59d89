"""The lean run path (issue 15): `abhv-auto run` never imports numpy, and the points it
keeps as kernel records (engine/packed.py) are the same points as arrays.

Truths: the s. file the kernel wrote for the same run (its own formatting of the same
numbers), and the numpy start path (a restart from a Result) for the list path (a
restart from an s. file): both must give byte-identical b. files."""
from __future__ import annotations

import copy
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import abhv_auto
from abhv_auto.engine import io as aio
from abhv_auto.engine.packed import PackedPoint
from abhv_auto.engine.results import Point

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
GOLDEN_AB = REPO / "tests" / "data" / "auto07p" / "ab"


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.parametrize("restart", [False, True])
def test_cli_run_does_not_import_numpy(tmp_path, restart):
    # the same run the CLI does, in a fresh interpreter; numpy must stay a lazy module
    for f in ("ab.c",):
        (tmp_path / f).write_bytes((EXAMPLES / f).read_bytes())
    for f in ("c.ab.1", "c.ab.2"):
        (tmp_path / f).write_bytes((GOLDEN_AB / f).read_bytes())
    subprocess.run([sys.executable, "-m", "abhv_auto", "run", "c.ab.1", "-e", "ab.c", "-o", "."],
                   cwd=tmp_path, env=_env(), check=True, capture_output=True, timeout=600)
    args = ["run", "c.ab.2", "-e", "ab.c", "-s", "s.ab.1", "-o", "."] if restart else \
        ["run", "c.ab.1", "-e", "ab.c", "-o", "."]
    code = ("import sys\nfrom abhv_auto.cli import main\n"
            f"rc = main({args!r})\n"
            "from abhv_auto.engine import lazynp\n"
            "print('NUMPY', lazynp.loaded(), 'RC', rc)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(),
                       capture_output=True, text=True, timeout=600)
    assert "NUMPY False" in r.stdout, r.stdout + r.stderr
    from abhv_auto.oracle.auto07p import labelled_points
    labels = [p["type_name"] for p in labelled_points(tmp_path / ("b.ab.2" if restart else "b.ab.1"))]
    # the run's own labels (AUTO-07p's golden c.ab.1 / c.ab.2, same as its golden b. files)
    gold = [p["type_name"] for p in labelled_points(GOLDEN_AB / ("b.ab.2" if restart else "b.ab.1"))]
    assert labels == gold, (labels, gold)


def test_packed_points_match_the_s_file(tmp_path):
    res = abhv_auto.run(GOLDEN_AB / "c.ab.1", EXAMPLES / "ab.c", outdir=tmp_path)
    assert all(isinstance(p, PackedPoint) for p in res.points)
    sols = aio.read_s(tmp_path / "s.ab.1")
    lab = [p for p in res.points if p.lab > 0]
    assert [p.lab for p in lab] == [s.lab for s in sols] and len(lab) >= 5
    for p, s in zip(lab, sols):
        assert p.itp == s.itp and p.ibr == abs(s.ibr)
        np.testing.assert_allclose(p.u.ravel(), np.asarray(s.u).ravel(), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(p.par[:len(s.par)], s.par, rtol=1e-9, atol=1e-12)
        # the numpy-free view of the same numbers
        assert p.lite("par") == tuple(p.par) and p.lite("umax") == tuple(p.umax)
    hb = res["HB1"]
    assert hb.ev.dtype == complex and hb.ev.size == 2
    assert abs(hb.ev.real).max() < 1e-6          # a Hopf point: a pair on the axis
    assert hb.u.flags.writeable


def test_packed_point_behaves_as_a_point(tmp_path):
    res = abhv_auto.run(GOLDEN_AB / "c.ab.1", EXAMPLES / "ab.c")
    p = res["LP1"]
    assert isinstance(p, Point)
    for q in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p)):
        for name in Point.FIELDS:
            a, b = getattr(p, name), getattr(q, name)
            if isinstance(a, np.ndarray):
                np.testing.assert_array_equal(a, b)
            elif isinstance(a, dict):   # the test functions: NaN where not evaluated
                assert a.keys() == b.keys()
                np.testing.assert_array_equal(list(a.values()), list(b.values()))
            else:
                assert a == b or (a != a and b != b), name
    r = p.replace(lab=99)
    assert r.lab == 99 and np.array_equal(r.u, p.u) and r.type_name == "LP"
    p2 = pickle.loads(pickle.dumps(p))
    p2.par = p2.par * 2.0                         # a changed array travels too
    p3 = pickle.loads(pickle.dumps(p2))
    np.testing.assert_array_equal(p3.par, 2.0 * p.par)
    assert Point(**{n: getattr(p, n) for n in Point.FIELDS}).lab == p.lab


def test_list_restart_equals_numpy_restart(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    abhv_auto.run(GOLDEN_AB / "c.ab.1", EXAMPLES / "ab.c", outdir=a)
    # the same records: from the s. file's path (plain lists all the way) and as the
    # numpy Solution records read_s gives (arrays into the kernel)
    records = list(aio.read_s(a / "s.ab.1"))
    assert isinstance(records[0].u, np.ndarray)
    abhv_auto.run(GOLDEN_AB / "c.ab.2", EXAMPLES / "ab.c", restart=a / "s.ab.1", outdir=a)
    abhv_auto.run(GOLDEN_AB / "c.ab.2", EXAMPLES / "ab.c", restart=records, outdir=b)
    assert (a / "b.ab.2").read_bytes() == (b / "b.ab.2").read_bytes()
    assert (a / "s.ab.2").read_bytes() == (b / "s.ab.2").read_bytes()

"""Every fixed-width integer field of b./s./d. is checked against its width (issue 20).

A field that fills its width runs into the one before it ("80001 3 16000620000" at
NTST = 20000: NROWPR and NTST as one number), and no reader reads the file back.
What the constants decide is refused before the run (engine/limits.py, one line,
naming the key); what only the run decides is refused by both writers before the
record is written (io.check_fields, csrc/output.c), so a file is never unreadable.
And what we write at the widest allowed values, our own reader reads back.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine import limits
from abhv_auto.engine.errors import AbhvAutoError, ConstantsError, OutputError
from abhv_auto.engine.results import Solution, record_rows
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
AB = REPO / "examples" / "ab.c"
DATA = REPO / "tests" / "data" / "auto07p" / "ab"
AB_C = "NDIM=2, IPS=1, ICP=[1], NMX=150, NPR=50, RL1=0.15, DS=0.01, DSMAX=0.05, UZR={1: 0.1}"


@pytest.fixture(scope="module")
def hopf_start(ab, tmp_path_factory):
    out = tmp_path_factory.mktemp("ab1")
    run(DATA / "c.ab.1", ab, outdir=out, name="ab.1")
    return out / "s.ab.1"


@pytest.mark.parametrize("kw, key, field", [
    ({"NTST": 20000}, "NTST", "NTST"),      # the "80001 3 16000620000"
    ({"NTST": 100000}, "NTST", "NTST"),
    ({"IBR": 1000}, "IBR", "BR"),           # -1000 in the b. row's I4 of a periodic branch
])
def test_periodic_fields_too_wide_refused_before_the_run(ab, hopf_start, tmp_path, kw, key, field):
    with pytest.raises(ConstantsError) as info:
        run(DATA / "c.ab.2", ab, restart=hopf_start, outdir=tmp_path, name="ab.2", NMX=3, **kw)
    assert info.value.key == key and field in str(info.value) and "column" in str(info.value)
    assert not (tmp_path / "b.ab.2").exists()


def test_ndim_past_the_s_header_refused_before_the_run(ab, tmp_path):
    with pytest.raises(ConstantsError) as info:
        run(AB_C, ab, outdir=tmp_path, name="ab", NDIM=10000)
    assert info.value.key == "NDIM" and "9999" in str(info.value)


def test_the_widest_allowed_values_run(ab, hopf_start, tmp_path):
    """IBR = 999 on a periodic branch (printed -999) and 9999 on an equilibrium branch
    are within the fields: the runs go ahead and read back."""
    two = run(DATA / "c.ab.2", ab, restart=hopf_start, outdir=tmp_path, name="ab.2", NMX=5,
              IBR=999)
    assert {br.br for br in aio.read_b(two.files["b"])} == {-999}
    one = run(AB_C, ab, outdir=tmp_path, name="ab", IBR=9999)
    assert {br.br for br in aio.read_b(one.files["b"])} == {9999}
    assert [r.ibr for r in aio.read_s(one.files["s"])] == [9999] * len(one.labelled)


def test_cli_refuses_ntst_20000_in_one_line(hopf_start, tmp_path):
    c = tmp_path / "c.ab.2"
    c.write_text((DATA / "c.ab.2").read_text() + "\nNTST = 20000\nNMX = 3\n")
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    env.pop("ABHV_AUTO_DEBUG", None)
    p = subprocess.run([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(AB), "-s",
                        str(hopf_start), "-o", str(tmp_path)], capture_output=True, text=True,
                       timeout=300, env=env)
    assert p.returncode == 1 and "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("abhv-auto: building")]
    assert len(lines) == 1 and "NTST" in lines[0] and str(c) in lines[0], p.stderr
    assert not (tmp_path / "s.ab.2").exists()


@pytest.mark.parametrize("writer", ["c", "python"])
@pytest.mark.parametrize("isolate", [True, False], ids=["isolated", "in-process"])
def test_writers_refuse_a_field_that_only_the_run_decides(ab, tmp_path, monkeypatch, isolate,
                                                          writer):
    """With the check before the run switched off, a branch number 10000 reaches the
    writers: both refuse the row (a project error, not exit 0), nothing unreadable is
    written, and the previous files stay."""
    run(AB_C, ab, outdir=tmp_path, name="ab", writer=writer)
    before = {k: (tmp_path / f"{k}.ab").read_bytes() for k in "bsd"}
    monkeypatch.setattr(limits, "_check_file_fields", lambda *a, **k: None)
    with pytest.raises(AbhvAutoError) as info:
        run(AB_C, ab, outdir=tmp_path, name="ab", IBR=10000, isolate=isolate, writer=writer)
    assert "BR = 10000" in str(info.value) and "4-column" in str(info.value)
    assert {k: (tmp_path / f"{k}.ab").read_bytes() for k in "bsd"} == before


def _solution(**head):
    ndim, ntpl, npar = head["nar"] - 1, head["ntpl"], head["npar"]
    base = dict(ibr=1, ntot=1, itp=9, lab=1, nfpr=1, isw=1, ntst=0, ncol=0, npari=0,
                ndimu=ndim, ips=1, ipriv=0)
    base.update(head)
    rng = np.random.default_rng(7)
    return Solution(t=np.linspace(0, 1, ntpl), u=rng.standard_normal((ntpl, ndim)),
                    par=rng.standard_normal(npar), icp=None, rldot=None, udot=None,
                    nrowpr=record_rows(ndim, ntpl, npar, base["nfpr"], False), **base)


def test_s_records_at_the_widest_fields_read_back(tmp_path):
    sol = _solution(ibr=999999, ntot=9999, itp=-99, lab=99999, nar=10000, ntpl=3, npar=9999,
                    ntst=9999, ncol=7, npari=9999, ndimu=9999, ips=99)
    path = tmp_path / "s.wide"
    aio.write_solutions(path, [sol])
    back = aio.read_s(path)[0]
    for name in ("ibr", "ntot", "itp", "lab", "ntpl", "nar", "ntst", "ncol", "npar", "npari",
                 "ndimu", "ips"):
        assert getattr(back, name) == getattr(sol, name), name
    # ES19.10E3: 11 significant digits
    assert np.allclose(back.u, sol.u, rtol=1e-10, atol=0) and np.allclose(back.par, sol.par, rtol=1e-10, atol=0)


@pytest.mark.parametrize("field, value", [("ntst", 10000), ("ndimu", 10000), ("ntpl", 10_000_000),
                                          ("npari", 10000), ("lab", 100000)])
def test_s_record_with_a_field_too_wide_is_refused(tmp_path, field, value):
    kw = dict(nar=3, ntpl=1, npar=2)
    kw[field] = value
    if field == "ntpl":
        kw["nar"] = 2
    sol = _solution(**kw) if field != "ntpl" else None
    if sol is None:   # 10**7 mesh points are not built: the header alone is the point
        sol = _solution(nar=2, ntpl=1, npar=2)
        sol.ntpl = value
    with pytest.raises(OutputError) as info:
        aio.format_solution(sol)
    assert field.upper().replace("NDIMU", "NDIM") in str(info.value)

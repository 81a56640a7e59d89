"""AUTO-style scripting (abhv_auto.clui, `abhv-auto script`): the same script runs
unchanged on the stock AUTO-07p's own Python driver and gives the same labels."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import abhv_auto.vehicle  # noqa: F401
from abhv_auto import clui
from abhv_auto.engine.io import read_b, read_s
from abhv_auto.engine.runner import Result
from abhv_auto.oracle import auto07p

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SRC = Path(__file__).resolve().parents[1] / "src"
LOCATED = {"LP", "HB", "UZ", "BP"}


@pytest.fixture
def abdir(tmp_path, monkeypatch):
    """A fresh directory with ab.c, c.ab.1, c.ab.2 and ab.auto; the clui runner reset."""
    for f in ("ab.c", "c.ab.1", "c.ab.2", "ab.auto"):
        shutil.copy(EXAMPLES / f, tmp_path / f)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(clui, "_RUNNER", clui._Runner())
    return tmp_path


def labels(b_path: Path):
    """(BR, TY, LAB) of every labelled row, and the first column's value there."""
    rows = []
    for branch in read_b(b_path):
        for i, name, lab in branch.labels():
            rows.append(((branch.br, name, lab), float(branch.data[i][0])))
    return rows


def test_run_label_access_and_keyword_overrides(abdir, capsys):
    ab = clui.run(e="ab", c="ab.1")
    assert isinstance(ab, Result)
    assert Path("fort.7").is_file() and Path("fort.8").is_file()      # no sv: fort.*
    hb = ab("HB1")
    assert hb["TY"] == "HB" and hb["LAB"] == ab(7)["LAB"] == 7
    assert hb["PAR(1)"] == pytest.approx(0.13090004482, abs=1e-9)      # exact Hopf point
    assert [s["LAB"] for s in ab(["LP1", "LP2"])] == [3, 5]
    assert len(ab("UZ")) == 3
    po = clui.run(hb, IPS=2, ICP=[1, "PERIOD"], NMX=12, ISP=2, sv="po")
    assert Path("b.po").is_file() and Path("s.po").is_file()
    assert po.constants["IPS"] == 2 and po.constants["NMX"] == 12
    assert po.constants["IRS"] == 7 and po.constants["e"] == "ab"
    assert po.points[0].ibr == 7 and po.labelled[0].lab == 9           # labels continue
    assert "HB" in capsys.readouterr().out                            # screen table printed


def test_c_replaces_constants_but_keeps_e_and_ds_minus(abdir):
    ab = clui.run(e="ab", c="ab.1")
    sol = ab("UZ1").load(c="ab.2", IPS=1, ICP=[1], DS="-")
    assert sol.c["NMX"] == 40 and sol.c["UZR"] == {"PERIOD": 5.0}      # from c.ab.2
    assert sol.c["e"] == "ab" and sol.c["DS"] == -0.01 and sol.c["IRS"] == 2
    assert "RL1" in sol.c and sol.c["RL1"] == 0.2
    with pytest.raises(clui.ScriptError, match="Unknown option: NOPE"):
        ab("UZ1").load(NOPE=1)


def test_add_relabel_save_and_reload(abdir):
    ab = clui.run(e="ab", c="ab.1")
    both = ab + clui.run(ab("HB1"), c="ab.2")
    assert [s["LAB"] for s in both()] == [1, 2, 3, 4, 5, 6, 7, 8, 9]
    assert len(both.bif) == 2 and both.points[len(ab.points)].new_branch
    shifted = clui.relabel(clui.run(ab("UZ2"), ICP=[1], NMX=5))
    assert [s["LAB"] for s in shifted()] == [1]
    clui.save(both, "all")
    assert read_s("s.all").labels() == list(range(1, 10))
    back = clui.loadbd("all")
    assert [s["TY"] for s in back()] == [s["TY"] for s in both()]
    clui.save(both("HB1"), "hb")
    assert Path("s.hb").is_file() and not Path("b.hb").exists()
    again = clui.run(clui.sl("hb")("HB1"), e="ab", c="ab.2", NMX=3, sv="again")
    assert again.labelled[-1].lab == 8 and again.points[0].ibr == 7


def test_merge_joins_a_branch_run_both_ways(abdir):
    fwd = clui.run(e="ab", c="ab.1", U={1: 0.4531}, PAR={1: 0.1}, NMX=8, RL1=1, UZR={})
    bwd = clui.run(e="ab", c="ab.1", U={1: 0.4531}, PAR={1: 0.1}, NMX=6, DS=-0.01,
                   RL1=1, UZR={})
    both = clui.merge(bwd + fwd)
    assert len(both.bif) == 1 and len(both.bif[0]) == 6 + 8 - 1
    p = both.bif[0].data[:, 0]
    assert np.all(np.diff(p) > 0) or np.all(np.diff(p) < 0)       # one monotone curve here
    assert list(np.abs(both.bif[0].pt)) == list(range(1, 14))


def test_file_relabel_and_clean(abdir):
    clui.run(e="ab", c="ab.1", sv="x")
    clui.run(clui.sl("x")("HB1"), e="ab", c="ab.2", ap="x", sv="y")
    assert [lab for (_, _, lab), _ in labels(Path("b.x"))][-1] == 9
    clui.rl("x")
    assert Path("b.x~").is_file()
    assert read_s("s.x").labels() == list(range(1, 10))
    Path("junk.o").write_text("")
    clui.cl()
    assert not Path("b.x~").exists() and not Path("fort.7").exists() and not Path("junk.o").exists()
    assert Path("b.x").exists()


def test_a_result_of_abhv_auto_run_restarts_too(abdir):
    from abhv_auto.engine.runner import run as engine_run
    res = engine_run("c.ab.1", "ab.c", outdir="eng")
    po = clui.run(res, IRS="HB1", e="ab", c="ab.2", NMX=5)
    assert po.points[0].ibr == 7 and po.constants["IRS"] == 7 and po.constants["IPS"] == 2


def test_script_syntax_error_names_file_and_line(abdir):
    Path("bad.auto").write_text("ab = run(e='ab', c='ab.1')\nprint 'x'\n")
    with pytest.raises(clui.ScriptError, match=r"bad\.auto line 2: syntax error"):
        clui.run_script("bad.auto")


def _run_ours(workdir: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(SRC), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "abhv_auto", "script", "ab.auto"], cwd=workdir,
                          env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.skipif(not auto07p.script_available(), reason=str(auto07p.unavailable_reason()))
def test_ab_script_runs_unchanged_and_gives_stock_autos_labels(tmp_path):
    dirs = {}
    for engine in ("ours", "auto"):
        d = dirs[engine] = tmp_path / engine
        d.mkdir()
        for f in ("ab.c", "c.ab.1", "c.ab.2", "ab.auto"):
            shutil.copy(EXAMPLES / f, d / f)
    proc = _run_ours(dirs["ours"])
    assert proc.returncode == 0, proc.stderr
    auto07p.run_script("ab.auto", dirs["auto"])
    for name in ("ab", "back", "uz"):
        ours, theirs = labels(dirs["ours"] / f"b.{name}"), labels(dirs["auto"] / f"b.{name}")
        assert [k for k, _ in ours] == [k for k, _ in theirs], name
        for (key, a), (_, b) in zip(ours, theirs):
            if key[1] in LOCATED:
                assert a == pytest.approx(b, rel=1e-4), (name, key)
        assert read_s(dirs["ours"] / f"s.{name}").labels() == \
            read_s(dirs["auto"] / f"s.{name}").labels()
    # both cleaned up the same way (cl(): no fort.*, no backups)
    assert sorted(p.name for p in dirs["ours"].iterdir()) == \
        sorted(p.name for p in dirs["auto"].iterdir())

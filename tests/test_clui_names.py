"""loadbd()/sl() of the AUTO-style scripts know the parnames/unames AUTO writes into the
b. file's header (issue 21 item 6), checked against the stock AUTO-07p's own loadbd."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from abhv_auto import clui
from abhv_auto.engine.runner import run

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# what a script asks of a loaded diagram (x) and of its solutions
EXPRESSIONS = ["x('UZ1')['b']", "x('HB1')['b']", "x('UZ1')['x']", "x('UZ1')['y']",
               "x['b'][:5]", "x['x'][:5]", "x[0]['b'][:5]", "x('UZ1')['t']"]


@pytest.fixture
def brudir(tmp_path, monkeypatch):
    """b./s./d.brusselator.1 without the c. file: the names are only in the b. header."""
    run(EXAMPLES / "c.brusselator.1", EXAMPLES / "brusselator.c", outdir=tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(clui, "_RUNNER", clui._Runner())
    assert not list(tmp_path.glob("c.*"))
    return tmp_path


def _ours(expr):
    x = clui.loadbd("brusselator.1")   # noqa: F841 (used by eval)
    return eval(expr)


def test_loadbd_knows_the_names_of_the_b_header(brudir):
    """Closed form: equilibria x = a = 1, y = b / a; the Hopf point at b = 1 + a^2 = 2;
    UZ at b = 2.5 (c.brusselator.1)."""
    assert _ours("x('UZ1')['b']") == pytest.approx(2.5, abs=1e-9)
    assert _ours("x('HB1')['b']") == pytest.approx(2.0, abs=1e-7)
    assert _ours("x('UZ1')['x']") == pytest.approx([1.0], abs=1e-9)
    assert _ours("x('UZ1')['y']") == pytest.approx([2.5], abs=1e-9)
    b = _ours("x['b']")
    assert np.allclose(_ours("x['y']"), b, atol=1e-9)   # y = b on the branch
    sols = clui.sl("brusselator.1")
    assert sols("UZ1")["b"] == pytest.approx(2.5, abs=1e-9)
    assert sols("UZ1")["x"] == pytest.approx([1.0], abs=1e-9)
    # a restart from such a solution keeps the names (ICP by name)
    shutil.copy(EXAMPLES / "brusselator.c", brudir / "brusselator.c")
    again = clui.run(clui.loadbd("brusselator.1")("UZ1"), e="brusselator", ICP=["b"], NMX=3,
                     UZR={}, DS=0.01)
    assert again.constants.get("parnames") == {1: "a", 2: "b"}


@pytest.mark.auto07p
def test_loadbd_agrees_with_the_stock_auto(brudir, auto_parsers):
    from auto.AUTOCommands import loadbd as stock_loadbd   # the stock AUTO-07p's driver
    stock = stock_loadbd("brusselator.1")
    for expr in EXPRESSIONS:
        theirs = eval(expr, {"x": stock})
        ours = _ours(expr)
        assert np.allclose(np.asarray(ours, float), np.asarray(theirs, float), rtol=0,
                           atol=1e-12), expr


def test_sl_reads_on_when_the_b_file_is_damaged(brudir):
    (brudir / "b.brusselator.1").write_text("not a b. file\n")
    sols = clui.sl("brusselator.1")
    assert [s["LAB"] for s in sols] == [s.lab for s in
                                         __import__("abhv_auto").read_s("s.brusselator.1")]
    assert sols("UZ1")["PAR(2)"] == pytest.approx(2.5, abs=1e-9)

"""Models written in Python (engine/symbolic.py): a sympy Brusselator, and the same model
as a traced Python function, against the hand-written C model examples/brusselator.c.

Truths: the hand-written C file's b. files (labels, types, point numbers, values to
1e-10) for both runs of the guide's worked example (equilibria, then the periodic orbits
from HB1), and the Brusselator's Jacobian in closed form.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import abhv_auto
from abhv_auto.engine import io as aio
from abhv_auto.engine.build import BUILD_STATS
from abhv_auto.engine.symbolic import Model, xp

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
C1, C2 = EXAMPLES / "c.brusselator.1", EXAMPLES / "c.brusselator.2"

x, y, a, b = sp.symbols("x y a b")


def sympy_brusselator(**kw) -> Model:
    return Model([x, y], [a, b], [a - (b + 1) * x + x**2 * y, b * x - x**2 * y],
                 start={a: 1.0, b: 0.5, x: 1.0, y: 0.5}, name="brusselator", **kw)


def brusselator(u, p, xp):
    """The Brusselator written with numpy-like operations (runs with xp=numpy too)."""
    x, y = u[0], u[1]
    a, b = p.a, p.b
    return xp.asarray([a - (b + 1) * x + xp.power(x, 2) * y, b * x - x * x * y])


def traced_brusselator() -> Model:
    return Model.from_function(brusselator, ["x", "y"], ["a", "b"],
                               start={"a": 1.0, "b": 0.5, "x": 1.0, "y": 0.5})


def _runs(equations, out: Path):
    r1 = abhv_auto.run(str(C1), equations=equations, outdir=out)
    r2 = abhv_auto.run(str(C2), equations=equations, restart=r1, outdir=out)
    return r1, r2


@pytest.fixture(scope="module")
def hand_written(tmp_path_factory):
    out = tmp_path_factory.mktemp("c")
    _runs(EXAMPLES / "brusselator.c", out)
    return out


def _same_b_file(ours: Path, theirs: Path, tol: float = 1e-10) -> None:
    mine, ref = aio.read_b(ours), aio.read_b(theirs)
    assert len(mine) == len(ref) > 0
    for m, r in zip(mine, ref):
        assert m.br == r.br and m.columns == r.columns
        assert np.array_equal(m.pt, r.pt)              # point numbers and stability signs
        assert np.array_equal(m.ty, r.ty) and np.array_equal(m.lab, r.lab)
        scale = np.maximum(1.0, np.abs(r.data))
        assert np.max(np.abs(m.data - r.data) / scale) < tol


@pytest.mark.parametrize("make", [sympy_brusselator, traced_brusselator],
                         ids=["sympy", "traced"])
def test_python_brusselator_gives_the_hand_written_b_files(make, hand_written, tmp_path):
    model = make()
    r1, r2 = _runs(model, tmp_path)
    assert [p.type_name for p in r1.labelled] == ["EP", "HB", "UZ", "EP"]
    assert r1["HB1"].par[1] == pytest.approx(2.0, abs=1e-8)
    for name in ("brusselator.1", "brusselator.2"):
        _same_b_file(tmp_path / f"b.{name}", hand_written / f"b.{name}")
    assert len(r2.labelled) > 3 and r2.labelled[-1].type_name == "EP"
    # the run used the generated file, not e='brusselator' from the constants
    assert r1.equations.source_path == model.source_path()
    assert model.source_path().parent.name == "src"


def test_python_lorenz_gives_the_hand_written_b_files(tmp_path):
    """A second model: examples/lor.c (Lorenz, 3 states, PAR(1..3)) with both runs, the
    equilibria in r and the orbits from the Hopf point up to period 40, at JAC = 1."""
    xs, ys, zs, r, s, bb = sp.symbols("x y z r sigma b")
    c_plus = math.sqrt(8.0 / 3.0 * (2.0 - 1.0))          # stpnt's C+ at r = 2, as lor.c
    lorenz = Model([xs, ys, zs], [r, s, bb],
                   [s * (ys - xs), r * xs - ys - xs * zs, xs * ys - bb * zs],
                   start={r: 2.0, s: 10.0, bb: 8.0 / 3.0, xs: c_plus, ys: c_plus, zs: 1.0},
                   name="lorenz")
    for tag, equations in (("c", EXAMPLES / "lor.c"), ("py", lorenz)):
        out = tmp_path / tag
        r1 = abhv_auto.run(str(EXAMPLES / "c.lor.1"), equations=equations, outdir=out, JAC=1)
        r2 = abhv_auto.run(str(EXAMPLES / "c.lor.2"), equations=equations, restart=r1,
                           outdir=out, JAC=1)
    assert [p.type_name for p in r1.labelled] == ["EP", "UZ", "HB", "EP"]
    assert r2.labelled[-1].type_name == "UZ" and r2.labelled[-1].period == pytest.approx(40)
    for name in ("lor.1", "lor.2"):
        _same_b_file(tmp_path / "py" / f"b.{name}", tmp_path / "c" / f"b.{name}")


def test_exact_jacobians_match_the_closed_form():
    eq = sympy_brusselator().load()
    rng = np.random.default_rng(7)
    for _ in range(20):
        (xv, yv), (av, bv) = rng.uniform(-2, 3, 2), rng.uniform(0.1, 3, 2)
        f, dfdu, dfdp = eq.func([xv, yv], [av, bv], ijac=2)
        assert f == pytest.approx([av - (bv + 1) * xv + xv * xv * yv, bv * xv - xv * xv * yv],
                                  rel=1e-15, abs=1e-15)
        assert dfdu == pytest.approx(np.array([[-(bv + 1) + 2 * xv * yv, xv * xv],
                                               [bv - 2 * xv * yv, -xv * xv]]), abs=1e-14)
        assert dfdp[:, :2] == pytest.approx(np.array([[1.0, -xv], [0.0, xv]]), abs=1e-15)
        assert not dfdp[:, 2:].any()                       # no columns beyond PAR(2)
        # the traced function, run numerically with numpy itself, agrees
        num = brusselator(np.array([xv, yv]), _NumPar(av, bv), np)
        assert f == pytest.approx(num, rel=1e-15, abs=1e-15)


class _NumPar:
    def __init__(self, a, b):
        self.a, self.b = a, b


def test_generated_file_is_cached_by_content():
    m1, m2 = sympy_brusselator(), sympy_brusselator()
    p1 = m1.source_path()
    m1.load()
    before = dict(BUILD_STATS)
    assert m2.source_path() == p1                       # same content: same file
    m2.load()
    assert BUILD_STATS["generated"] == before["generated"]
    assert BUILD_STATS["compiles"] == before["compiles"]
    # a changed start or expression is a new file
    other = Model([x, y], [a, b], [a - (b + 1) * x + x**2 * y, b * x - x**2 * y],
                  start={a: 2.0, b: 0.5, x: 2.0, y: 0.25}, name="brusselator")
    assert other.source_path() != p1
    assert "par[0] = 2.0;" in other.source_path().read_text()
    # the generated C has the shared subexpression x*x*y once in F
    src = m1.c_source()
    f_body = src[src.index("static void model_f2"):src.index("static void model_dfdu2")]
    assert f_body.count("(x*x)*y") == 1


def test_outputs_are_pvls_parameters():
    xy = sp.Symbol("xy")      # a parameter declared only to name an output column
    model = Model([x, y], [a, b, xy], [a - (b + 1) * x + x**2 * y, b * x - x**2 * y],
                  start={a: 1.0, b: 0.5, x: 1.0, y: 0.5}, outputs={xy: x * y, 4: b / a})
    assert model.parnames == {1: "a", 2: "b", 3: "xy"} and list(model.outputs) == [3, 4]
    res = abhv_auto.run(str(C1), equations=model, NMX=15)
    assert len(res.points) == 15
    for p in res.points:
        assert p.par[2] == pytest.approx(p.u[0, 0] * p.u[0, 1], rel=1e-14)
        assert p.par[3] == pytest.approx(p.par[1] / p.par[0], rel=1e-14)
    # on periodic orbits pvls sees the orbit's first mesh point (as AUTO's U)
    full = abhv_auto.run(str(C1), equations=model)
    orbits = abhv_auto.run(str(C2), equations=model, restart=full, NMX=30, UZR={})
    assert len(orbits.points) == 30
    for p in orbits.points:
        assert p.par[2] == pytest.approx(p.u[0, 0] * p.u[0, 1], rel=1e-14)


def test_names_that_are_not_c_identifiers_still_compute():
    # 'if' is a C keyword, 'f' and 'par' are the routines' arguments, 'w0' a CSE temporary
    s_if, s_f, p_par, p_w0 = sp.symbols("if f par w0")
    m = Model([s_if, s_f], {1: p_par, 3: p_w0}, [p_par - s_if * s_f, sp.exp(p_w0) * s_if],
              start={p_par: 1.0, p_w0: 0.0, s_if: 1.0, s_f: 1.0}, name="names")
    eq = m.load()
    f, dfdu, dfdp = eq.func([2.0, 3.0], [1.5, 0.0, 0.25], ijac=2)
    assert f == pytest.approx([1.5 - 6.0, math.exp(0.25) * 2.0], rel=1e-15)
    assert dfdu == pytest.approx(np.array([[-3.0, -2.0], [math.exp(0.25), 0.0]]), rel=1e-15)
    assert dfdp[:, :3] == pytest.approx(np.array([[1.0, 0.0, 0.0],
                                                   [0.0, 0.0, math.exp(0.25) * 2.0]]),
                                        rel=1e-15)


def test_abs_and_piecewise_have_real_derivatives():
    u, p = sp.symbols("u p")
    m = Model([u], [p], [p - sp.Abs(u) * u + sp.Max(u, 0)], name="absmax")
    eq = m.load()
    for uv in (-1.5, 0.7):
        f, dfdu, _ = eq.func([uv], [0.3], ijac=1)
        assert f[0] == pytest.approx(0.3 - abs(uv) * uv + max(uv, 0.0), rel=1e-15)
        assert dfdu[0, 0] == pytest.approx(-2 * abs(uv) + (1.0 if uv > 0 else 0.0), rel=1e-15)


def test_traced_function_with_xp_functions():
    def f(u, p, xp):
        return [p[0] * xp.exp(-u[0]) - xp.tanh(u[1]), xp.where(u[0] > 0, u[1], -u[1])]
    m = Model.from_function(f, ["v", "w"], ["k"])
    assert m.name == "f"
    eq = m.load()
    fv, dfdu, _ = eq.func([0.4, -0.2], [2.0], ijac=1)
    assert fv == pytest.approx([2.0 * math.exp(-0.4) - math.tanh(-0.2), -0.2], rel=1e-15)
    assert dfdu[0] == pytest.approx([-2.0 * math.exp(-0.4), -(1 - math.tanh(-0.2) ** 2)],
                                    rel=1e-14)


@pytest.mark.parametrize("make, message", [
    (lambda: Model([x, y], [a], [a - x, b * y]), "F(2) uses b, which is neither"),
    (lambda: Model([x, y], [a, b], [a - x]), "1 right-hand side(s) for 2 state(s)"),
    (lambda: Model([x], [a], [sp.besselj(0, x) - a]), "besselj has no C99 equivalent"),
    (lambda: Model([x], [x], [x]), "x named twice"),
    (lambda: Model([x], {40: a}, [a - x]), "PAR(40) is out of range 1..36"),
    (lambda: Model([x], [a], [a - x], start={"z": 1.0}), "'z' is neither a state nor"),
    (lambda: Model([x], [a], [a / 0 + x]), "is not finite"),
    (lambda: Model([x], [a], [a - x], start={x: float("nan")}), "start value of x is not finite"),
    (lambda: Model([x], [a], [a - sp.Symbol("x", positive=True)]),
     "F(1) uses a symbol x with other assumptions than the declared one"),
    (lambda: Model([x], [a], [a - x], outputs={a: x**2}),
     "output PAR(1) is a, which the right-hand side reads"),
    (lambda: Model.from_function(lambda u, p: [p[3] - u[0]], ["x"], ["a"]),
     "p[3] is PAR(4), which the model does not declare"),
    (lambda: Model.from_function(lambda u, p: [np.exp(u[0]) - p[0]], ["x"], ["a"]),
     "use xp.exp, xp.sin, ... of the third argument"),
])
def test_bad_models_get_one_line_errors(make, message):
    with pytest.raises((ValueError, IndexError, TypeError)) as info:
        make().c_source()
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_model_is_exported_and_pathlike():
    import os
    m = sympy_brusselator()
    assert abhv_auto.Model is Model
    assert os.fspath(m) == str(m.source_path())
    assert m.unames == {1: "x", 2: "y"} and m.parnames == {1: "a", 2: "b"}
    assert isinstance(xp.exp(x), sp.exp)


def test_guide_chapter_example_runs_as_printed(tmp_path):
    """docs/guide.md 'Models and results in Python': its two Python blocks, as printed."""
    import re
    import shutil
    import subprocess
    import sys
    text = (REPO / "docs" / "guide.md").read_text()
    chapter = text[text.index("## Models and results in Python"):]
    blocks = re.findall(r"^```python\n(.*?)^```", chapter, flags=re.S | re.M)[:2]
    assert "abhv_auto.Model(" in blocks[0] and "Model.from_function" in blocks[1]
    (tmp_path / "examples").mkdir()
    for f in ("c.brusselator.1", "c.brusselator.2"):
        shutil.copy(EXAMPLES / f, tmp_path / "examples" / f)
    check = ("\nr = abhv_auto.run('examples/c.brusselator.1', equations=traced)\n"
             "print('traced HB', r['HB1'].par[1], len(frame), list(ds.sizes))\n")
    (tmp_path / "chapter.py").write_text(blocks[0] + blocks[1] + check)
    r = subprocess.run([sys.executable, "chapter.py"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.split("\n")
    assert float(lines[0]) == pytest.approx(2.0, abs=1e-8)
    assert lines[1].startswith("traced HB 2.0") and "['label', 'mesh', 'state'" in lines[1]
    assert (tmp_path / "out" / "brusselator.2.nc").stat().st_size > 1000


def test_public_python_api_is_typed():
    """PEP 561: the package ships py.typed, and the new public API is annotated (what a
    type checker of the user's code reads)."""
    import inspect
    import re

    from abhv_auto.engine import display, frames
    src = REPO / "src" / "abhv_auto"
    assert (src / "py.typed").is_file()
    pyproject = (REPO / "pyproject.toml").read_text()
    assert re.search(r'^"abhv_auto" = \["py.typed"\]', pyproject, flags=re.M)
    funcs = [Model.__init__, Model.from_function, Model.c_source, Model.source_path,
             Model.load, frames.diagram_frame, frames.solutions_dataset, frames.save_netcdf,
             frames.load_netcdf, display.plot_diagram, display.plot_solutions]
    for fn in funcs:
        sig = inspect.signature(fn)
        missing = [n for n, p in sig.parameters.items()
                   if n not in ("self", "cls") and p.annotation is inspect.Parameter.empty]
        assert not missing and sig.return_annotation is not inspect.Signature.empty, \
            (fn.__qualname__, missing)
    # type checkers see the lazily loaded exports through a TYPE_CHECKING import block
    init = (src / "__init__.py").read_text()
    block = init[init.index("if TYPE_CHECKING:"):]
    for name in abhv_auto.__all__:
        if name != "__version__":
            assert re.search(rf"\b{name}\b", block), name

"""The bundled kernel end to end: known answers through the CLI, restarts,
error paths, and AUTO's own parsers reading what we write.

Independent truths: analytic bifurcation points (Lorenz Hopf at
r = sigma (sigma + b + 3) / (sigma - b - 1), pitchfork at p = 0) and the
stock AUTO-07p's published answers for the ab problem (AUTO_FORMATS.md).
"""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.errors import ConstantsError, KernelError, RestartError
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
# AUTO-07p's own runs of the examples: the c. files whose published answers the tests use
GOLDEN = REPO / "tests" / "data" / "auto07p"
MODELS = Path(__file__).resolve().parent / "models"


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "abhv_auto", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def labelled(bfile: Path, ty: str) -> list:
    """Rows of one type from a b. file we wrote: (PAR(ICP(1)), row dict)."""
    out = []
    for br in aio.read_b(bfile):
        for row, name, lab in br.labels():
            if name == ty:
                out.append(br.data[row])
    return out


# ------------------------------------------------------------------ known answers via the CLI
def _ab_hopf_truth() -> float:
    """The ab Hopf point solved directly: F(u, p1) = 0 and trace(F_u) = 0
    (a 2-D system's Hopf condition), independent of any continuation."""
    from scipy.optimize import fsolve

    def eqs(z):
        u1, u2, p1 = z
        e = math.exp(u2)
        f1 = -u1 + p1 * (1 - u1) * e
        f2 = -u2 + p1 * 14.0 * (1 - u1) * e - 2.0 * u2
        trace = (-1 - p1 * e) + (-1 + p1 * 14.0 * (1 - u1) * e - 2.0)
        return [f1, f2, trace]
    z = fsolve(eqs, [0.9, 4.2, 0.131], xtol=1e-14)
    assert max(abs(v) for v in eqs(z)) < 1e-12
    return float(z[2])


def test_ab_run1_folds_and_hopf_via_cli(tmp_path):
    r = cli("run", GOLDEN / "ab/c.ab.1", "-e", EXAMPLES / "ab.c", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    assert " LP " in r.stdout and " HB " in r.stdout      # AUTO's screen summary
    lps = sorted(row[0] for row in labelled(tmp_path / "b.ab.1", "LP"))
    hbs = [row[0] for row in labelled(tmp_path / "b.ab.1", "HB")]
    assert lps == pytest.approx(sorted([0.10573897826, 0.088931846186]), rel=1e-6)
    # AUTO-07p prints HB p1 = 0.13089964372, located only to EPSS = 1e-4 (its
    # eigenvalues there are +1.97e-5 +- 4.0078i); the true Hopf point is
    # 0.1309000448 (3.1e-6 away), and that is what we must hit.
    truth = _ab_hopf_truth()
    assert truth == pytest.approx(0.13090004482, rel=1e-9)
    assert hbs == pytest.approx([truth], rel=1e-8)
    assert abs(hbs[0] - 0.13089964372) / truth < 5e-6        # and within AUTO's EPSS of AUTO
    # the same stability pattern as AUTO's run: stable, unstable after the first fold, ...
    br = aio.read_b(tmp_path / "b.ab.1")[0]
    assert br.stable[0] and not br.stable[len(br.stable) // 2]


def test_lorenz_hopf_is_analytic(tmp_path):
    r = cli("run", GOLDEN / "lor/c.lor.1", "-e", EXAMPLES / "lor.c", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    sigma, b = 10.0, 8.0 / 3.0
    r_hopf = sigma * (sigma + b + 3.0) / (sigma - b - 1.0)       # = 470/19
    hbs = [row[0] for row in labelled(tmp_path / "b.lor.1", "HB")]
    assert len(hbs) == 1
    assert hbs[0] == pytest.approx(r_hopf, rel=1e-7)
    uz = [row[0] for row in labelled(tmp_path / "b.lor.1", "UZ")]
    assert uz == pytest.approx([24.0], rel=1e-7)


def test_pitchfork_branch_point_and_both_branches(tmp_path):
    r = cli("run", GOLDEN / "pf/c.pf", "-e", EXAMPLES / "pf.c", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    bif = aio.read_b(tmp_path / "b.pf")
    bps = labelled(tmp_path / "b.pf", "BP")
    assert len(bps) == 1 and abs(bps[0][0]) <= 1e-6
    assert len(bif) == 3                          # the trivial branch + the two switched ones
    ends = sorted(br.data[-1][2] for br in bif[1:])   # U(1) at each switched branch's end
    p_end = [br.data[-1][0] for br in bif[1:]]
    for u, p in zip(ends, p_end):
        assert u * u == pytest.approx(p, rel=1e-6)        # on u^2 = p
    assert ends[0] < 0 < ends[1]                          # one branch each way


def test_restart_from_label_and_hb_spec(tmp_path):
    res1 = run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c", outdir=tmp_path)
    hb = res1["HB1"]
    # restart at the HB label with a different direction and a short run
    res2 = run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c",
               restart=tmp_path / "s.lor.1", IRS=hb.lab, DS=-0.1, NMX=5, name="lor.r")
    assert res2.points[0].par[0] == pytest.approx(hb.par[0], rel=1e-10)
    assert res2.points[-1].par[0] < hb.par[0]
    assert res2.points[0].lab == 0                      # a restart point is not relabelled
    assert min(p.lab for p in res2.labelled) > max(p.lab for p in res1.labelled)
    res3 = run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c", restart=res1,
               IRS="HB1", NMX=3, name="lor.r3")
    assert res3.points[0].par[0] == pytest.approx(hb.par[0], rel=1e-10)


# ------------------------------------------------------------------ errors name their cause
def test_unknown_key_names_key_and_line(tmp_path):
    c = tmp_path / "c.bad"
    c.write_text("NDIM = 1, IPS = 1\nFOO = 3\n")
    with pytest.raises(ConstantsError) as e:
        run(c, EXAMPLES / "pf.c")
    assert "FOO" in str(e.value) and "2" in str(e.value)
    r = cli("run", c, "-e", EXAMPLES / "pf.c", "-o", tmp_path)
    assert r.returncode == 1 and "FOO" in r.stderr and "Traceback" not in r.stderr


def test_bad_value_names_key(tmp_path):
    c = tmp_path / "c.bad2"
    c.write_text("NDIM = 1, IPS = 1, NCOL = 9\n")
    with pytest.raises(ConstantsError, match="NCOL"):
        run(c, EXAMPLES / "pf.c")


def test_missing_restart_label_names_label(tmp_path):
    run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c", outdir=tmp_path)
    with pytest.raises(RestartError, match="77"):
        run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c",
            restart=tmp_path / "s.lor.1", IRS=77)
    r = cli("run", GOLDEN / "lor/c.lor.2", "-e", EXAMPLES / "lor.c",
            "-s", tmp_path / "s.missing", "-o", tmp_path)
    assert r.returncode == 1 and "s.missing" in r.stderr


NAN_MODEL = MODELS / "nan_beyond_half.c"       # u' = p - u, NaN beyond p = 0.5

SINGULAR_MODEL = MODELS / "singular_start.c"  # u' = u^2 + p^2 from (0, 0)

ONE_DIM = "NDIM = 1, IPS = 1, ICP = [1], NMX = 200, DS = 0.02, DSMAX = 0.05, RL1 = 2.0, NPR = 5\n"


def test_nan_from_model_is_a_kernel_error_and_files_are_kept(tmp_path):
    src = NAN_MODEL
    c = tmp_path / "c.nan"
    c.write_text(ONE_DIM)
    with pytest.raises(KernelError) as e:
        run(c, src, outdir=tmp_path)
    msg = str(e.value).lower()
    assert "non-finite" in msg or "nan" in msg
    assert e.value.result.points, "points computed before the failure are kept"
    bif = aio.read_b(tmp_path / "b.nan")          # readable up to the last good point
    p = bif[0]["PAR(1)"]
    assert len(p) >= 10 and p.max() <= 0.5 + 1e-12
    sols = aio.read_s(tmp_path / "s.nan")        # NPR=5 regular labels before the failure
    assert len(sols) >= 2
    r = cli("run", c, "-e", src, "-o", tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr


def test_singular_start_is_a_kernel_error_not_a_hang(tmp_path):
    src = SINGULAR_MODEL
    c = tmp_path / "c.sing"
    c.write_text(ONE_DIM)
    with pytest.raises(KernelError) as e:
        run(c, src, outdir=tmp_path)
    assert e.value.status < 0


# ------------------------------------------------------------------ AUTO's parsers read our files
def test_auto_parsers_read_our_own_runs(tmp_path, auto_parsers):
    parseB, parseS = auto_parsers
    res = run(GOLDEN / "pf/c.pf", EXAMPLES / "pf.c", outdir=tmp_path)
    theirs = parseB.parseBR(str(tmp_path / "b.pf"))
    sections = res.sections
    assert len(theirs) == len(sections) == 3
    for tb, sec in zip(theirs, sections):
        assert np.allclose(np.asarray(tb["PAR(1)"]), [p.par[0] for p in sec], rtol=1e-9)
        assert np.allclose(np.asarray(tb["U(1)"]), [p.u[0, 0] for p in sec], rtol=1e-9, atol=1e-300)
        assert sorted(tb.getLabels()) == sorted(p.lab for p in sec if p.lab)
        for p in sec:
            if p.lab:
                assert tb.getLabel(p.lab)["TY name"] == p.type_name
    sols = parseS.parseS(str(tmp_path / "s.pf"))
    assert [s["Label"] for s in sols] == [p.lab for p in res.labelled]
    for s, p in zip(sols, res.labelled):
        assert s["Type name"] == p.type_name
        assert np.allclose(s["PAR"][:1] if "PAR" in s else [s.PAR[0]], p.par[:1], rtol=1e-9, atol=1e-300)


def test_restart_with_par_override_moves_the_hopf_point_analytically(tmp_path):
    """PAR overrides apply to the restart solution: the Lorenz C+ equilibrium
    does not depend on sigma, so restarting at the UZ (r = 24) with sigma = 12
    is a valid start, and the Hopf point must move to sigma (sigma + b + 3) /
    (sigma - b - 1) for the new sigma."""
    run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c", outdir=tmp_path)
    res = run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c",
              restart=tmp_path / "s.lor.1", IRS="UZ1", PAR={"sigma": 12.0}, UZR={}, name="lor.s12")
    sigma, b = 12.0, 8.0 / 3.0
    assert res.points[0].par[1] == 12.0
    hb = res["HB1"]
    assert hb.par[0] == pytest.approx(sigma * (sigma + b + 3) / (sigma - b - 1), rel=1e-7)


def test_branch_switching_at_bp_with_isw_minus_one(tmp_path):
    """ISW = -1 from the BP label continues on the bifurcating branch u^2 = p,
    with AUTO's new branch number (max BR in the restart file + 1)."""
    base = run(GOLDEN / "pf/c.pf", EXAMPLES / "pf.c", MXBF=0, outdir=tmp_path,
               name="pf0")
    assert len(base.sections) == 1
    bp = base["BP1"]
    sw = run(GOLDEN / "pf/c.pf", EXAMPLES / "pf.c", restart=tmp_path / "s.pf0",
             IRS=bp.lab, ISW=-1, MXBF=0, NMX=20, name="pf.sw")
    far = [p for p in sw.points if abs(p.u[0, 0]) > 0.1]
    assert far, "the switched branch leaves u = 0"
    for p in far:
        assert p.u[0, 0] ** 2 == pytest.approx(p.par[0], rel=1e-8)
    assert all(p.ibr == 2 for p in sw.points)


def test_sp_and_stop_lists():
    c = GOLDEN / "ab/c.ab.1"
    no_lp = run(c, EXAMPLES / "ab.c", SP=["LP0"], name="ab.nolp")
    assert not no_lp.special("LP") and no_lp.special("HB")
    stop_lp2 = run(c, EXAMPLES / "ab.c", STOP=["LP2"], name="ab.stop")
    last = stop_lp2.points[-1]
    assert last.type_name == "LP" and len(stop_lp2.special("LP")) == 2
    assert not stop_lp2.special("HB")                       # stopped before the Hopf point
    uzstop = run(c, EXAMPLES / "ab.c", UZSTOP={1: 0.12}, name="ab.uzstop")
    assert uzstop.points[-1].type_name == "UZ"
    assert uzstop.points[-1].par[0] == pytest.approx(0.12, rel=1e-9)


# ------------------------------------------------------------------ the isolated child's channel
def test_points_the_kernel_writes_to_the_pipe_are_the_in_process_points(tmp_path):
    """Isolated, the kernel itself writes each point's record to the pipe
    (abk_record_pipe_cb); the parent's Points must be those of an in-process run,
    field for field, on a periodic branch with multipliers and special points."""
    ab = EXAMPLES / "ab.c"
    first = run(GOLDEN / "ab" / "c.ab.1", ab, outdir=tmp_path / "a", name="ab")
    for how in ("iso", "inproc"):
        (tmp_path / how).mkdir()
    res = {how: run(GOLDEN / "ab" / "c.ab.2", ab, restart=tmp_path / "a" / "s.ab", outdir=tmp_path / how,
                    name="ab2", isolate=(how == "iso"), quiet=True)
           for how in ("iso", "inproc")}
    a, b = res["iso"].points, res["inproc"].points
    assert len(a) == len(b) > 20
    for p, q in zip(a, b):
        assert (p.itp, p.lab, p.ntot, p.ibr, p.stable) == (q.itp, q.lab, q.ntot, q.ibr, q.stable)
        np.testing.assert_array_equal(np.asarray(p.par), np.asarray(q.par))
        np.testing.assert_array_equal(np.asarray(p.u), np.asarray(q.u))
        np.testing.assert_array_equal(np.asarray(p.ev), np.asarray(q.ev))
    assert any(p.itp % 10 == 5 for p in a)   # LPC
    assert (tmp_path / "iso" / "b.ab2").read_bytes() == (tmp_path / "inproc" / "b.ab2").read_bytes()


def test_a_second_run_replaces_its_files_and_leaves_nothing_beside_them(tmp_path):
    """The previous b./s./d. files are renamed away and deleted after the run
    (a leftover of a killed run is replaced on the way): the new files are complete, a symlinked b. file is written through
    (not replaced), and no hidden leftovers stay in the directory."""
    ab = EXAMPLES / "ab.c"
    c1 = GOLDEN / "ab" / "c.ab.1"
    out = tmp_path / "out"
    run(c1, ab, outdir=out, name="ab", quiet=True)
    target = tmp_path / "elsewhere.b"
    target.write_text("stale\n")
    (out / "b.ab").unlink()
    (out / "b.ab").symlink_to(target)
    (out / "s.ab").write_text("stale\n")
    (out / ".d.ab.old").write_text("left by a killed run\n")
    for isolate in (True, False):
        r = run(c1, ab, outdir=out, name="ab", quiet=True, isolate=isolate)
        assert (out / "b.ab").is_symlink()
        assert aio.read_b(target)[0].data.shape[0] == len(r.points)
        labels = [s.lab for s in aio.read_s(out / "s.ab")]
        assert labels == [p.lab for p in r.points if p.lab > 0]
        assert sorted(q.name for q in out.iterdir()) == ["b.ab", "d.ab", "s.ab"]

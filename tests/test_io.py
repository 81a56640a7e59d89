"""b./s./d./screen readers and writers against AUTO-07p's own output files.

Truth: the golden files AUTO wrote (tests/data/auto07p) and, where
installed, AUTO's own Python parsers (parseB/parseS) reading our output.
"""
from __future__ import annotations

import io
import math
import os
import re

import numpy as np
import pytest

from abhv_auto.engine.constants import effective, parse_constants
from abhv_auto.engine.errors import FormatError, RestartError
from abhv_auto.engine.io import (BWriter, DWriter, SWriter, format_branch, format_solution,
                          fortran_e, fortran_es, read_b, read_constants, read_d, read_s,
                          screen_summary, write_b, write_bifurcation, write_s,
                          write_solutions)
from abhv_auto.engine.results import Point, Solution

B_FILES = ["ab/b.ab.1", "ab/b.ab.1old", "ab/b.ab.2", "ab/b.ab.2n100", "ab/b.ab.3",
           "ab/b.ab.4", "ab8/b.ab8.1", "lor/b.lor.1", "lor/b.lor.2", "pf/b.pf"]
S_FILES = ["ab/s.ab.1", "ab/s.ab.1old", "ab/s.ab.2", "ab/s.ab.3", "ab/s.ab.4",
           "ab8/s.ab8.1", "lor/s.lor.1", "lor/s.lor.2", "pf/s.pf"]
D_FILES = ["ab/d.ab.1", "ab/d.ab.1old", "ab/d.ab.2", "ab/d.ab.3", "ab/d.ab.4",
           "lor/d.lor.1", "lor/d.lor.2", "pf/d.pf"]
# b. file -> (its c. file, ITP of the restart point for the ISW=2 loci)
RUN_OF = {"ab/b.ab.1": ("ab/c.ab.1", None), "ab/b.ab.1old": ("ab/c.ab.1old", None),
          "ab/b.ab.2": ("ab/c.ab.2", None), "ab/b.ab.2n100": ("ab/c.ab.2n100", None),
          "ab/b.ab.3": ("ab/c.ab.3", 2), "ab/b.ab.4": ("ab/c.ab.4", 3),
          "ab8/b.ab8.1": ("ab8/c.ab8.1", None), "lor/b.lor.1": ("lor/c.lor.1", None),
          "lor/b.lor.2": ("lor/c.lor.2", None), "pf/b.pf": ("pf/c.pf", None)}


def run_of(examples_dir, bname):
    cname, itp = RUN_OF[bname]
    c = parse_constants(examples_dir / cname)
    return c, effective(c, restart_itp=itp)


def points_from_branch(branch, c, eff):
    """Kernel-like Points carrying exactly what a b. row shows."""
    ndim = c.get("NDIM")
    icp = c.resolved("ICP")
    n2 = ndim if len(icp) + ndim <= 7 else 7 - len(icp)
    pts = []
    for i in range(len(branch)):
        row = branch.data[i]
        par = np.zeros(eff["NPAR"])
        par[icp[0] - 1] = row[0]
        for j, k in enumerate(icp[1:]):
            par[k - 1] = row[2 + n2 + j]
        umax = np.zeros(ndim)
        umax[:n2] = row[2:2 + n2]
        pt = int(branch.pt[i])
        stable = True if pt < 0 else (None if abs(eff["ISW"]) > 1 else False)
        pts.append(Point(ibr=abs(branch.br), ntot=abs(pt), stable=stable,
                         itp=int(branch.ty[i]), lab=int(branch.lab[i]), new_branch=(i == 0),
                         ips=eff["IPS"], ndim=ndim, ntst=0, ncol=0, t=np.zeros(1),
                         u=umax[None, :], par=par, icp=np.array(eff["ICP"]), rldot=None,
                         udot=None, measure=row[1], umax=umax, umin=umax))
    return pts


def point_from_solution(s):
    return Point(ibr=s.ibr, ntot=s.ntot, stable=None, itp=s.itp, lab=s.lab, new_branch=False,
                 ips=s.ips, ndim=s.ndim, ntst=s.ntst, ncol=s.ncol, t=s.t, u=s.u, par=s.par,
                 icp=np.array(s.icp), rldot=s.rldot, udot=s.udot, measure=0.0,
                 umax=s.u.max(axis=0), umin=s.u.min(axis=0))


# --------------------------------------------------------------------------
# reading and byte-exact round trips

@pytest.mark.parametrize("name", B_FILES)
def test_b_round_trip_is_byte_exact(examples_dir, name):
    text = (examples_dir / name).read_text()
    bif = read_b(examples_dir / name)
    assert "".join(format_branch(b) for b in bif) == text
    buf = io.StringIO()
    write_bifurcation(buf, bif)
    again = read_b(io.StringIO(buf.getvalue()))
    assert len(again) == len(bif)
    for a, b in zip(bif, again):
        assert a.columns == b.columns and a.br == b.br
        np.testing.assert_array_equal(a.data, b.data)
        np.testing.assert_array_equal(a.pt, b.pt)
        np.testing.assert_array_equal(a.ty, b.ty)
        np.testing.assert_array_equal(a.lab, b.lab)


@pytest.mark.parametrize("name", S_FILES)
def test_s_round_trip_is_byte_exact(examples_dir, name):
    text = (examples_dir / name).read_text()
    sols = read_s(examples_dir / name)
    assert "".join(format_solution(s) for s in sols) == text
    buf = io.StringIO()
    write_solutions(buf, sols)
    again = read_s(io.StringIO(buf.getvalue()))
    for a, b in zip(sols, again):
        for f in ("t", "u", "par", "rldot", "udot"):
            x, y = getattr(a, f), getattr(b, f)
            assert (x is None) == (y is None)
            if x is not None:
                np.testing.assert_array_equal(x, y)
        assert a.icp == b.icp and a.nrowpr == b.nrowpr


@pytest.mark.parametrize("name", D_FILES)
def test_d_files_split_into_blocks(examples_dir, name):
    text = (examples_dir / name).read_text()
    blocks = read_d(examples_dir / name)
    nsep = sum(1 for ln in text.splitlines() if ln == "=" * 47)
    assert len(blocks) == nsep + 1                      # the last block holds Total Time
    assert "Total Time" in blocks[-1]


def test_every_golden_file_reads(examples_dir):
    readers = {"b": read_b, "s": read_s, "d": read_d, "c": read_constants}
    seen = set()
    for f in sorted(examples_dir.glob("*/*")):
        kind = f.name.split(".")[0]
        if kind in readers:
            assert readers[kind](f), f
            seen.add(kind)
    assert seen == set(readers)
    assert read_constants(examples_dir / "ab/c.ab.1")["NTST"] == 15



# --------------------------------------------------------------------------
# writers from Constants + Points reproduce AUTO's files

@pytest.mark.parametrize("name", B_FILES)
def test_b_writer_reproduces_auto_file(examples_dir, name):
    c, eff = run_of(examples_dir, name)
    bif = read_b(examples_dir / name)
    sections = [points_from_branch(b, c, eff) for b in bif]
    buf = io.StringIO()
    write_b(buf, sections, c, effective=eff)
    assert buf.getvalue() == (examples_dir / name).read_text()


def test_b_writer_streams_sections_on_new_branch(examples_dir):
    c, eff = run_of(examples_dir, "pf/b.pf")
    pts = [p for b in read_b(examples_dir / "pf/b.pf") for p in points_from_branch(b, c, eff)]
    buf = io.StringIO()
    with BWriter(buf, c, eff, eff["ICP"], 1) as w:
        for p in pts:
            w.write_point(p)
            w.flush()
    assert buf.getvalue() == (examples_dir / "pf/b.pf").read_text()


def test_b_header_for_two_parameter_loci(examples_dir):
    c, eff = run_of(examples_dir, "ab/b.ab.3")
    w = BWriter(io.StringIO(), c, eff)
    golden = (examples_dir / "ab/b.ab.3").read_text().splitlines()[:17]
    assert w.header_lines() == golden
    assert "   0   Branch type:  2    TY = 'LP '" in golden


@pytest.mark.parametrize("name", S_FILES)
def test_s_writer_reproduces_auto_file(examples_dir, name):
    bname = name.replace("/s.", "/b.")
    c, eff = run_of(examples_dir, bname)
    points = [point_from_solution(s) for s in read_s(examples_dir / name)]
    buf = io.StringIO()
    write_s(buf, points, c, effective=eff)
    assert buf.getvalue() == (examples_dir / name).read_text()


def test_s_writer_iis_rule(examples_dir):
    c, eff = run_of(examples_dir, "ab/b.ab.2")
    sols = read_s(examples_dir / "ab/s.ab.2")
    p_rg, p_lp = point_from_solution(sols[0]), point_from_solution(sols[2])
    for iis, rg_dir, lp_dir in ((0, False, False), (1, False, True), (2, False, True),
                                (3, True, True)):
        e = dict(eff, IIS=iis)
        assert Solution.from_point(p_rg, c, effective=e).has_direction is rg_dir
        lp = Solution.from_point(p_lp, c, effective=e)
        assert lp.has_direction is lp_dir
        # the record written without a direction is still exact and readable
        back = read_s(io.StringIO(format_solution(lp)))[0]
        assert back.nrowpr == (166 if lp_dir else 81 + 2)
        np.testing.assert_array_equal(back.u, sols[2].u)
    buf = io.StringIO()
    sol = SWriter(buf, c, eff).write_point(p_lp)
    assert sol.lab == 8 and buf.getvalue().count("\n") == 167


@pytest.mark.parametrize("name", B_FILES)
def test_screen_summary_matches_auto_screen(examples_dir, name):
    c, eff = run_of(examples_dir, name)
    pts = [p for b in read_b(examples_dir / name) for p in points_from_branch(b, c, eff)]
    golden = (examples_dir / name.replace("/b.", "/out.")).read_text()
    lines = golden.splitlines(keepends=True)
    assert lines[-1].startswith(" Total Time")
    assert screen_summary(pts, c, effective=eff) == "".join(lines[:-1])
    with_time = screen_summary(pts, c, effective=eff, total_time=0.00255)
    assert with_time.endswith("\n Total Time    0.255E-02\n")


# --------------------------------------------------------------------------
# d. writer

def _without_newton_table(block):
    out, skipping = [], False
    for ln in block.split("\n"):
        if ln.startswith("  BR    PT  IT"):
            skipping = True
        elif skipping and not ln.strip():
            skipping = False
        elif not skipping:
            out.append(ln)
    return "\n".join(out)


def _d_point(base, fn, ev, nins, niter, ds_next, logabs=None):
    base.fn = dict({k: math.nan for k in ("LP", "BP", "HB", "PD", "TR")}, **fn)
    base.ev = np.asarray(ev, complex)
    base.ev_logabs = logabs
    base.nins, base.niter, base.ds_next = nins, niter, ds_next
    return base


def test_d_writer_blocks_match_auto(examples_dir):
    """Step blocks of d.ab.1 (AE, point 2) and d.ab.2 (periodic, point 2),
    rebuilt from their printed values; AUTO's Newton table is not ours."""
    c, eff = run_of(examples_dir, "ab/b.ab.1")
    pts = points_from_branch(read_b(examples_dir / "ab/b.ab.1")[0], c, eff)
    first = _d_point(pts[0], {"LP": math.nan, "BP": math.nan, "HB": 0.0},
                     [-1.0, -3.0], 2, 0, math.nan)
    second = _d_point(pts[1], {"LP": 1.99224e-01, "BP": 2.96643e+01, "HB": 0.0},
                      [-1.00424, -2.94242], 2, 2, 1.5e-2)
    buf = io.StringIO()
    w = DWriter(buf, c, eff)
    w.write_point(first)
    w.write_point(second)
    w.note(1, 3, "Retrying step")
    w.close(total_time=0.00368)
    ours = buf.getvalue().split("=" * 47 + "\n")
    golden = (examples_dir / "ab/d.ab.1").read_text().split("=" * 47 + "\n")
    assert ours[0] == golden[0]
    assert ours[1] == _without_newton_table(golden[2])
    assert ours[2] == "   1     3 NOTE:Retrying step\n\n Total Time    0.368E-02\n"

    c2, eff2 = run_of(examples_dir, "ab/b.ab.2")
    p1, p2 = points_from_branch(read_b(examples_dir / "ab/b.ab.2")[0], c2, eff2)[:2]
    p2 = _d_point(p2, {"LP": -3.17673e-04, "BP": 2.17997e-02}, [1.0, 9.99756e-01], 2, 2,
                  1.5e-2, logabs=np.log([1.0, 9.99756e-01]))
    buf = io.StringIO()
    with DWriter(buf, c2, eff2) as w:
        w.write_point(p1)               # the start at the Hopf point: no stability data
        w.write_point(p2)
    golden2 = (examples_dir / "ab/d.ab.2").read_text().split("=" * 47 + "\n")
    assert buf.getvalue() == golden2[0] + "=" * 47 + "\n" + \
        _without_newton_table(golden2[1]) + "=" * 47 + "\n"
    assert len(read_d(io.StringIO(buf.getvalue()))) == 2


# --------------------------------------------------------------------------
# known values, lookups

def test_ab_run1_known_values(examples_dir):
    bif = read_b(examples_dir / "ab/b.ab.1")
    br = bif[0]
    assert br.stability() == [-33, 90, -92]
    assert [(n, lab) for _, n, lab in br.labels()] == \
        [("EP", 1), ("LP", 2), ("LP", 3), ("HB", 4), ("EP", 5)]
    lp = [br["PAR(1)"][i] for i, n, _ in br.labels() if n == "LP"]
    assert lp == [0.10573897826, 0.088931846186]
    (hb_branch, hb_row), = bif.by_type("HB")
    assert hb_branch["PAR(1)"][hb_row] == 0.13089964372 and hb_row == 89
    assert br.stable[:33].all() and not br.stable[33:90].any()
    assert bif.by_label(4) == (br, 89)
    np.testing.assert_array_equal(br[1], br["PAR(1)"])
    assert br["PT"][32] == -33 and br["TY"][32] == 2 and br["LAB"][32] == 2


def test_s_ab2_label_8(examples_dir):
    sols = read_s(examples_dir / "ab/s.ab.2")
    lp = sols.by_label(8)
    assert lp.type_name == "LP" and lp.period == 25.388212818
    assert lp.ntpl == 81 and lp.nrowpr == 166 and lp.icp == [1, 11]
    assert lp.t[0] == 0.0 and lp.t[-1] == 1.0
    np.testing.assert_array_equal(lp.u[0], lp.u[-1])
    assert sols.by_spec("LP1") is lp and sols.by_spec(-3) is lp and sols.by_spec("8") is lp
    assert sols.by_spec("MX") is sols[3]


def test_restart_lookup_errors(examples_dir):
    sols = read_s(examples_dir / "ab/s.ab.1")
    assert sols.by_spec("LP2").lab == 3 and sols.by_spec(-2).lab == 2
    with pytest.raises(RestartError, match=r"Restart label 77 not found in .*s\.ab\.1"):
        sols.by_label(77)
    with pytest.raises(RestartError, match="Restart label HB2 not found"):
        sols.by_spec("HB2")
    with pytest.raises(RestartError):
        sols.by_spec(-6)


def test_name_lookups(examples_dir):
    c2 = parse_constants(examples_dir / "lor/c.lor.2")
    b1 = read_b(examples_dir / "lor/b.lor.1")[0]
    assert b1.parnames == {1: "r", 2: "sigma", 3: "b"}
    np.testing.assert_array_equal(b1["r"], b1["PAR(1)"])
    np.testing.assert_array_equal(b1["x"], b1["U(1)"])
    b2 = read_b(examples_dir / "lor/b.lor.2")[0]
    assert b2.icp == [1, 11]
    np.testing.assert_array_equal(b2["MAX x"], b2["U(1)"])
    np.testing.assert_array_equal(b2["PERIOD"], b2["PAR(11)"])
    assert b2["PERIOD"][-1] == 39.999954995
    b_ab2 = read_b(examples_dir / "ab/b.ab.2")[0]
    np.testing.assert_array_equal(b_ab2["PAR(11)"], b_ab2["PERIOD"])
    np.testing.assert_array_equal(b_ab2["U(2)"], b_ab2["MAX U(2)"])
    with pytest.raises(KeyError, match="no column"):
        b_ab2["PAR(3)"]
    s = read_s(examples_dir / "lor/s.lor.2", constants=c2).by_label(6)
    np.testing.assert_array_equal(s["x"], s["U(1)"])
    np.testing.assert_array_equal(s[3], s["z"])
    assert s["PERIOD"] == s.period == s["PAR(11)"]
    assert s["t"][-1] == 1.0


def test_pf_sections(examples_dir):
    bif = read_b(examples_dir / "pf/b.pf")
    assert [len(b) for b in bif] == [11, 16, 16]
    assert [b.br for b in bif] == [1, 2, 2]
    assert bif[0].labels()[1] == (5, "BP", 2)
    assert bif[2]["U(1)"][-1] == -bif[1]["U(1)"][-1] == -1.0098468575


# --------------------------------------------------------------------------
# number formats and malformed input

def test_fortran_number_formats():
    assert fortran_es(0.13089964372, 19, 10, 3) == "  1.3089964372E-001"
    assert fortran_es(-0.0, 19, 10, 3) == " -0.0000000000E+000"
    assert fortran_es(-0.99995 * 1.7976931348623157e308, 12, 4) == " -1.7976+308"
    assert fortran_es(1e-2, 11, 4) == " 1.0000E-02"
    assert fortran_es(-1.0, 14, 5) == "  -1.00000E+00"
    assert fortran_es(float("inf"), 14, 5) == "      Infinity"
    assert fortran_es(float("nan"), 19, 10, 3).strip() == "NaN"
    assert fortran_e(0.00368, 12, 3) == "   0.368E-02"


def test_tolerant_numbers_in_b_and_s(examples_dir):
    text = (examples_dir / "ab/b.ab.1").read_text()
    text = text.replace("  4.0428068468E-003", "  4.0428068468D-003", 1)
    text = text.replace("  1.9587110561E-002", "     1.9587110561-2", 1)
    br = read_b(io.StringIO(text))[0]
    assert br["PAR(1)"][1] == 4.0428068468e-3 and br["L2-NORM"][1] == 1.9587110561e-2
    s = (examples_dir / "ab/s.ab.1").read_text().replace("2.0507577811E-001", "2.0507577811D-001")
    assert read_s(io.StringIO(s))[0].rldot[0] == 0.20507577811


def _write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_malformed_s_files(examples_dir, tmp_path):
    lines = (examples_dir / "ab/s.ab.1").read_text().splitlines(keepends=True)
    bad = lines[:7] + [lines[7].replace("       6    1", "       7    1")] + lines[8:]
    f = _write(tmp_path, "s.nrowpr", "".join(bad))
    with pytest.raises(FormatError, match="NROWPR=7") as info:
        read_s(f)
    assert info.value.line == 8 and info.value.path == str(f) and str(f) in str(info.value)

    f = _write(tmp_path, "s.trunc", "".join(lines[:10]))
    with pytest.raises(FormatError, match="truncated record") as info:
        read_s(f)
    assert info.value.line == 8

    bad = lines[:12] + [lines[12].replace("1.4000000000E+001", "   1.40000abc+01")] + lines[13:]
    with pytest.raises(FormatError, match="non-numeric field") as info:
        read_s(_write(tmp_path, "s.nan", "".join(bad)))
    assert info.value.line == 13

    bad = lines[:1] + [lines[1].rsplit(" ", 1)[0] + "\n"] + lines[2:]   # one value short
    with pytest.raises(FormatError, match="expected 3 numbers in the solution block") as info:
        read_s(_write(tmp_path, "s.short", "".join(bad)))
    assert info.value.line == 2
    with pytest.raises(FormatError, match="16"):
        read_s(_write(tmp_path, "s.head", "     1     1     9\n"))


def test_malformed_b_files(examples_dir, tmp_path):
    lines = (examples_dir / "ab/b.ab.1").read_text().splitlines(keepends=True)
    bad = lines[:20] + [lines[20].replace("1.3879906340E-001", "1.38799063x0E-001")] + lines[21:]
    with pytest.raises(FormatError, match="non-numeric") as info:
        read_b(_write(tmp_path, "b.nan", "".join(bad)))
    assert info.value.line == 21
    bad = lines[:20] + [lines[20].rsplit(" ", 2)[0] + "\n"] + lines[21:]
    with pytest.raises(FormatError, match="row has") as info:
        read_b(_write(tmp_path, "b.cols", "".join(bad)))
    assert info.value.line == 21
    with pytest.raises(FormatError, match="BR field"):
        read_b(_write(tmp_path, "b.junk", "hello\n"))


# --------------------------------------------------------------------------
# AUTO's own parsers read our writers' output

# the `auto_parsers` fixture lives in conftest.py


@pytest.mark.parametrize("name", B_FILES)
def test_auto_parseB_reads_our_b(examples_dir, tmp_path, auto_parsers, name):
    parseB, _ = auto_parsers
    c, eff = run_of(examples_dir, name)
    ours = read_b(examples_dir / name)
    out = tmp_path / "b.ours"
    write_b(out, [points_from_branch(b, c, eff) for b in ours], c, effective=eff)
    theirs = parseB.parseBR(str(out))
    assert len(theirs) == len(ours)
    for tb, ob in zip(theirs, ours):
        assert list(tb.coordnames) == ob.columns
        assert tb.stability() == ob.stability()
        for col in ob.columns:
            np.testing.assert_array_equal(np.asarray(tb[col]), ob[col])
        assert sorted(tb.getLabels()) == sorted(int(x) for x in ob.lab[ob.lab > 0])
        for i, tyname, lab in ob.labels():
            assert tb.getLabel(lab)["TY name"] == tyname
            assert tb.getLabel(lab)["PT"] == ob.pt[i]
    if name == "ab/b.ab.1":
        assert theirs[0].stability() == [-33, 90, -92]


@pytest.mark.parametrize("name", S_FILES)
def test_auto_parseS_reads_our_s(examples_dir, tmp_path, auto_parsers, name):
    _, parseS = auto_parsers
    c, eff = run_of(examples_dir, name.replace("/s.", "/b."))
    ours = read_s(examples_dir / name)
    out = tmp_path / "s.ours"
    write_s(out, [point_from_solution(s) for s in ours], c, effective=eff)
    theirs = parseS.parseS(str(out))
    assert len(theirs) == len(ours)
    for ts, os_ in zip(theirs, ours):
        assert ts["Label"] == os_.lab and ts["Type name"] == os_.type_name
        assert ts["BR"] == os_.ibr and ts["PT"] == os_.ntot and ts["NTST"] == os_.ntst
        par = np.asarray(getattr(ts.PAR, "coordarray", ts.PAR)).ravel()
        np.testing.assert_array_equal(par, os_.par)
        np.testing.assert_array_equal(np.asarray(ts.coordarray).T, os_.u)
        np.testing.assert_array_equal(np.asarray(ts.indepvararray).ravel(), os_.t)
        assert list(ts["Active ICP"]) == os_.icp
        np.testing.assert_array_equal(np.asarray(ts["rldot"]), os_.rldot)
    if name == "ab/s.ab.2":
        assert theirs[2]["Label"] == 8 and re.match("LP", theirs[2]["Type name"])

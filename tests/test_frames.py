"""Results for pandas / xarray / NetCDF (engine/frames.py) and their Jupyter views
(engine/display.py), on the guide's Brusselator runs (examples/brusselator.c).

Truths: the b. and s. files the runs wrote, read by the stock AUTO-07p's own parser
(parseB) where it is installed and by the raw text; the Result's points; the NetCDF
round trip must give back every value bit for bit.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import abhv_auto  # noqa: E402
from abhv_auto.engine import frames  # noqa: E402
from abhv_auto.engine import io as aio  # noqa: E402

xr = pytest.importorskip("xarray")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
C1, C2 = EXAMPLES / "c.brusselator.1", EXAMPLES / "c.brusselator.2"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("bru")
    r1 = abhv_auto.run(str(C1), outdir=out)
    r2 = abhv_auto.run(str(C2), restart=r1, outdir=out)
    return out, r1, r2


def _raw_rows(path: Path):
    """(BR, PT, TY, LAB, values) of every data row of a b. file, from its text."""
    rows = []
    for line in path.read_text().splitlines():
        tok = line.split()
        if tok and tok[0] != "0":
            rows.append((int(tok[0]), int(tok[1]), int(tok[2]), int(tok[3]),
                         [float(v.replace("E", "e")) for v in tok[4:]]))
    return rows


@pytest.mark.parametrize("which", [1, 2])
def test_diagram_frame_of_a_result_matches_its_b_file(runs, which):
    out, r1, r2 = runs
    res = (r1, r2)[which - 1]
    frame = res.to_dataframe()
    bfile = out / f"b.brusselator.{which}"
    titles = aio.read_b(bfile)[0].columns
    assert list(frame.columns) == list(frames.FRAME_KEYS) + titles
    assert titles == (["b", "L2-NORM", "x", "y"] if which == 1
                      else ["b", "L2-NORM", "MAX x", "MAX y", "T"])
    raw = _raw_rows(bfile)
    assert len(frame) == len(raw) == len(res.points)
    assert frame["branch"].tolist() == [r[0] for r in raw]
    assert frame["point"].tolist() == [abs(r[1]) for r in raw]
    assert frame["TY"].tolist() == [r[2] for r in raw]
    assert frame["label"].tolist() == [r[3] for r in raw]
    assert frame["type"].tolist() == [abhv_auto.engine.constants.ty_name(r[2]) for r in raw]
    known = frame["stable"].notna().to_numpy()
    assert known.sum() >= len(frame) - 1       # only the orbit branch's first point is open
    assert frame["stable"][known].tolist() == [r[1] < 0 for r, k in zip(raw, known) if k]
    assert all(r[1] > 0 for r, k in zip(raw, known) if not k)   # the file shows it unstable
    values = frame[titles].to_numpy()
    truth = np.array([r[4] for r in raw])
    assert np.max(np.abs(values - truth) / np.maximum(1, np.abs(truth))) < 1e-10
    # by name, as the b. file titles them: the parameter b and the period T
    assert frame["b"].to_numpy() == pytest.approx(res.column("b"), abs=0, rel=0)


def test_diagram_frame_of_a_b_file_matches_auto07p_parser(runs, auto_parsers):
    out, _, r2 = runs
    parseB, _ = auto_parsers
    path = out / "b.brusselator.2"
    frame = frames.diagram_frame(path)
    theirs = parseB.parseBR(str(path))[0]
    assert list(frame.columns[len(frames.FRAME_KEYS):]) == list(theirs.coordnames)
    assert len(frame) == len(theirs)
    values = frame.iloc[:, len(frames.FRAME_KEYS):].to_numpy()
    assert np.array_equal(values, np.asarray(theirs.coordarray).T)     # the file's digits
    assert frame["branch"].unique().tolist() == [theirs["BR"]]
    labelled = frame[frame["label"] > 0]
    assert labelled["label"].tolist() == list(theirs.getLabels())
    for row in labelled.itertuples():
        point = theirs.getLabel(row.label)
        assert (row.Index, row.type) == (point["index"], point["TY name"])
    # AUTO's stability runs: signed end indices, negative = stable
    runs_ = []
    stable = frame["stable"].to_numpy(dtype=bool)
    for i in range(len(stable)):
        if i == len(stable) - 1 or stable[i + 1] != stable[i]:
            runs_.append(-(i + 1) if stable[i] else i + 1)
    assert runs_ == list(theirs.stability())


def test_solutions_dataset_holds_the_labelled_points(runs):
    _, r1, r2 = runs
    ds = r2.to_xarray()
    labelled = r2.labelled
    assert ds["label"].values.tolist() == [p.lab for p in labelled]
    assert dict(ds.sizes) == {"label": len(labelled), "mesh": 121, "state": 2,
                              "parameter": 36, "ev": 2}
    assert ds["state"].values.tolist() == ["x", "y"]
    for k, p in enumerate(labelled):
        sol = ds.isel(label=k)
        assert np.array_equal(sol["u"].values, p.u)
        assert np.array_equal(sol["t"].values, p.t)
        assert np.array_equal(sol["multipliers"].values, p.ev)
        assert sol["b"].item() == p.par[1] and sol["T"].item() == p.period
        assert sol["type"].item() == p.type_name and sol["point"].item() == p.ntot
        assert sol["stable"].item() == (1 if p.stable else 0)
    assert "eigenvalues" not in ds
    eq = r1.to_xarray()                     # equilibria: one mesh point, eigenvalues
    assert eq.sizes["mesh"] == 1 and "multipliers" not in eq
    hb = eq.sel(label=r1["HB1"].lab)
    assert np.sort_complex(hb["eigenvalues"].values) == pytest.approx([-1j, 1j], abs=1e-7)
    assert hb["u"].values.ravel() == pytest.approx([1.0, 2.0], abs=1e-9)   # x = a, y = b/a


def test_solutions_dataset_of_the_s_file_equals_the_result(runs):
    out, _, r2 = runs
    ds = frames.solutions_dataset(out / "s.brusselator.2", constants=r2.constants)
    ref = r2.to_xarray()
    assert ds["state"].values.tolist() == ["x", "y"]
    assert ds["label"].values.tolist() == ref["label"].values.tolist()
    assert np.max(np.abs(ds["u"].values - ref["u"].values)) < 1e-9   # the file's digits
    assert ds["type"].values.tolist() == ref["type"].values.tolist()
    assert "multipliers" not in ds                                    # s. files have none


def _bitwise_equal(a, b) -> None:
    xr.testing.assert_identical(a, b)
    for name in list(a.variables):
        va, vb = a[name].values, b[name].values
        assert va.dtype == vb.dtype, name
        if va.dtype.kind in "fc":
            assert va.tobytes() == vb.tobytes(), name       # NaN padding and -0.0 too
        else:
            assert va.tolist() == vb.tolist(), name


@pytest.mark.parametrize("which", ["equilibria", "orbits", "s-file"])
def test_netcdf_round_trip_is_exact(runs, tmp_path, which):
    out, r1, r2 = runs
    ds = {"equilibria": r1.to_xarray, "orbits": r2.to_xarray,
          "s-file": lambda: frames.solutions_dataset(out / "s.brusselator.2")}[which]()
    path = frames.save_netcdf(ds, tmp_path / "sol.nc")
    back = frames.load_netcdf(path)
    _bitwise_equal(ds, back)
    assert list(back.data_vars) == list(ds.data_vars)
    # a real NetCDF-4 file: complex values stored as two float variables
    with xr.open_dataset(path, engine=frames.NETCDF_ENGINE) as raw:
        if which != "s-file":
            name = "eigenvalues" if which == "equilibria" else "multipliers"
            assert f"{name}_real" in raw and name not in raw


def test_round_trip_keeps_inf_and_nan_multipliers(tmp_path):
    m = np.array([[complex(1, np.inf), complex(np.nan, -0.0)],
                  [complex(-0.0, 2), complex(np.inf, np.nan)]])
    ds = xr.Dataset({"m": (("label", "ev"), m)}, coords={"label": [1, 2]})
    _bitwise_equal(ds, frames.load_netcdf(frames.save_netcdf(ds, tmp_path / "m.nc")))


def test_html_tables_list_the_labelled_points(runs):
    out, r1, r2 = runs
    page = r1._repr_html_()
    assert page.count("<tr>") == 1 + len(r1.labelled)                 # header + labels
    for p in r1.labelled:
        assert f"<td>{p.type_name}</td>" in page
    assert "run brusselator.1: 40 points" in page
    bpage = aio.read_b(out / "b.brusselator.2")._repr_html_()
    assert bpage.count("<tr>") == 1 + len(r2.labelled)
    spage = aio.read_s(out / "s.brusselator.2", constants=r2.constants)._repr_html_()
    assert spage.count("<tr>") == 1 + len(r2.labelled) and "<th>T</th>" in spage


def test_quick_plots_draw_the_branches(runs):
    import matplotlib.pyplot as plt
    plt.close("all")    # figures earlier tests keep open (capture) are not this test's
    out, r1, r2 = runs
    ax = r1.plot()
    assert ax.get_xlabel() == "b" and ax.get_ylabel() == "L2-NORM"
    styles = {ln.get_linestyle() for ln in ax.lines if len(ln.get_xdata()) > 1}
    assert styles == {"-", "--"}                       # stable below HB, unstable above
    assert {t.get_text() for t in ax.texts} == {"EP", "HB", "UZ"}
    ax2 = aio.read_s(out / "s.brusselator.2", constants=r2.constants).plot()
    assert len(ax2.lines) == len(r2.labelled) and ax2.get_ylabel() == "x"
    with pytest.raises(KeyError, match="no column 'nope'"):
        r1.plot(y="nope")
    plt.close("all")


GOLDEN = Path(__file__).resolve().parent / "data" / "auto07p"


def test_stability_is_unknown_where_pt_carries_none(tmp_path):
    """AUTO's fold curves (ab run 3: IPS 1, ISW 2): PT's sign is no stability, in the first
    section and in a later one that repeats only the column titles."""
    lines = (GOLDEN / "ab" / "b.ab.3").read_text().splitlines()
    header = [ln for ln in lines if ln.split()[0] == "0"]
    rows = [ln for ln in lines if ln.split()[0] != "0"]
    second = [ln.replace(ln[:4], "%4d" % 9, 1) for ln in rows]      # BR 9: a new section
    path = tmp_path / "b.two"
    path.write_text("\n".join(header + rows + ["   0", header[-1]] + second) + "\n")
    frame = frames.diagram_frame(path)
    assert len(aio.read_b(path)) == 2 and len(frame) == 2 * len(rows)
    assert frame["stable"].isna().all()
    assert sorted(set(frame["branch"])) == sorted({int(rows[0][:4]), 9})
    # the pf example's three sections (IPS 1, ISW 1) all carry stability
    pf = frames.diagram_frame(GOLDEN / "pf" / "b.pf")
    raw = _raw_rows(GOLDEN / "pf" / "b.pf")
    assert pf["stable"].notna().all()
    assert pf["stable"].tolist() == [r[1] < 0 for r in raw]

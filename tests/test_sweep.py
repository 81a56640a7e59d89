"""Studies on dask.distributed: the study file, identical results on 2 workers and
serially, a killed worker, resume after an interruption, failed variants as rows.

Truths: the test model u' = PAR(2) (PAR(1) - u) has the branch u = PAR(1)
exactly; the vehicle's Case 1 fold at phi = 0.268 is delta_e = 1.7561905 deg
(the paper's Case 1 as reproduced, against the stock AUTO-07p in test_cases.py),
and a fold is where the numpy reference model's Jacobian is singular.
"""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

distributed = pytest.importorskip("distributed", reason="dask.distributed is a test dependency "
                                  "(installed by make setup)")

from abhv_auto.study.sweep import Study, StudyError, load_study, sweep  # noqa: E402
from abhv_auto.study.sweep.figures import first_point, make_figures  # noqa: E402
from abhv_auto.study.sweep.store import Store  # noqa: E402
from figcheck import assert_drawn_png  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "tests" / "models" / "rate_linear.c"
CONSTANTS = """NDIM = 1, IPS = 1, IRS = 0, ILP = 1, ISW = 1
ICP = [1]
NMX = 200, NPR = 0, RL0 = -1.0, RL1 = 0.5
DS = 0.01, DSMIN = 1e-05, DSMAX = 0.02
UZR = {1: [0.1, 0.25]}
"""


def rate_study(tmp_path, grid: str, name="rate", nominal=True) -> Path:
    (tmp_path / "c.rate").write_text(CONSTANTS)
    f = tmp_path / f"{name}.toml"
    f.write_text(f'name = "{name}"\nnominal = {str(nominal).lower()}\n[[runs]]\n'
                 f'constants = "c.rate"\nequations = "{MODEL}"\n[grid]\n{grid}\n')
    return f


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    from abhv_auto.study.sweep import local_cluster
    cluster = local_cluster(2)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


# ------------------------------------------------------------------ the study file
def test_study_file_grid_samples_and_errors(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "case1"\n[grid]\nphi = { start = 0.3, stop = 0.5, step = 0.1 }\n'
                 '[monte_carlo]\nsamples = 3\nseed = 5\n[monte_carlo.parameters]\n'
                 'CMa = { dist = "normal", rel_sd = 0.05 }\n'
                 'm = { dist = "uniform", lo = 290.0, hi = 310.0 }\n')
    s = load_study(f)
    vs = s.variants()
    assert vs[0].id == "nominal" and len(vs) == 1 + 3 * 3          # grid x samples
    assert [v.as_dict()["phi"] for v in vs[1:4]] == pytest.approx([0.3, 0.3, 0.3])
    assert sorted({round(v.as_dict()["phi"], 12) for v in vs[1:]}) == [0.3, 0.4, 0.5]
    # seeded: the same numbers again, and the distribution as asked
    rng = np.random.default_rng(5)
    cma = rng.normal(2.1335, 0.05 * 2.1335, 3)
    m = rng.uniform(290.0, 310.0, 3)
    assert [v.as_dict()["CMa"] for v in vs[1:4]] == pytest.approx(list(cma), rel=1e-15)
    assert [v.as_dict()["m"] for v in vs[1:4]] == pytest.approx(list(m), rel=1e-15)
    assert load_study(f).content_hash() == s.content_hash()
    bad = {
        'base = "case9"\n': "key 'base'",
        'base = "case1"\nfoo = 1\n': "unknown key",
        'base = "case1"\n[grid]\nCMx = [1.0]\n': "cannot vary 'CMx'",
        '[monte_carlo]\nsamples = 2\n[monte_carlo.parameters]\nCMa = { dist = "beta" }\n':
            "monte_carlo.parameters.CMa",
        'base = "case1"\n[grid\n': "line 2",
    }
    for text, needle in bad.items():
        f.write_text(text)
        with pytest.raises(StudyError) as e:
            load_study(f)
        assert str(f) in str(e.value) and needle in str(e.value), str(e.value)


# ------------------------------------------------------------------ Dask vs serial
def test_two_workers_give_the_serial_table(tmp_path, client):
    study = rate_study(tmp_path, '"PAR(2)" = [0.5, 1.0, 2.0, 3.0, 4.0]')
    par = sweep(study, client, outdir=tmp_path / "dask", progress=False)
    ser = sweep(study, "serial", outdir=tmp_path / "serial", progress=False)
    assert par.computed == ser.computed == 6
    assert set(par.variants["status"]) == {"ok"}
    pd.testing.assert_frame_equal(par.points, ser.points)
    pd.testing.assert_frame_equal(par.variants.drop(columns="seconds"),
                                  ser.variants.drop(columns="seconds"))
    # truth: u = PAR(1) on the branch; the UZ points at 0.1 and 0.25 in every variant
    assert np.allclose(par.points["U(1)"], par.points["PAR(1)"], atol=1e-10)
    uz = par.points[par.points["TY"] == "UZ"]
    assert len(uz) == 12 and np.allclose(sorted(set(uz["PAR(1)"].round(12))), [0.1, 0.25])
    # written as CSV and Parquet, the same table
    assert pd.read_parquet(par.paths["points_parquet"]).shape == par.points.shape


def test_a_diverging_variant_is_a_failed_row(tmp_path, client):
    study = rate_study(tmp_path, '"PAR(2)" = [1.0, 7.0, 2.0]', nominal=False)
    res = sweep(study, client, outdir=tmp_path / "o", progress=False)
    st = dict(zip(res.variants["variant"], res.variants["status"]))
    assert st == {"v00000": "ok", "v00001": "failed", "v00002": "ok"}
    msg = res.variants.set_index("variant").loc["v00001", "message"]
    assert "non-finite" in msg and "\n" not in msg
    assert set(res.points["variant"]) == {"v00000", "v00002"}


# ------------------------------------------------------------------ resume
def test_interrupted_study_resumes_computing_only_what_is_missing(tmp_path, monkeypatch):
    study = rate_study(tmp_path, '"PAR(2)" = [1.0, 2.0, 3.0, 4.0, 4.5]')
    out = tmp_path / "o"
    full = sweep(study, "serial", outdir=tmp_path / "full", progress=False)
    # (1) a limit: 2 variants now, the rest later
    first = sweep(study, "serial", outdir=out, limit=2, progress=False)
    assert first.computed == 2 and len(first.variants) == 2
    # (2) a Ctrl-C after one more variant: what finished stays, the exception carries it
    calls = {"n": 0}
    real_add = Store.add

    def add_then_interrupt(self, outcome):
        real_add(self, outcome)
        calls["n"] += 1
        if calls["n"] == 1:
            raise KeyboardInterrupt
    monkeypatch.setattr(Store, "add", add_then_interrupt)
    with pytest.raises(KeyboardInterrupt) as e:
        sweep(study, "serial", outdir=out, resume=True, progress=False)
    assert e.value.result.skipped == 2 and e.value.result.computed == 1
    monkeypatch.setattr(Store, "add", real_add)
    # (3) a crash mid-variant: stray point rows without a status row
    with open(out / "points.csv", "a") as fh:
        fh.write("v00004,9.0,rate,1,1,EP,1,0.0,4.5,0.0,,0.0,,,,,\n")
    rest = sweep(study, "serial", outdir=out, resume=True, progress=False)
    assert rest.skipped == 3 and rest.computed == 3     # nominal,v0,v1 + v2 kept; v3,v4 + ...
    pd.testing.assert_frame_equal(rest.points, full.points)
    assert list(rest.variants["variant"]) == list(full.variants["variant"])
    # a different study in the same folder is refused, naming the folder
    other = rate_study(tmp_path, '"PAR(2)" = [1.0]', name="other")
    with pytest.raises(StudyError, match="different study"):
        sweep(other, "serial", outdir=out, resume=True, progress=False)


# ------------------------------------------------------------------ a worker dies
def test_killing_a_worker_still_yields_the_complete_table(tmp_path, monkeypatch):
    from distributed import Client

    from abhv_auto.study.sweep import local_cluster
    # PAR(3) = 2 ms per model call: each variant runs about a second.  The model itself
    # SIGKILLs the worker running the first task once (tests/models/rate_linear.c), so
    # the kill always lands in the middle of a task, on any machine, with no killer thread
    study = rate_study(tmp_path, '"PAR(2)" = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5]\n"PAR(3)" = [2.0]',
                       nominal=False)
    killed = tmp_path / "worker-killed"
    monkeypatch.setenv("ABHV_TEST_KILL_WORKER", str(killed))
    cluster = local_cluster(2)
    client = Client(cluster)
    out = tmp_path / "o"
    try:
        res = sweep(study, client, outdir=out, progress=False)
    finally:
        client.close()
        cluster.close()
    assert killed.exists(), "no worker was killed"
    assert len(res.variants) == 6 and set(res.variants["status"]) == {"ok"}
    assert len(res.points) == 6 * 4
    assert np.allclose(res.points["U(1)"], res.points["PAR(1)"], atol=1e-10)


# ------------------------------------------------------------------ the vehicle
def test_vehicle_grid_moves_the_fold_where_the_reference_jacobian_is_singular(tmp_path, client):
    from abhv_auto.vehicle import reference
    f = tmp_path / "phi.toml"
    f.write_text('base = "case1"\n[grid]\nphi = [0.3, 0.35]\n')
    res = sweep(f, client, outdir=tmp_path / "o", progress=False)
    assert set(res.variants["status"]) == {"ok"}
    lp = first_point(res.points, "case1a", "LP", "de_deg")
    assert lp["nominal"] == pytest.approx(1.7561905, abs=1e-6)
    assert lp["v00000"] > lp["nominal"] and lp["v00001"] > lp["v00000"]  # more throttle, later fold
    for _, r in res.points[res.points["TY"] == "LP"].iterrows():
        x = np.array([r["U(1)"], r["U(2)"], r["U(3)"], r["U(4)"]])
        de = np.radians(r["de_deg"])
        assert np.max(np.abs(reference.rhs(x, de, r["phi"]))) < 1e-6
        s = np.linalg.svd(reference.jacobian(x, de, r["phi"]), compute_uv=False)
        assert s[-1] / s[0] < 1e-6, (r["variant"], s)


def test_figures_from_a_study_table(tmp_path):
    from abhv_auto.study.sweep.driver import SweepResult
    from abhv_auto.study.sweep.spec import Distribution
    rng = np.random.default_rng(0)
    study = Study(name="synthetic", base="case2",
                  distributions={"CMa": Distribution("normal", 2.1335, 0.04)}, samples=30)
    ids = ["nominal"] + [f"v{k:05d}" for k in range(30)]
    de = np.r_[1.7562, 1.7562 + 0.1 * rng.standard_normal(30)]
    phi = np.r_[0.8035, 0.8035 + 0.01 * rng.standard_normal(30)]
    rows = [dict(variant=v, run="case1a", TY="LP", LAB=5, de_deg=d, phi=0.268) for v, d in zip(ids, de)]
    rows += [dict(variant=v, run="case2a", TY="HB", LAB=10, de_deg=12.5, phi=p) for v, p in zip(ids, phi)]
    variants = pd.DataFrame(dict(variant=ids, status="ok"))
    res = SweepResult(study, pd.DataFrame(rows), variants, {}, {}, 31, 0, 1.0)
    figs = make_figures(res, tmp_path)
    assert sorted(p.name for p in figs) == ["synthetic_fold_de.png", "synthetic_hopf_phi.png"]
    for p in figs:
        assert_drawn_png(p)
    assert first_point(res.points, "case1a", "LP", "de_deg")["nominal"] == 1.7562


def test_cli_sweep_ok_and_bad_study(tmp_path):
    study = rate_study(tmp_path, '"PAR(2)" = [1.0, 2.0]')
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    r = subprocess.run([sys.executable, "-m", "abhv_auto", "sweep", str(study), "--serial",
                        "--quiet", "--out", str(tmp_path / "o")], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "3 variants (3 ok)" in r.stdout and (tmp_path / "o" / "points.parquet").exists()
    study.write_text('name = "x"\nbase = "case7"\n')
    r = subprocess.run([sys.executable, "-m", "abhv_auto", "sweep", str(study), "--serial"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "key 'base'" in r.stderr

"""Studies whose restarts are chosen by value and whose errors are errors.

Truths: the UZR values of the constants files (a UZ point is located ON its
value); the test model u' = PAR(1) - u (tests/models/*.c: the branch u =
PAR(1)); the numpy reference model (vehicle/reference.py, independent of the
library's trim solver) for the level trims of a perturbed vehicle.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine.runner import run
from abhv_auto.engine.selection import PointNotFound
from abhv_auto.study.sweep import StudyError, load_study, sweep
from abhv_auto.vehicle.model import Parameters

ROOT = Path(__file__).resolve().parents[1]
RATE = ROOT / "tests" / "models" / "rate_linear.c"
LOOPS = ROOT / "tests" / "models" / "loops_forever.c"
CONSTANTS = """NDIM = 1, IPS = 1, IRS = 0, ILP = 1, ISW = 1
ICP = [1]
NMX = 200, NPR = 0, RL0 = -1.0, RL1 = 0.5
DS = 0.01, DSMIN = 1e-05, DSMAX = 0.02
UZR = {1: [0.1, 0.25]}
"""
#: the second run restarts from the first's UZ1 by position
CONSTANTS_2 = CONSTANTS.replace("IRS = 0", "IRS = 'UZ1'").replace("ICP = [1]", "ICP = [2]") \
    .replace("RL0 = -1.0, RL1 = 0.5", "RL0 = 0.5, RL1 = 1.5").replace("UZR = {1: [0.1, 0.25]}",
                                                                        "UZR = {2: [1.2]}")
NOMINAL_CM0 = Parameters.default().to_dict()["CM0"]


def _env(**extra):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), **extra)
    env.pop("ABHV_AUTO_DEBUG", None)
    return env


def _cli(args, timeout=300, **env):
    return subprocess.run([sys.executable, "-m", "abhv_auto", "sweep", *map(str, args)],
                          capture_output=True, text=True, env=_env(**env), timeout=timeout)


def two_run_study(tmp_path, restart_at: str = "", grid='"PAR(2)" = [1.0, 2.0]',
                  model=RATE, extra="") -> Path:
    (tmp_path / "c.one").write_text(CONSTANTS)
    (tmp_path / "c.two").write_text(CONSTANTS_2)
    f = tmp_path / "two.toml"
    f.write_text(f'name = "two"\nnominal = false\n{extra}\n'
                 f'[[runs]]\nconstants = "c.one"\nequations = "{model}"\n'
                 f'[[runs]]\nconstants = "c.two"\nequations = "{model}"\nrestart = "one"\n'
                 + (f"restart_at = {restart_at}\n" if restart_at else "")
                 + f"[grid]\n{grid}\n")
    return f


# ------------------------------------------------------------------ the API
def test_result_point_and_restart_at_choose_the_case1_point_by_value():
    r1 = run(ROOT / "constants" / "c.case1a")
    p = r1.point(de=12.5, alpha_deg=(-10, 10))
    assert p.par[0] == pytest.approx(12.5, abs=1e-9) and abs(np.degrees(p.u[0][1])) < 10
    assert p.lab == 2 and r1["UZ1"] is p                   # the nominal's UZ1 is this point
    q = r1.point(de=8.79, alpha_deg=(-10, 10))
    assert q.par[0] == pytest.approx(8.79, abs=1e-9) and q.lab == 3
    with pytest.raises(PointNotFound) as e:                # the inverted branch has one too
        r1.point(de=12.5)
    assert "2 labelled points" in str(e.value) and "UZ2" in str(e.value) and "UZ8" in str(e.value)
    with pytest.raises(PointNotFound, match="no labelled point .* de = 13"):
        r1.point(de=13.0)
    r2 = run(ROOT / "constants" / "c.case3a", restart=r1,
             restart_at={"de": 8.79, "alpha_deg": (-10, 10)})
    assert r2.points[0].par[0] == pytest.approx(8.79, abs=1e-9)
    assert r2.points[0].u[0] == pytest.approx(q.u[0], abs=1e-9)


# ------------------------------------------------------------------ issue 21 item 1
def test_case2_of_a_vehicle_trimmed_below_12_5_deg_starts_at_12_5(tmp_path):
    """CM0 -2 %: the level trim at phi = 0.268 lies at delta_e = 12.03 deg, so case1a's
    first UZ is the 8.79 point: the positional 'UZ1' would run Case 3.  The study takes
    the Case 1 point at 12.5 (from case1b, going up from the trim)."""
    from abhv_auto.vehicle import reference
    from scipy.optimize import fsolve
    cm0 = 0.98 * NOMINAL_CM0
    f = tmp_path / "low.toml"
    f.write_text(f'name = "low"\nbase = "case2"\nnominal = false\n[grid]\nCM0 = [{cm0!r}]\n')
    res = sweep(f, "serial", outdir=tmp_path / "o", progress=False)
    assert list(res.variants["status"]) == ["ok"], res.variants["message"].tolist()
    pts = res.points
    start_trim = pts[(pts.run == "case1a") & (pts.TY == "EP")].sort_values("LAB")
    assert start_trim["de_deg"].iloc[0] == pytest.approx(12.026, abs=1e-3)   # below 12.5
    uz = pts[(pts.run == "case1a") & (pts.TY == "UZ")].sort_values("LAB")
    assert uz["de_deg"].iloc[0] == pytest.approx(8.79)      # what 'UZ1' would have taken
    c2 = pts[pts.run == "case2a"]
    assert len(c2) and np.allclose(c2["de_deg"], 12.5, atol=1e-9)
    start = pts[(pts.run == "case1b") & (pts.TY == "UZ") & (abs(pts.de_deg - 12.5) < 1e-9)]
    assert len(start) == 1 and abs(start["alpha_deg"].iloc[0]) < 10
    # the start is an equilibrium of the reference model at (12.5 deg, 0.268), level-trim branch
    c = reference.constants({"CM0": cm0})
    x0 = start[["U(1)", "U(2)", "U(3)", "U(4)"]].to_numpy()[0]
    de = np.radians(12.5)
    sol = fsolve(lambda z: reference.rhs(np.array([z[0], z[1], z[2], 0.0]), de, 0.268, c)[[0, 1, 3]],
                 x0[:3] * (1 + 1e-3), xtol=1e-13)
    assert sol == pytest.approx(x0[:3], rel=1e-7)
    hb = c2[c2.TY == "HB"]
    assert len(hb) == 1 and 0.7 < hb["phi"].iloc[0] < 0.9     # the Case 2 Hopf, not Case 3's


def test_restart_point_that_does_not_exist_is_a_failed_row_with_the_reason(tmp_path):
    ok = sweep(two_run_study(tmp_path, restart_at='{ "PAR(1)" = 0.25 }'), "serial",
               outdir=tmp_path / "a", progress=False)
    assert set(ok.variants["status"]) == {"ok"}
    two = ok.points[ok.points.run == "two"]
    # the 0.25 point, not UZ1 = 0.1: the branch u = PAR(1) carries it along
    assert np.allclose(two["PAR(1)"], 0.25) and np.allclose(two["U(1)"], 0.25, atol=1e-9)
    bad = sweep(two_run_study(tmp_path, restart_at='{ "PAR(1)" = 0.4 }'), "serial",
                outdir=tmp_path / "b", progress=False)
    assert set(bad.variants["status"]) == {"failed"}
    assert set(bad.variants["reason"]) == {"no restart point"}
    msg = bad.variants["message"].iloc[0]
    assert "PAR(1) = 0.4" in msg and "does not exist" in msg and "UZ2 (PAR(1) 0.1)" in msg
    assert bad.points[bad.points.run == "two"].empty         # never a substitute
    assert bad.exit_code == 1 and ok.exit_code == 0


# ------------------------------------------------------------------ issue 21 item 5
def test_a_vehicle_without_level_flight_at_the_start_phi_says_so(tmp_path):
    """CM0 +4 %: phi along the level-trim branch has its minimum above 0.268 (the numpy
    reference, solved here with scipy, agrees on the minimum)."""
    from abhv_auto.vehicle import reference
    from scipy.optimize import fsolve, minimize_scalar
    cm0 = 1.04 * NOMINAL_CM0
    c = reference.constants({"CM0": cm0})
    guess = [np.array([6.0, 0.04, 0.27])]

    def level_phi(de_deg):
        de = np.radians(de_deg)
        z = fsolve(lambda z: reference.rhs(np.array([z[0], z[1], z[1], 0.0]), de, z[2], c)[[0, 1, 3]],
                   guess[0], xtol=1e-13)
        guess[0] = z
        return z[2]
    ref = minimize_scalar(level_phi, bounds=(12.0, 17.0), method="bounded",
                          options={"xatol": 1e-6})
    assert ref.fun > 0.268                                   # no level flight at 0.268
    f = tmp_path / "high.toml"
    f.write_text(f'name = "high"\nbase = "case1"\n[grid]\nCM0 = [{cm0!r}]\n')
    res = sweep(f, "serial", outdir=tmp_path / "o", progress=False)
    row = res.variants[res.variants.variant == "v00000"].iloc[0]
    assert row.status == "failed" and row.reason == "no level trim"
    assert "no level flight at phi = 0.268" in row.message and "stalled" in row.message
    assert f"never falls below {ref.fun:.4f}" in row.message, (row.message, ref.fun)
    assert res.dropped() == {"no level trim": ["v00000"]}
    assert "dropped from the statistics: 1 no level trim (v00000)" in res.summary()


# ------------------------------------------------------------------ issue 20 item 3
@pytest.mark.parametrize("how", ["serial", "dask"])
def test_configuration_errors_are_one_line_and_exit_1_before_any_variant(tmp_path, how):
    f = two_run_study(tmp_path)
    cases = {
        "missing constants": (lambda: (tmp_path / "c.two").unlink(), "c.two does not exist"),
        "not constants": (lambda: (tmp_path / "c.two").write_text("hello world\n"),
                          "Unknown AUTO constant hello on line 1 of"),
        "NDIM": (lambda: (tmp_path / "c.two").write_text(CONSTANTS_2.replace("NDIM = 1", "NDIM = -1")),
                 "bad value -1 for NDIM (must be >= 1) on line 1 of"),
        "DSMIN > DSMAX": (lambda: (tmp_path / "c.two").write_text(CONSTANTS_2 + "DSMIN = 0.5, DSMAX = 0.1\n"),
                          "need DSMIN <= DSMAX"),
        "missing equations": (lambda: f.write_text(f.read_text().replace(str(RATE), str(tmp_path / "no.c"), 1)),
                              "key 'runs[1].equations'"),
        "bad restart_at": (lambda: f.write_text(f.read_text().replace('restart = "one"\n', 'restart = "one"\nrestart_at = { Mach = 3.0 }\n')),
                           "'Mach' is neither a parameter"),
    }
    extra = ["--serial"] if how == "serial" else ["--workers", "1"]
    for name, (spoil, needle) in cases.items():
        two_run_study(tmp_path)
        spoil()
        out = tmp_path / f"o-{how}-{name.replace(' ', '_')}"
        r = _cli([f, *extra, "--quiet", "--out", out], timeout=120)
        assert r.returncode == 1, (name, r.stdout, r.stderr)
        assert "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0, (name, r.stderr)
        assert str(f) in r.stderr and needle in r.stderr, (name, r.stderr)
        assert not (out / "variants.csv").exists(), name    # before any variant


def test_every_variant_failed_exits_1_and_empty_sampling_warns(tmp_path):
    f = two_run_study(tmp_path, restart_at='{ "PAR(1)" = 0.4 }')
    r = _cli([f, "--serial", "--quiet", "--no-figures", "--out", tmp_path / "a"])
    assert r.returncode == 1 and "every variant of the study failed" in r.stderr
    assert "2 variants (2 failed)" in r.stdout
    f = two_run_study(tmp_path, extra="[monte_carlo]\nsamples = 2\n")
    assert load_study(f).warnings() and "nothing to sample" in load_study(f).warnings()[0]
    r = _cli([f, "--serial", "--quiet", "--no-figures", "--out", tmp_path / "b"])
    assert r.returncode == 0, r.stderr
    assert "warning:" in r.stderr and "'monte_carlo.samples': 2 samples" in r.stderr


# ------------------------------------------------------------------ issue 20 item 6
def test_a_variant_that_loops_forever_times_out_as_a_row(tmp_path):
    f = two_run_study(tmp_path, model=LOOPS, extra="timeout = 3")
    assert load_study(f).timeout == 3.0
    res = sweep(f, "serial", outdir=tmp_path / "o", progress=False)
    rows = res.variants.set_index("PAR(2)")
    assert rows.loc[1.0, "status"] == "ok"
    assert rows.loc[2.0, "status"] == "failed" and rows.loc[2.0, "reason"] == "timeout"
    assert "3 s" in rows.loc[2.0, "message"]
    with pytest.raises(StudyError, match="key 'timeout'"):
        load_study(two_run_study(tmp_path, extra='timeout = "long"'))


# ------------------------------------------------------------------ issue 20 item 7
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_on_dask_stops_quietly(tmp_path, sig, code):
    """Ctrl-C (or SIGTERM) to the process group: no worker tracebacks, exit 130 (143)."""
    mark = tmp_path / "looping"
    f = two_run_study(tmp_path, model=LOOPS, grid='"PAR(2)" = [2.0, 2.5]', extra="timeout = 120")
    p = subprocess.Popen([sys.executable, "-m", "abhv_auto", "sweep", str(f), "--workers", "2",
                          "--quiet", "--out", str(tmp_path / "o")], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=_env(LOOP_MARK=str(mark)),
                         start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        for _ in range(1200):                     # a worker's variant is in its loop
            if mark.exists() or p.poll() is not None:
                break
            time.sleep(0.1)
        assert mark.exists(), p.communicate(timeout=5)
        time.sleep(0.5)
        os.killpg(p.pid, sig)                      # Ctrl-C: the whole process group
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)
    assert p.returncode == code, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "sweep interrupted" in err


def test_histograms_state_what_they_drop_and_why(tmp_path):
    import pandas as pd

    from abhv_auto.study.sweep.driver import SweepResult
    from abhv_auto.study.sweep.figures import _dropped, dropped_text, first_point
    study = load_study(ROOT / "examples" / "studies" / "demo_aero.toml")
    rows = [("nominal", 12.5, 0.8035), ("v00000", 12.5, 0.79), ("v00001", 8.79, 1.9),
            ("v00002", 12.5, 0.81)]
    points = pd.DataFrame([{"variant": v, "run": "case2a", "TY": "HB", "LAB": 10, "de_deg": de,
                            "phi": phi} for v, de, phi in rows])
    variants = pd.DataFrame([{"variant": v, "status": s, "reason": r, "message": ""} for v, s, r in
                             [("nominal", "ok", ""), ("v00000", "ok", ""), ("v00001", "ok", ""),
                              ("v00002", "ok", ""), ("v00003", "failed", "no level trim"),
                              ("v00004", "ok", "")]])
    res = SweepResult(study, points, variants, {}, {}, 6, 0, 0.0)
    hb = first_point(points, "case2a", "HB", "phi")
    drop = _dropped(res, hb, ["v00001"])
    assert drop == {"wrong point": 1, "no level trim": 1, "no such point": 1}
    text = dropped_text(drop, 5)
    assert text.startswith("3 of 5 samples dropped: ") and "1 have no level flight" in text
    assert "1 have it away from the case's delta_e" in text and "1 computed no such point" in text
    assert res.dropped() == {"no level trim": ["v00003"]}


def test_a_dask_task_silent_past_its_timeout_is_written_off(monkeypatch):
    """The backstop behind the kernel runs' own timeouts: a task that never answers (here a
    plain sleep, no kernel run to kill) is a failed 'timeout' row, the study goes on."""
    from distributed import Client, LocalCluster

    from abhv_auto.study.sweep import driver
    from abhv_auto.study.sweep.spec import Variant
    monkeypatch.setattr(driver, "TIMEOUT_GRACE", 0.5)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        quick, stuck = Variant("v00000", (("x", 1.0),)), Variant("v00001", (("x", 2.0),))
        futures = {client.submit(lambda: {"variant": "v00000", "status": "ok"}, pure=False): quick,
                   client.submit(time.sleep, 5, pure=False): stuck}
        got = {v.id: out for v, out in driver._collect(client, futures, 1.0)}
    assert got["v00000"]["status"] == "ok"
    assert got["v00001"]["status"] == "failed" and got["v00001"]["reason"] == "timeout"
    assert "within 1.5 s" in got["v00001"]["message"]

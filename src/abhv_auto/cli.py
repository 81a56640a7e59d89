"""Command line: `abhv-auto SUBCOMMAND ...` (also `python -m abhv_auto`).

    abhv-auto run CONSTANTS [-e EQUATIONS.c] [-s RESTART] [-o OUTDIR]
    abhv-auto cases [--out DIR] [--only 1,3]
    abhv-auto trim  [--phi X | --de DEG] [--gamma DEG] [--json]
    abhv-auto modal [--phi X | --de DEG] [--gamma DEG] [--json]
    abhv-auto simulate ...
    abhv-auto eba [--gamma DEG] ...
    abhv-auto compare / bench

Every error ends in one line on stderr naming the cause and exit status 1
(2 for usage errors), never a traceback, unless ABHV_AUTO_DEBUG=1.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def _cmd_run(a) -> int:
    from .engine.runner import run
    res = run(a.constants, a.equations, restart=a.restart, outdir=a.outdir, quiet=True)
    print(res.summary(), end="")
    k = res.kernel
    print(f" Total Time    {k.solve_seconds:.3E}")
    if res.files:
        print(f"wrote {', '.join(str(p) for p in res.files.values())}")
    if k.status != 0:
        print(f"abhv-auto: run ended in MX: {k.message}", file=sys.stderr)
    return 0


def _cmd_cases(a) -> int:
    from .study.cases import run_cases
    only = [s.strip() for s in a.only.split(",")] if a.only else None
    run_cases(Path(a.out), only=only)
    return 0


def _cmd_sweep(a) -> int:
    from .study.sweep import sweep
    from .study.sweep.figures import make_figures
    client = "serial" if a.serial else a.scheduler
    try:
        res = sweep(a.study, client, workers=a.workers, outdir=a.out, resume=a.resume,
                    limit=a.limit, progress=not a.quiet)
    except KeyboardInterrupt:
        return 130
    if not a.no_figures:
        res.figures = make_figures(res, a.out)
    print(res.summary())
    for f in res.figures:
        print(f"figure: {f}")
    return 0


def _trim_from_args(a):
    from .vehicle.trim import trim
    kw = {}
    if a.phi is not None and a.de is not None:
        raise SystemExit("abhv-auto: give --phi or --de, not both (the other one is solved for)")
    if a.de is not None:
        kw["de"] = a.de
    else:
        kw["phi"] = 0.268 if a.phi is None else a.phi
    kw["gamma"] = a.gamma
    return trim(**kw)


def _cmd_trim(a) -> int:
    from .vehicle.trim import trim_report
    tr = _trim_from_args(a)
    print(json.dumps(tr.to_dict(), indent=2) if a.json else trim_report(tr))
    return 0


def _cmd_modal(a) -> int:
    from .vehicle.modal import modal, modal_report
    m = modal(_trim_from_args(a))
    print(json.dumps(m.to_dict(), indent=2) if a.json else modal_report(m))
    return 0


def _cmd_simulate(a) -> int:
    import numpy as np
    from .vehicle.simulate import simulate
    from .vehicle.trim import trim
    if a.x0:
        x0 = np.array([float(v) for v in a.x0.split(",")])
        if a.de is None:
            raise SystemExit("abhv-auto: --x0 needs --de")
        de = a.de
    else:
        tr = trim(phi=a.phi, gamma=0.0)
        x0, de = np.array(tr.state, float), (tr.de_deg if a.de is None else a.de)
    x0[1] += np.radians(a.dalpha)
    sim = simulate(x0, de, a.phi, a.t_end, limits=None if a.no_limits else "validity")
    if a.json:
        print(json.dumps(sim.to_dict()))
    else:
        last = sim.states[-1]
        print(f"status: {sim.status}  {sim.message}")
        print(f"t = {sim.t[-1]:.3f} s: Ma = {last[0]:.5f}, alpha = {np.degrees(last[1]):.4f} deg, "
              f"theta = {np.degrees(last[2]):.4f} deg, Q = {np.degrees(last[3]):.5f} deg/s")
    return 0


def _cmd_eba(a) -> int:
    from .study.eba import eba_cli
    return eba_cli(a)


def _cmd_compare(a) -> int:
    from .oracle.compare import main as compare_main
    return compare_main(a)


def _cmd_bench(a) -> int:
    from .oracle.bench import main as bench_main
    return bench_main(a)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="abhv-auto", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)

    r = sub.add_parser("run", help="run one AUTO constants file with the bundled kernel")
    r.add_argument("constants", help="AUTO constants file (c.NAME)")
    r.add_argument("-e", "--equations", help="AUTO-style C user file (default: the generated ABHV model)")
    r.add_argument("-s", "--restart", help="restart solution file (s.NAME) for IRS != 0")
    r.add_argument("-o", "--outdir", default=".", help="where b.NAME, s.NAME, d.NAME go (default .)")
    r.set_defaults(fn=_cmd_run)

    c = sub.add_parser("cases", help="the paper's Cases 1-4: AUTO files, diagrams, summary")
    c.add_argument("--out", default="out")
    c.add_argument("--only", help="comma-separated subset, e.g. 1,3")
    c.set_defaults(fn=_cmd_cases)

    for name, fn, hlp in [("trim", _cmd_trim, "level/climbing-flight trim"),
                          ("modal", _cmd_modal, "modal analysis at a trim")]:
        t = sub.add_parser(name, help=hlp)
        t.add_argument("--phi", type=float, help="fuel-equivalence ratio (solve for delta_e)")
        t.add_argument("--de", type=float, help="elevator [deg] (solve for phi)")
        t.add_argument("--gamma", type=float, default=0.0, help="flight-path angle [deg] (default 0)")
        t.add_argument("--json", action="store_true", help="every number as JSON")
        t.set_defaults(fn=fn)

    s = sub.add_parser("simulate", help="time simulation from a (perturbed) trim or a state")
    s.add_argument("--phi", type=float, default=0.268)
    s.add_argument("--de", type=float, help="elevator [deg] (default: the level trim's)")
    s.add_argument("--x0", help="initial state Ma,alpha,theta,Q (rad); default the level trim at --phi")
    s.add_argument("--dalpha", type=float, default=0.1, help="perturbation of alpha [deg] (default 0.1)")
    s.add_argument("--no-limits", action="store_true", help="do not stop at the model's validity bounds")
    s.add_argument("--t-end", dest="t_end", type=float, default=15.0)
    s.add_argument("--json", action="store_true")
    s.set_defaults(fn=_cmd_simulate)

    e = sub.add_parser("eba", help="Case 4: level/climbing flight by Extended Bifurcation Analysis")
    e.add_argument("--gamma", type=float, default=0.0, help="constrained flight-path angle [deg]")
    e.add_argument("--out", default="out")
    e.set_defaults(fn=_cmd_eba)

    cm = sub.add_parser("compare", help="labelled points: bundled kernel vs stock AUTO-07p")
    cm.add_argument("--rtol", type=float, default=1e-6)
    cm.add_argument("--out", default="out/compare")
    cm.add_argument("--only", help="comma-separated job names (e.g. case1a,ab.1)")
    cm.add_argument("--reuse", action="store_true",
                    help="compare the files already in --out without running either engine")
    cm.set_defaults(fn=_cmd_compare)

    w = sub.add_parser("sweep", help="a study (grid / Monte Carlo of a run sequence) on Dask")
    w.add_argument("study", help="study description (TOML), see docs/sweep.md")
    w.add_argument("--scheduler", help="address of an existing Dask scheduler "
                   "(tcp://host:8786); default: a local cluster on this machine")
    w.add_argument("--workers", type=int, help="worker processes of the local cluster "
                   "(default: one per core)")
    w.add_argument("--serial", action="store_true", help="no Dask: run the variants here, "
                   "one after the other")
    w.add_argument("--out", default="out/sweep", help="folder of the tables and figures "
                   "(default out/sweep)")
    w.add_argument("--resume", action="store_true", help="keep the finished variants in --out "
                   "and run only the missing ones")
    w.add_argument("--limit", type=int, help="run at most this many new variants now")
    w.add_argument("--no-figures", action="store_true", help="tables only")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(fn=_cmd_sweep)

    b = sub.add_parser("bench", help="time ours against the stock AUTO-07p")
    b.add_argument("--out", default="out/bench.json")
    b.add_argument("--repeat", type=int, default=5)
    b.set_defaults(fn=_cmd_bench)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if os.environ.get("ABHV_AUTO_DEBUG"):
        return args.fn(args)
    from .engine.errors import AbhvAutoError
    try:
        return args.fn(args)
    except (AbhvAutoError, FileNotFoundError, ValueError, KeyError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"abhv-auto: error: {msg}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

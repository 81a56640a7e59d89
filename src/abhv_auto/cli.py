"""Command line: `abhv-auto SUBCOMMAND ...` (also `python -m abhv_auto`).

    abhv-auto run CONSTANTS [-e EQUATIONS.c|.f90] [-s RESTART] [-o OUTDIR]
    abhv-auto script FILE.auto       (AUTO-07p-style Python script, abhv_auto.clui)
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

import os
import sys
from pathlib import Path
from typing import Optional


def _cmd_run(a) -> int:
    from .engine.runner import run
    progress = None
    if sys.stderr.isatty():   # a status line while a long run computes; logs get none
        from .engine.progress import TerminalProgress
        progress = TerminalProgress(sys.stderr)
    try:
        res = run(a.constants, a.equations, restart=a.restart, outdir=a.outdir, quiet=True,
                  isolate=not a.in_process, timeout=a.timeout, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    if getattr(res.equations, "params", None) is not None and not a.auto_table:
        # the generated ABHV model: one unit system (deg), as `cases` prints it
        from .study.cases import format_summary, summary_rows
        print(format_summary(summary_rows({res.name: res})), end="")
        print("(AUTO's own table, U in rad: --auto-table; the b./s./d. files are AUTO's)")
    else:
        print(res.summary(), end="")
    k = res.kernel
    print(f" Total Time    {k.solve_seconds:.3E}")
    if res.files:
        print(f"wrote {', '.join(str(p) for p in res.files.values())}")
    if k.status != 0:
        _error(f"abhv-auto: run ended in MX: {k.message}")
    return 0


def _cmd_script(a) -> int:
    from .clui import run_script
    run_script(a.script)
    return 0


def _cmd_cases(a) -> int:
    from .study.cases import run_cases
    run_cases(Path(a.out), only=a.only, fmt=a.format)
    return 0


def _cmd_sweep(a) -> int:
    from .study.sweep import sweep
    from .study.sweep.figures import make_figures
    client = "serial" if a.serial else a.scheduler
    try:
        res = sweep(a.study, client, workers=a.workers, outdir=a.out, resume=a.resume,
                    limit=a.limit, progress=not a.quiet, timeout=a.timeout)
    except KeyboardInterrupt as exc:
        # the finished variants stay on disk; SIGTERM exits 143, Ctrl-C 130, as for a run
        sig = "SIGTERM" if exc.args and exc.args[0] == "SIGTERM" else "SIGINT"
        return SIGNAL_EXIT[sig]
    if not a.no_figures:
        res.figures = make_figures(res, a.out)
    print(res.summary())
    for f in res.figures:
        print(f"figure: {f}")
    if res.exit_code:
        print(f"abhv-auto: every variant of the study failed (see {res.paths['variants']})",
              file=sys.stderr)
    return res.exit_code


def _case_list(text: str) -> list:
    """--only's value: comma-separated case names, checked before anything runs."""
    from .study.cases import check_only
    try:
        return check_only(text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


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
    import json
    print(json.dumps(tr.to_dict(), indent=2) if a.json else trim_report(tr))
    return 0


def _cmd_modal(a) -> int:
    from .vehicle.modal import modal, modal_report
    m = modal(_trim_from_args(a))
    import json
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
        import json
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


class _Unused:
    """Stands in for a subparser that is not needed: takes its definitions, keeps nothing."""

    def add_argument(self, *args, **kwargs):
        return None

    def set_defaults(self, **kwargs):
        return None


_COMMANDS = ("run", "script", "cases", "trim", "modal", "simulate", "eba", "compare", "sweep",
             "bench")


def build_parser(only: Optional[str] = None) -> argparse.ArgumentParser:
    """The command-line parser; `only`: just that subcommand's options (every
    subparser costs start-up time, a short `run` should not pay for the others)."""
    p = argparse.ArgumentParser(prog="abhv-auto", description=__doc__.split("\n\n")[0])
    from . import __version__
    p.add_argument("--version", action="version", version=f"abhv-auto {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True)
    real_add = sub.add_parser

    def add_parser(name, **kw):
        if only is not None and name != only:
            return _Unused()
        return real_add(name, **kw)

    sub.add_parser = add_parser

    r = sub.add_parser("run", help="run one AUTO constants file with the bundled kernel")
    r.add_argument("constants", help="AUTO constants file (c.NAME)")
    r.add_argument("-e", "--equations", help="AUTO-style C user file (default: the generated ABHV model)")
    r.add_argument("-s", "--restart", help="restart solution file (s.NAME) for IRS != 0")
    r.add_argument("-o", "--outdir", default=".", help="where b.NAME, s.NAME, d.NAME go (default .)")
    r.add_argument("--in-process", action="store_true",
                   help="run the kernel in this process (faster start; a crash in user code "
                        "then ends abhv-auto without a report, and a timeout or SIGTERM while "
                        "stuck in user code ends the process after saving the files)")
    r.add_argument("--timeout", type=float, help="stop a run that takes longer (seconds; "
                   "exit 1 with the files complete up to the last accepted point)")
    r.add_argument("--auto-table", action="store_true",
                   help="print AUTO's screen table even for the ABHV model (states in rad) "
                        "instead of the table in flight units (deg)")
    r.set_defaults(fn=_cmd_run)

    sc = sub.add_parser("script", help="run an AUTO-07p-style Python script (run, load, save, "
                        "rl, ...; see docs/clui.md) in the current directory")
    sc.add_argument("script", help="the script, e.g. ab.auto (Python 3 syntax)")
    sc.set_defaults(fn=_cmd_script)

    c = sub.add_parser("cases", help="the paper's Cases 1-4: AUTO files, diagrams, summary")
    c.add_argument("--out", default="out", help="output directory (default out)")
    c.add_argument("--only", type=_case_list,
                   help="comma-separated subset of 1, 2, 3, 4, 5, model (e.g. 1,3); "
                        "2 and 3 also run 1, which they restart from; 5 runs 1, 2, 3")
    c.add_argument("--format", default="png", choices=["png", "pdf", "svg"],
                   help="figure file format (default png at 200 dpi; pdf/svg with embedded fonts)")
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
    s.add_argument("--phi", type=float, default=0.268,
                   help="fuel-equivalence ratio, held constant (default 0.268)")
    s.add_argument("--de", type=float, help="elevator [deg] (default: the level trim's)")
    s.add_argument("--x0", help="initial state Ma,alpha,theta,Q (rad); default the level trim at --phi")
    s.add_argument("--dalpha", type=float, default=0.1, help="perturbation of alpha [deg] (default 0.1)")
    s.add_argument("--no-limits", action="store_true", help="do not stop at the model's validity bounds")
    s.add_argument("--t-end", dest="t_end", type=float, default=15.0,
                   help="simulated time [s] (default 15)")
    s.add_argument("--json", action="store_true", help="the time history as JSON")
    s.set_defaults(fn=_cmd_simulate)

    e = sub.add_parser("eba", help="Case 4: level/climbing flight by Extended Bifurcation Analysis")
    e.add_argument("--gamma", type=float, default=0.0, help="constrained flight-path angle [deg]")
    e.add_argument("--out", default="out", help="output directory (default out)")
    e.add_argument("--format", default="png", choices=["png", "pdf", "svg"],
                   help="figure file format (default png at 200 dpi)")
    e.set_defaults(fn=_cmd_eba)

    cm = sub.add_parser("compare", help="labelled points: bundled kernel vs stock AUTO-07p")
    cm.add_argument("--rtol", type=float, default=5e-7,
                    help="relative tolerance for labelled-point values (default 5e-7)")
    cm.add_argument("--out", default="out/compare",
                    help="where both engines' files go (default out/compare)")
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
    w.add_argument("--timeout", type=float, help="seconds per variant (default: the study's "
                   "'timeout', else 600); a longer variant is a failed row")
    w.add_argument("--no-figures", action="store_true", help="tables only")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(fn=_cmd_sweep)

    b = sub.add_parser("bench", help="time ours against the stock AUTO-07p")
    b.add_argument("--out", default="out/bench.json",
                   help="the JSON report (default out/bench.json)")
    b.add_argument("--repeat", type=int, default=5,
                   help="alternating runs per engine and job; medians are reported (default 5)")
    b.add_argument("--only", help="comma-separated job names for the per-job table (e.g. ab.2,lor.2)")
    b.add_argument("--parts", help="comma-separated subset of scaling,e2e,family (default: all)")
    b.set_defaults(fn=_cmd_bench)
    return p


#: exit statuses of a run stopped by a signal: 128 + the signal's number, as a shell
#: reports a process the signal ended (SIGINT 130, SIGTERM 143)
SIGNAL_EXIT = {"SIGINT": 130, "SIGTERM": 143}


def _interrupted(exc) -> int:
    res = getattr(exc, "result", None)
    where = ""
    if res is not None and res.files:
        where = (f"; {len(res.points)} accepted points are in "
                 f"{', '.join(str(p) for p in res.files.values())}")
    sig = getattr(exc, "signal_name", None) or \
        ("SIGTERM" if exc.args and exc.args[0] == "SIGTERM" else "SIGINT")
    how = "terminated" if sig == "SIGTERM" else "interrupted"
    print(f"abhv-auto: {how} ({sig}){where}", file=sys.stderr)
    return SIGNAL_EXIT.get(sig, 130)


def _sigterm_as_interrupt():
    """SIGTERM ends a CLI run as Ctrl-C does: files complete, exit 143 (Ctrl-C: 130)."""
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt("SIGTERM")
    handler.as_interrupt = True   # engine.isolation.StopSignals may take it over during a run
    try:
        signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):
        pass


def _close_stdout_quietly():
    """stdout gone (a closed pipe, /dev/full): nothing more to say there, and
    nothing for the interpreter to fail on when it flushes at exit."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _warnings_as_lines() -> None:
    """A warning (a cut or junk-ended s. file, ...) as one line on stderr, as errors are,
    not Python's two lines with a source line of ours."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        _error(f"abhv-auto: warning: {message}")
    warnings.showwarning = show


def _progress_to_stderr(line: str) -> None:
    print(f"abhv-auto: {line}", file=sys.stderr, flush=True)


def entry() -> None:
    """The `abhv-auto` command: main(), then leave.  After `abhv-auto run` the
    interpreter's teardown of every module (about 10 ms of a 0.1 s run) is skipped:
    the streams are flushed and the atexit handlers run, which is all a finished run
    needs; other commands (Dask clusters, figures) leave through sys.exit."""
    argv = sys.argv[1:]
    rc = main(argv)
    if argv[:1] != ["run"]:
        try:
            sys.stdout.flush()
        except BrokenPipeError:   # the reader left after the last write
            _close_stdout_quietly()
            rc = rc or EXIT_PIPE
        except (OSError, ValueError):
            pass
        sys.exit(rc)
    code = rc if isinstance(rc, int) else (0 if rc is None else 1)
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:
        _close_stdout_quietly()
        code = code or EXIT_PIPE
    except (OSError, ValueError):
        code = code or 1
    import atexit
    atexit._run_exitfuncs()
    os._exit(code)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    only = argv[0] if argv and argv[0] in _COMMANDS else None
    args = build_parser(only).parse_args(argv)
    _warnings_as_lines()
    from .engine import buildlog
    # a first compile takes seconds: say so; a library caller's setting comes back after
    previous = buildlog.set_build_progress(_progress_to_stderr)
    try:
        return _dispatch(args)
    finally:
        buildlog.set_build_progress(previous)


def _dispatch(args) -> int:
    """Run the subcommand; every error becomes one line on stderr and an exit status."""
    if os.environ.get("ABHV_AUTO_DEBUG"):
        return args.fn(args)
    from .engine.errors import AbhvAutoError
    _sigterm_as_interrupt()
    try:
        rc = args.fn(args)
        sys.stdout.flush()
        return rc
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    except BrokenPipeError:
        # the reader left (`abhv-auto ... | head`): stop quietly, as a tool killed by
        # SIGPIPE would, with its status 128 + 13 (docs/guide.md)
        _close_stdout_quietly()
        return EXIT_PIPE
    except (AbhvAutoError, FileNotFoundError, ValueError, KeyError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        _error(f"abhv-auto: error: {msg}")
        return 1
    except OSError as exc:
        if exc.errno is not None and getattr(exc, "filename", None) is None and \
                exc.errno in (28, 5):   # ENOSPC / EIO on stdout (e.g. > /dev/full)
            _close_stdout_quietly()
        _error(f"abhv-auto: error: {_os_error_text(exc)}")
        return 1
    except (MemoryError, RecursionError) as exc:
        _error(f"abhv-auto: error: {type(exc).__name__}: the input is too large or too deeply "
               f"nested ({exc})")
        return 1
    except Exception as exc:  # noqa: BLE001 - a bug of ours: still one line for the user
        _error(f"abhv-auto: internal error: {type(exc).__name__}: {exc} (rerun with "
               f"ABHV_AUTO_DEBUG=1 for the traceback, and please report it)")
        return 1


#: The exit status when stdout's reader has gone: what a shell reports for a tool that
#: SIGPIPE killed (128 + 13), so `set -o pipefail` scripts see it as any other tool's.
EXIT_PIPE = 141


def _error(line: str) -> None:
    """One error line on stderr, after what the command already printed on stdout
    (flushed first, so that with both streams in one file the order is kept)."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _close_stdout_quietly()
    except (OSError, ValueError):
        pass
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def _os_error_text(exc: OSError) -> str:
    what = exc.strerror or str(exc)
    if exc.filename is not None:
        return f"{exc.filename}: {what}"
    return str(exc) if str(exc) else what


if __name__ == "__main__":
    sys.exit(main())

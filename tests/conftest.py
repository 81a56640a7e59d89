"""Shared fixtures: where the golden AUTO-07p runs live, and the no-skip rule of CI.

Everything the tests read is in the repository: AUTO-07p's own runs of its demo
problems under tests/data/auto07p/ (see the README there), the examples' user files
and constants files under examples/.

With ``ABHV_NO_SKIPS=1`` (set by .ci/run) a skipped test is reported as a failure:
CI has everything the suite needs, so a skip there is a defect, not an excuse.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
DATA_DIR = REPO_ROOT / "tests" / "data"
GOLDEN_DIR = DATA_DIR / "auto07p"
NO_SKIPS = os.environ.get("ABHV_NO_SKIPS", "") not in ("", "0")
# The stock AUTO-07p's OpenMP threads spin while they wait: on a busy 2-core machine a
# run of c.case2po then took minutes instead of 0.5 s (and timed out).  One thread, as
# `make compare` runs it; the tests that call AUTO directly inherit this.
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    """tests/data/auto07p: AUTO-07p's own c./b./s./d./out. files, one folder per problem."""
    assert GOLDEN_DIR.is_dir(), f"golden AUTO-07p runs missing: {GOLDEN_DIR}"
    return GOLDEN_DIR


@pytest.fixture(scope="session")
def ab():
    """examples/ab.c loaded (built once per content; the build cache makes it cheap)."""
    from abhv_auto.engine.build import load_equations
    return load_equations(REPO_ROOT / "examples" / "ab.c")


@pytest.fixture(scope="session")
def crashy():
    """tests/models/crashy.c: a model that fails on demand ($ABHV_TEST_CRASH)."""
    from abhv_auto.engine.build import load_equations
    return load_equations(REPO_ROOT / "tests" / "models" / "crashy.c")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if NO_SKIPS and report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"skipped, and ABHV_NO_SKIPS=1 forbids skips: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    # a whole module skipped at import (pytest.importorskip, allow_module_level)
    outcome = yield
    report = outcome.get_result()
    if NO_SKIPS and report.skipped:
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"module skipped, and ABHV_NO_SKIPS=1 forbids skips: {reason}"


AUTO_PY = "/usr/lib/auto-07p/python"


@pytest.fixture
def auto_parsers(monkeypatch):
    if not os.path.isdir(os.path.join(AUTO_PY, "auto")):
        pytest.skip("AUTO-07p's Python parsers are not installed (Debian package auto-07p)")
    monkeypatch.syspath_prepend(AUTO_PY)
    from auto import parseB, parseS

    def readfloats(self, i, total):
        # AUTO's version compares an ndarray with [] (fails on numpy 2)
        data = self.readstr(i)
        if isinstance(data, np.ndarray):
            return data
        if isinstance(data, bytes):
            data = data.decode("ascii")
        fdata = np.array([parseB.AUTOatof(t) for t in data.split()], float)
        if len(fdata) != total:
            raise parseS.PrematureEndofData
        self.solutions[i]["data"] = fdata
        return fdata

    monkeypatch.setattr(parseS.fileS, "readfloats", readfloats)
    return parseB, parseS


# ----------------------------------------------------------------------------- skip summary
# A run that skips says so on its very last line: how many tests were skipped and why
# (grouped by reason), loudly when the stock AUTO-07p - the oracle of every comparison -
# is missing, so that a user's `make test` cannot pass silently without it (issue 28).
_SKIPS: dict = {}


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
    return reason[len("Skipped: "):] if reason.startswith("Skipped: ") else reason


def pytest_runtest_logreport(report):
    if report.skipped and not hasattr(report, "wasxfail") and report.when in ("setup", "call"):
        reason = _skip_reason(report)
        _SKIPS[reason] = _SKIPS.get(reason, 0) + 1


def pytest_collectreport(report):
    if report.skipped:
        reason = _skip_reason(report)
        _SKIPS[reason] = _SKIPS.get(reason, 0) + 1


def skip_summary() -> str:
    """The last line of a run with skips ('' without): the count and each reason."""
    if not _SKIPS:
        return ""
    total = sum(_SKIPS.values())
    reasons = "; ".join(f"{n} x {reason}" for reason, n in
                        sorted(_SKIPS.items(), key=lambda item: -item[1]))
    line = f"SKIPPED {total} test(s): {reasons}"
    if any("AUTO-07p" in reason for reason in _SKIPS):
        line = ("WARNING: THE STOCK AUTO-07p IS MISSING: every comparison with the oracle was skipped "
                f"(install it: sudo apt-get install auto-07p gfortran, or make setup as root). {line}")
    return line


def pytest_unconfigure(config):
    line = skip_summary()
    if line and not config.getoption("collectonly", False):
        writer = config.get_terminal_writer() if hasattr(config, "get_terminal_writer") else None
        if writer is not None:
            writer.line(line, yellow=True, bold=True)
        else:
            print(line)

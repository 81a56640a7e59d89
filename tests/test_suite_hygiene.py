"""The test suite's own rules (issue 28), read from its source so that they stay true:
every subprocess a test starts has a timeout (subprocess.run & co. a `timeout=`, a Popen
a `finally` in its function that kills it), and no assertion reads the wall clock
(timing belongs in `make bench`)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
SOURCES = sorted(TESTS.glob("*.py"))
CLOCKS = {"perf_counter", "monotonic", "time", "process_time", "perf_counter_ns", "monotonic_ns"}
WAITS = {"run", "call", "check_call", "check_output"}


def _is_clock(node: ast.AST) -> bool:
    return (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr in CLOCKS and isinstance(node.func.value, ast.Name)
            and node.func.value.id in ("time", "_time"))


def _functions(tree):
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def _subprocess_call(node: ast.AST, names) -> bool:
    return (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and isinstance(node.func.value, ast.Name) and node.func.value.id == "subprocess"
            and node.func.attr in names)


@pytest.mark.parametrize("path", SOURCES, ids=[p.name for p in SOURCES])
def test_every_subprocess_has_a_timeout_and_is_killed(path):
    tree = ast.parse(path.read_text())
    bad = [f"{path.name}:{n.lineno} subprocess.{n.func.attr} without timeout="
           for n in ast.walk(tree) if _subprocess_call(n, WAITS)
           and "timeout" not in {k.arg for k in n.keywords}]
    for fn in _functions(tree):
        popens = [n for n in ast.walk(fn) if _subprocess_call(n, {"Popen"})]
        kills = [n for t in ast.walk(fn) if isinstance(t, ast.Try) for s in t.finalbody
                 for n in ast.walk(s) if isinstance(n, ast.Call)]
        killed = any(isinstance(c.func, (ast.Attribute, ast.Name)) and
                     (getattr(c.func, "attr", None) or getattr(c.func, "id", "")) in
                     ("kill", "stop", "terminate", "killpg") for c in kills)
        # a helper that starts a process and returns it hands it to its callers' finally
        returned = any(isinstance(n, ast.Return) and isinstance(n.value, ast.Name)
                       for n in ast.walk(fn))
        bad += [f"{path.name}:{n.lineno} Popen without a kill in a finally" for n in popens
                if not killed and not returned]
    assert not bad, bad


@pytest.mark.parametrize("path", SOURCES, ids=[p.name for p in SOURCES])
def test_no_assertion_reads_the_wall_clock(path):
    tree = ast.parse(path.read_text())
    bad = []
    for fn in _functions(tree):
        timed = set()
        for node in ast.walk(fn):      # names that hold a clock reading, or one derived
            if isinstance(node, ast.Assign) and any(_is_clock(n) or (isinstance(n, ast.Name)
                                                                     and n.id in timed)
                                                    for n in ast.walk(node.value)):
                timed |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        for node in ast.walk(fn):
            if isinstance(node, ast.Assert) and any(
                    _is_clock(n) or (isinstance(n, ast.Name) and n.id in timed)
                    for n in ast.walk(node.test)):
                bad.append(f"{path.name}:{node.lineno} asserts on the wall clock")
    assert not bad, bad


def test_the_rules_see_what_they_forbid(tmp_path):
    """The two checks above fail on the patterns they exist for."""
    src = tmp_path / "test_bad.py"
    src.write_text("import subprocess, time\n"
                   "def test_a():\n    subprocess.run(['true'])\n"
                   "def test_b():\n    p = subprocess.Popen(['true'])\n    p.wait()\n"
                   "def test_c():\n    t0 = time.monotonic()\n    x = time.monotonic() - t0\n"
                   "    assert x < 30\n")
    with pytest.raises(AssertionError, match="without timeout="):
        test_every_subprocess_has_a_timeout_and_is_killed(src)
    with pytest.raises(AssertionError, match="wall clock"):
        test_no_assertion_reads_the_wall_clock(src)

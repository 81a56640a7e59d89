"""Shared fixtures: where the spec and AUTO-07p's golden files live.

The spec directory is ``$ABHV_SPEC_DIR`` if set, else ``shared/spec`` beside
the repository clone (repo_root/../shared/spec), which is how CI lays it out.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def _spec_dir() -> Path:
    env = os.environ.get("ABHV_SPEC_DIR")
    if env:
        return Path(env).resolve()
    return REPO_ROOT.parent / "shared" / "spec"


@pytest.fixture(scope="session")
def spec_dir() -> Path:
    """shared/spec (AUTO_FORMATS.md, MODEL.md, auto07p_examples/)."""
    d = _spec_dir()
    if not d.is_dir():
        pytest.skip(f"spec directory {d} not found (set ABHV_SPEC_DIR)")
    return d


@pytest.fixture(scope="session")
def examples_dir(spec_dir: Path) -> Path:
    """shared/spec/auto07p_examples: AUTO-07p's own c./b./s./d./out. files."""
    d = spec_dir / "auto07p_examples"
    if not d.is_dir():
        pytest.skip(f"golden files {d} not found")
    return d


AUTO_PY = "/usr/lib/auto-07p/python"


@pytest.fixture
def auto_parsers(monkeypatch):
    if not os.path.isdir(os.path.join(AUTO_PY, "auto")):
        pytest.skip("AUTO-07p's Python parsers are not installed")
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

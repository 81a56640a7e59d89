"""Shared fixtures: where the spec and AUTO-07p's golden files live.

The spec directory is ``$ABHV_SPEC_DIR`` if set, else ``shared/spec`` beside
the repository clone (repo_root/../shared/spec), which is how CI lays it out.
"""
from __future__ import annotations

import os
from pathlib import Path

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

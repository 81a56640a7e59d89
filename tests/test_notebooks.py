"""The notebooks of examples/notebooks/ execute from top to bottom without an error
(nbclient, a fresh ipykernel), so they never rot.  Their own cells assert the numbers
they show (the Hopf point at b = 2, Case 2's Hopf point near phi = 0.80, the NetCDF
round trip, the traced model's diagram).  The executed copy is not written back."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((REPO / "examples" / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks():
    assert {p.name for p in NOTEBOOKS} >= {"brusselator.ipynb", "abhv_cases_1_2.ipynb"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch):
    nb = nbformat.read(path, as_version=4)
    # the kernel is a new process: it finds this checkout's package through PYTHONPATH;
    # it draws with Jupyter's inline backend, as a user's notebook does
    src = str(REPO / "src")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [src] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    monkeypatch.delenv("MPLBACKEND", raising=False)
    client = nbclient.NotebookClient(nb, timeout=300, startup_timeout=120,
                                     kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    try:
        client.execute()          # raises CellExecutionError naming the failing cell
    finally:
        # execute() shuts its kernel down itself; this covers an interrupted start
        km = getattr(client, "km", None)
        if km is not None and km.has_kernel:
            km.shutdown_kernel(now=True)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    # every labelled-point table rendered as HTML
    html = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
            if "text/html" in o.get("data", {})]
    assert html
    # and every plot reached the notebook as an inline image
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if "image/png" in o.get("data", {})]
    plotting = [c for c in nb.cells if c.cell_type == "code"
                and (".plot(" in c.source or "plot_solutions(" in c.source)]
    assert len(images) >= len(plotting) > 0

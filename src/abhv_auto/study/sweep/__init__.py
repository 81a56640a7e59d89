"""Studies beyond one run: parameter grids and Monte Carlo samples of a base run
sequence, each variant a task on dask.distributed, results as one table.

    from abhv_auto.study.sweep import sweep, load_study
    res = sweep("examples/studies/demo_aero.toml", workers=2, outdir="out/sweep")
    res.points      # pandas DataFrame: variant x labelled point
"""
from .driver import SweepResult, local_cluster, sweep
from .spec import Distribution, RunSpec, Study, StudyError, Variant, load_study

__all__ = ["sweep", "SweepResult", "local_cluster", "Study", "RunSpec", "Distribution",
           "Variant", "StudyError", "load_study"]

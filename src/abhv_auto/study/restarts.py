"""Where the paper's runs restart: the Case 1 points they mean, by value.

c.case2a says IRS = 'UZ1' and c.case3a 'UZ2': right for the nominal vehicle,
whose level trim (delta_e = 12.5466 deg at phi = 0.268) lies above 12.5, so
that case1a, going toward smaller delta_e, meets 12.5 first and 8.79 second.
For a vehicle whose trim lies below 12.5 the first UZ is the 8.79 point and a
positional restart silently computes Case 3 instead of Case 2.  So every study
(abhv-auto cases, sweeps) names the point: delta_e and the branch (alpha
inside the model's validity range, |alpha| <= 10 deg, tells the level-trim
branch from the inverted one at the same delta_e, alpha -15 .. -23 deg) and
the engine verifies that exactly one labelled point matches
(engine/selection.py; ``run(..., restart_at=...)``).
"""
from __future__ import annotations

from typing import Any, Dict

__all__ = ["CASE_STARTS", "LEVEL_BRANCH_ALPHA_DEG"]

#: alpha [deg] of the level-trim branch: the validity range of vehicle.model.VALIDITY
LEVEL_BRANCH_ALPHA_DEG = (-10.0, 10.0)

_AT_12_5 = {"de": 12.5, "alpha_deg": LEVEL_BRANCH_ALPHA_DEG}
_AT_8_79 = {"de": 8.79, "alpha_deg": LEVEL_BRANCH_ALPHA_DEG}
#: the second Case 3 branch starts on the lower (inverted) Case 1 sheet, alpha ~ -15.8 deg
_AT_8_79_LOWER = {"de": 8.79, "alpha_deg": (-30.0, -10.0)}

#: run name -> the restart point it means (names of the constants files' parnames)
CASE_STARTS: Dict[str, Dict[str, Any]] = {
    "case2a": _AT_12_5, "case2b": _AT_12_5,   # Case 2: delta_e = 12.5 deg
    "case3a": _AT_8_79, "case3b": _AT_8_79,   # Case 3: delta_e = 8.79 deg, alpha ~ 0
    "case3c": _AT_8_79_LOWER, "case3d": _AT_8_79_LOWER,  # Case 3's second branch
    "case5s": _AT_8_79,                       # Case 5: Case 1 again from 8.79 to the fold
}

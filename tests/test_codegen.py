"""The generated C user file: structure, determinism, warning-free compilation (ours + stock header)."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from abhv_auto.vehicle import codegen
from abhv_auto.engine.build import csrc_dir
from abhv_auto.vehicle.model import Parameters

STOCK_HEADER = Path("/usr/include/auto_f2c.h")
SCHEDULE = ([0.0, 4.0, 8.0, 12.0, 16.0], [0.15, 0.22, 0.31, 0.42, 0.6])
VARIANTS = {"both": {}, "ndim4": {"ndim": 4}, "ndim5": {"ndim": 5}, "schedule": {"schedule": SCHEDULE}}


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    d = tmp_path_factory.mktemp("gen")
    return {k: codegen.write_model_c(d / f"abhv_{k}.c", **kw) for k, kw in VARIANTS.items()}


def _compile(src: Path, include: str, out: Path):
    cmd = ["gcc", "-std=gnu17", "-Wall", "-Wextra", "-c", str(src), "-o", str(out)]
    if include:
        cmd.insert(1, "-I" + include)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_compiles_warning_free_against_our_header(sources, variant, tmp_path):
    r = _compile(sources[variant], str(csrc_dir() / "include"), tmp_path / "x.o")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    # the six routines and the user table are there
    nm = subprocess.run(["nm", str(tmp_path / "x.o")], capture_output=True, text=True, timeout=600).stdout
    assert re.search(r" [DR] user$", nm, re.M)
    for name in ("func", "stpnt", "bcnd", "icnd", "fopt", "pvls"):
        assert re.search(rf" t {name}$", nm, re.M), name


@pytest.mark.skipif(not STOCK_HEADER.exists(), reason="stock AUTO-07p header not installed")
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_compiles_warning_free_against_stock_auto_header(sources, variant, tmp_path):
    assert Path("/usr/include/auto-07p_config.h").exists()
    src = tmp_path / "abhv.c"  # alone in its folder: "auto_f2c.h" resolves to /usr/include
    shutil.copy(sources[variant], src)
    r = _compile(src, "", tmp_path / "x.o")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    pre = subprocess.run(["gcc", "-std=gnu17", "-E", str(src)], capture_output=True, text=True, timeout=600)
    assert "/usr/include/auto_f2c.h" in pre.stdout


def test_header_and_constants(sources):
    text = sources["both"].read_text()
    p = Parameters.default()
    assert f"Parameter set sha256: {p.content_hash()}" in text
    assert codegen.GENERATOR_VERSION in text
    assert '#include "auto_f2c.h"' in text
    for name, value in p.to_dict().items():
        assert f"static const double P_{name} = {value!r};" in text
    # full precision literals
    odd = Parameters.default().replace(m=1.0 / 3.0, rho=6.7429e-5 * (1 + 1e-15))
    t2 = codegen.generate_c(odd)
    assert f"P_m = {1.0 / 3.0!r};" in t2 and f"P_rho = {odd.rho!r};" in t2
    assert odd.content_hash() in t2 and p.content_hash() not in t2
    # exact Jacobians are printed, not finite differences
    assert "abhv_dfdu4" in text and "abhv_dfdp5" in text
    assert "dfdp[14]" in text and "dfdp[15]" not in text  # NDIM 5 writes PAR(1..3) only
    sched = sources["schedule"].read_text()
    assert "phi_sched(par[0])" in sched and "abhv_f5" not in sched
    assert "M_PI" not in text


def test_generation_is_deterministic_across_hash_seeds():
    code = ("import hashlib; from abhv_auto.vehicle.codegen import generate_c; "
            f"print(hashlib.sha256(generate_c(schedule={SCHEDULE!r}).encode()).hexdigest())")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env=dict(os.environ, PYTHONHASHSEED=s), timeout=600).stdout for s in ("0", "5")}
    assert len(outs) == 1


def test_bad_requests():
    with pytest.raises(ValueError, match="4-state"):
        codegen.generate_c(ndim=5, schedule=SCHEDULE)
    with pytest.raises(ValueError, match="ndim"):
        codegen.generate_c(ndim=3)

"""The documentation says what the code does: docs/model.md's constants are the ones
model.py runs with, docs/constants.md covers every key the parser accepts, the guide's
constants listings are the shipped example files, its Python example runs as printed,
and every relative link (and #anchor) in docs/ and the README resolves."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from abhv_auto.engine.constants import KEYS
from abhv_auto.vehicle.model import NOMINAL_TRIM, Parameters
from figcheck import assert_drawn_png  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
PAGES = sorted(DOCS.glob("*.md")) + [REPO / "README.md"]


def _code_blocks(text: str, lang: str = "") -> list:
    """The bodies of the fenced blocks whose info string is `lang` ('' = none)."""
    blocks, current, info = [], None, ""
    for line in text.splitlines(keepends=True):
        if line.startswith("```"):
            if current is None:
                current, info = [], line[3:].strip()
            else:
                if info == lang:
                    blocks.append("".join(current))
                current = None
        elif current is not None:
            current.append(line)
    return blocks


def test_model_doc_constants_are_the_codes():
    text = (DOCS / "model.md").read_text()
    params = Parameters.default()
    seen = {}
    for name, value in re.findall(r"^\| (\w+) \| ([-+0-9.e]+) \|", text, flags=re.M):
        if name in params.names():
            seen[name] = float(value)
    assert set(seen) == set(params.names()), "every parameter is documented"
    for name, value in seen.items():
        assert value == getattr(params, name), name
    # the starting point stpnt uses, printed in full
    for number in (repr(NOMINAL_TRIM.de_deg), repr(NOMINAL_TRIM.u[0]), repr(NOMINAL_TRIM.u[1])):
        assert number in text


def test_constants_doc_covers_every_accepted_key():
    text = (DOCS / "constants.md").read_text()
    missing = [k for k in KEYS if f"`{k}`" not in text]
    assert not missing, f"keys not documented: {missing}"


def test_guide_constants_listings_are_the_shipped_files():
    blocks = _code_blocks((DOCS / "guide.md").read_text())
    for name in ("c.brusselator.1", "c.brusselator.2"):
        shipped = [ln for ln in (REPO / "examples" / name).read_text().splitlines()
                   if ln and not ln.startswith("#")]
        assert "\n".join(shipped) + "\n" in blocks, f"{name} differs from the guide's listing"


def test_guide_python_example_runs_as_printed(tmp_path):
    code = next(b for b in _code_blocks((DOCS / "guide.md").read_text(), "python")
                if "c.brusselator.1" in b and "savefig" in b)
    (tmp_path / "examples").mkdir()
    for f in ("brusselator.c", "c.brusselator.1", "c.brusselator.2"):
        shutil.copy(REPO / "examples" / f, tmp_path / "examples" / f)
    (tmp_path / "example.py").write_text(code)
    r = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "Hopf at b = 2.0" in r.stdout
    assert_drawn_png(tmp_path / "out" / "brusselator.png", min_width=300, min_height=200)
    assert (tmp_path / "out" / "b.brusselator.2").is_file()


def _anchors(path: Path) -> set:
    """GitHub's heading slugs: lower case, punctuation dropped, spaces to '-'."""
    out = set()
    for title in re.findall(r"^#+ (.+)$", path.read_text(), flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")
        out.add(slug)
    return out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_resolve(page):
    text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.S | re.M)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"^[a-z]+://", target):
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        assert dest.exists(), f"{page.name}: link to missing {target}"
        if anchor and dest.suffix == ".md":
            assert anchor in _anchors(dest), f"{page.name}: no heading #{anchor} in {dest.name}"


def _public_members(cls):
    for name, member in vars(cls).items():
        if name.startswith("_") and name not in ("__getitem__", "__str__"):
            continue
        if isinstance(member, property):
            yield name, member.fget
        elif isinstance(member, (classmethod, staticmethod)):
            yield name, member.__func__
        elif callable(member):
            yield name, member


def test_every_public_name_has_a_docstring():
    import abhv_auto
    from abhv_auto.engine.results import Bifurcation, Branch, Point, Solution, SolutionFile
    from abhv_auto.vehicle.modal import Modal
    from abhv_auto.vehicle.simulate import Simulation
    from abhv_auto.vehicle.trim import Trim
    missing = [n for n in abhv_auto.__all__
               if callable(getattr(abhv_auto, n)) and not (getattr(abhv_auto, n).__doc__ or "").strip()]
    for cls in (abhv_auto.Result, abhv_auto.Constants, abhv_auto.Parameters, Point, Solution,
                SolutionFile, Branch, Bifurcation, Trim, Modal, Simulation):
        missing += [f"{cls.__name__}.{n}" for n, f in _public_members(cls)
                    if not (getattr(f, "__doc__", None) or "").strip()]
    assert not missing, f"no docstring: {missing}"
    # what a reader of the periodic example needs to know about Point.ev
    assert "Floquet multipliers" in Point.__doc__ and "eigenvalues" in Point.__doc__
    for name in ("column", "labelled", "solutions", "summary"):
        assert len(getattr(abhv_auto.Result, name).__doc__) > 60, name


def _table_after(text: str, command: str) -> list:
    """The rows (lines starting with a branch number) of the first plain block after the
    block that holds `command`: the output the guide prints for it."""
    blocks = re.findall(r"^```[^\n]*\n(.*?)^```", text, flags=re.M | re.S)   # every block, in order
    k = next(i for i, b in enumerate(blocks) if command in b)
    return [ln.rstrip() for ln in blocks[k + 1].splitlines() if re.match(r"^\s+\d+\s+\d+", ln)]


def test_guide_brusselator_tables_are_the_cli_output(tmp_path):
    """The guide's printed tables of runs 1 and 2 are what the command line prints now
    (issue 21: the run-2 table was stale)."""
    text = (DOCS / "guide.md").read_text()
    ex, out = REPO / "examples", tmp_path / "out"
    runs = [("abhv-auto run examples/c.brusselator.1",
             ["run", str(ex / "c.brusselator.1"), "-e", str(ex / "brusselator.c"), "-o", str(out)]),
            ("abhv-auto run examples/c.brusselator.2",
             ["run", str(ex / "c.brusselator.2"), "-e", str(ex / "brusselator.c"), "-s",
              str(out / "s.brusselator.1"), "-o", str(out)])]
    for command, args in runs:
        r = subprocess.run([sys.executable, "-m", "abhv_auto", *args], cwd=tmp_path,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        printed = [ln.rstrip() for ln in r.stdout.splitlines() if re.match(r"^\s+\d+\s+\d+", ln)]
        assert printed and _table_after(text, command) == printed, command

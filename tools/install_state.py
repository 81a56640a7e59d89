"""What `make setup` still has to do for one interpreter (run by tools/setup.sh).

    python tools/install_state.py pip-blocked ROOT   why pip may not install here ('' if it may)
    python tools/install_state.py missing ROOT       what is not installed yet, one per line

Run with PYTHONPATH unset and from outside the checkout, so that the answer is about the
interpreter's own site-packages, not about whatever the caller's environment puts on sys.path.
The dependency list is read from pyproject.toml ([project] dependencies + the `test` extra),
the one place it is written.
"""
from __future__ import annotations

import os
import re
import sys
import sysconfig
from pathlib import Path


def pip_blocked() -> str:
    """The reason pip cannot install into this interpreter, or '' when it can."""
    in_venv = sys.prefix != getattr(sys, "base_prefix", sys.prefix)
    marker = Path(sysconfig.get_path("stdlib")) / "EXTERNALLY-MANAGED"
    if not in_venv and marker.is_file():
        return "PEP 668: externally managed"
    try:
        import pip  # noqa: F401
    except ImportError:
        return "it has no pip"
    for key in ("purelib", "platlib", "scripts"):
        d = sysconfig.get_path(key)
        if not os.access(d, os.W_OK):
            return f"no write access to {d}"
    return ""


def requirements(root: Path) -> list[str]:
    """The distribution names of [project] dependencies and the `test` extra."""
    text = (root / "pyproject.toml").read_text()
    try:
        import tomllib
        data = tomllib.loads(text)
        reqs = list(data["project"]["dependencies"])
        reqs += data["project"].get("optional-dependencies", {}).get("test", [])
    except ImportError:  # Python < 3.11: the two lists are plain string arrays
        reqs = []
        for key in ("dependencies", "test"):
            m = re.search(rf"^{key}\s*=\s*\[(.*?)\]", text, re.S | re.M)
            if m:
                body = re.sub(r"#.*", "", m.group(1))
                reqs += re.findall(r'"([^"]+)"', body)
    return [re.match(r"[A-Za-z0-9._-]+", r).group(0) for r in reqs]


def missing(root: Path) -> list[str]:
    from importlib import metadata
    out = []
    for name in requirements(root):
        try:
            metadata.version(name)
        except metadata.PackageNotFoundError:
            out.append(name)
    want = root / "src" / "abhv_auto" / "__init__.py"
    try:
        import abhv_auto
        if Path(abhv_auto.__file__).resolve() != want.resolve():
            out.append(f"abhv_auto (installed from {Path(abhv_auto.__file__).parent}, not this checkout)")
    except ImportError:
        out.append("abhv_auto")
    scripts = Path(sysconfig.get_path("scripts"))
    if not (scripts / "abhv-auto").exists():
        out.append(f"the abhv-auto command in {scripts}")
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 3 or argv[1] not in ("pip-blocked", "missing"):
        print(__doc__, file=sys.stderr)
        return 2
    root = Path(argv[2]).resolve()
    if argv[1] == "pip-blocked":
        print(pip_blocked())
    else:
        print("\n".join(missing(root)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

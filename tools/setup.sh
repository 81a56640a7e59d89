#!/usr/bin/env bash
# One-shot set-up of a checkout (`make setup`, run by every make target): Debian packages
# (when root), then the Python dependencies of pyproject.toml ("[test]" extra included)
# and this checkout's package (editable) into the project's interpreter:
#   - .venv/bin/python if .venv/ exists;
#   - else $PY (default python3), when pip may install into it;
#   - else (PEP 668 "externally managed", e.g. Debian's /usr/bin/python3, or no write
#     access) a new .venv/ made from $PY.
# Idempotent, and quiet when everything is already there.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=$ROOT/.venv
PY=${PY:-python3}
# The Makefile exports PYTHONPATH=src: with it, `import abhv_auto` works whether or not the
# package is installed, so every check below runs without it, and outside the checkout.
unset PYTHONPATH
inpy() { (cd / && "$@"); }
log=$(mktemp /tmp/abhv_setup.XXXXXX)
trap 'rm -f "$log"' EXIT
fail() { echo "setup: $*" >&2; exit 1; }

# ---------------------------------------------------------------- Debian packages
# gfortran links user problems of the stock AUTO-07p (the test oracle); python3-venv makes
# .venv where pip may not install into python3.
have_deb() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
need_deb=()
if command -v dpkg-query >/dev/null; then
  for p in gcc make liblapack-dev libblas-dev gfortran auto-07p python3-venv; do
    have_deb "$p" || need_deb+=("$p")
  done
fi
if ((${#need_deb[@]})); then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing Debian packages: ${need_deb[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >"$log" 2>&1 || { tail -5 "$log"; echo "setup: WARNING: apt-get update failed"; }
    if ! apt-get install -y -qq "${need_deb[@]}" >"$log" 2>&1; then
      echo "setup: apt-get could not install all of: ${need_deb[*]} (trying one by one)"
      for p in "${need_deb[@]}"; do
        apt-get install -y -qq "$p" >"$log" 2>&1 || { tail -3 "$log"; echo "setup: WARNING: $p not installed"; }
      done
    fi
  else
    echo "setup: WARNING: Debian packages missing: ${need_deb[*]}; as root: apt-get install ${need_deb[*]}"
  fi
fi

# ---------------------------------------------------------------- the interpreter
if [ -x "$VENV/bin/python" ]; then
  PYBIN=$VENV/bin/python
else
  PYBIN=$("$PY" -c "import sys; print(sys.executable)" 2>/dev/null) ||
    fail "no Python interpreter '$PY' (install python3, or make PY=...)"
  why=$(inpy "$PYBIN" "$ROOT/tools/install_state.py" pip-blocked "$ROOT")
  if [ -n "$why" ]; then
    echo "setup: pip cannot install into $PYBIN ($why): using .venv"
    inpy "$PYBIN" -m venv "$VENV" >"$log" 2>&1 || {
      cat "$log"; rm -rf "$VENV"
      fail "could not create .venv with $PYBIN -m venv: install python3-venv (as root: apt-get install python3-venv), then make setup"
    }
    PYBIN=$VENV/bin/python
    echo "setup: made .venv; run \`. .venv/bin/activate\` to get abhv-auto on PATH"
  fi
fi

# ---------------------------------------------------------------- Python packages
todo=$(inpy "$PYBIN" "$ROOT/tools/install_state.py" missing "$ROOT")
if [ -n "$todo" ]; then
  echo "setup: installing into $PYBIN: $(echo "$todo" | paste -sd, - | sed 's/,/, /g')"
  inpy "$PYBIN" -m pip install -q --disable-pip-version-check -e "$ROOT[test]" >"$log" 2>&1 || {
    tail -20 "$log"; fail "pip install -e '$ROOT[test]' failed with $PYBIN (output above)"
  }
  # pyenv reaches an interpreter's scripts through shims made by `pyenv rehash`
  case "$PYBIN" in */.pyenv/*) command -v pyenv >/dev/null && pyenv rehash || true ;; esac
  todo=$(inpy "$PYBIN" "$ROOT/tools/install_state.py" missing "$ROOT")
  [ -z "$todo" ] || fail "still missing after pip install with $PYBIN: $todo"
fi
inpy "$PYBIN" -m abhv_auto --help >/dev/null 2>"$log" || { cat "$log"; fail "$PYBIN -m abhv_auto --help fails"; }
# The kernel library, built once per kernel content (a new equations file then costs
# one small compile and one link); quiet and instant when it is already in the cache.
PYTHONPATH="$ROOT/src${PYTHONPATH:+:$PYTHONPATH}" "$PYBIN" -c \
  "from abhv_auto.engine.build import kernel_library; kernel_library()" \
  || echo "setup: WARNING: the kernel library did not build (see the message above)"

#!/usr/bin/env bash
# One-shot set-up for a fresh Debian machine: system packages (when root),
# Python packages, and the package itself (editable).  Idempotent and quiet
# when everything is already there.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-python3}

need_deb=()
have_deb() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
for p in gcc make liblapack-dev libblas-dev gfortran auto-07p; do
  have_deb "$p" || need_deb+=("$p")
done
if ((${#need_deb[@]})); then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing Debian packages: ${need_deb[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null 2>&1 || true
    # auto-07p is the test oracle; the project still works without it.
    apt-get install -y -qq "${need_deb[@]}" >/dev/null 2>&1 || {
      echo "setup: apt-get could not install all of: ${need_deb[*]} (retrying one by one)"
      for p in "${need_deb[@]}"; do apt-get install -y -qq "$p" >/dev/null 2>&1 || echo "setup: WARNING: $p not installed"; done
    }
  else
    echo "setup: WARNING: missing Debian packages (${need_deb[*]}) and not root: install them yourself"
  fi
fi

if ! "$PY" -c "import numpy, scipy, matplotlib, cffi, sympy, pytest" >/dev/null 2>&1; then
  echo "setup: installing Python packages"
  "$PY" -m pip install -q --disable-pip-version-check numpy scipy matplotlib cffi sympy pytest 2>&1 | grep -v -i "warning" || true
fi
# The package must be the one in THIS checkout (a clone elsewhere may have been installed before).
here="$(pwd)/src/abhv_auto/__init__.py"
there=$("$PY" -c "import abhv_auto; print(abhv_auto.__file__)" 2>/dev/null || true)
if [ "$there" != "$here" ]; then
  echo "setup: installing abhv_auto from $(pwd) (editable)"
  "$PY" -m pip install -q --disable-pip-version-check --no-deps -e . 2>&1 | grep -v -i "warning" || true
fi
"$PY" -c "import numpy, scipy, matplotlib, cffi, sympy, pytest, abhv_auto" || { echo "setup: Python packages missing after install"; exit 1; }
# The kernel library, built once per kernel content (a new equations file then costs
# one small compile and one link); quiet and instant when it is already in the cache.
PYTHONPATH="$(pwd)/src${PYTHONPATH:+:$PYTHONPATH}" "$PY" -c \
  "from abhv_auto.engine.build import kernel_library; kernel_library()" \
  || echo "setup: WARNING: the kernel library did not build (see the message above)"

#!/bin/sh
# Known-answer harness of the periodic-orbit (IPS = 2) kernel.
#
#   tests/c/run_bvp.sh           build (-O2, -Wall -Wextra) and run every check,
#                                then again under -fsanitize=address,undefined
#   tests/c/run_bvp.sh fast      the -O2 pass only
#
# Each binary links every csrc C file with ONE user file: tests/c/hopf_nf.c
# (Hopf normal form, BP / PD / TR models, error paths, benchmark),
# examples/ab.c (c.ab.2) and examples/lor.c (c.lor.2).  Exit status 0 iff
# every check passed.  Binaries go to $OUT (default /tmp/abk_run_bvp).
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${OUT:-/tmp/abk_run_bvp}
mkdir -p "$out"
cc=${CC:-gcc}
common="-std=gnu17 -Wall -Wextra -I$root/csrc/include -I$root/csrc -DABK_GOLDEN_DIR=\"$root/tests/data/auto07p\""
libs="-llapack -lblas -lm"
status=0

build() {  # name flags user-file
    # shellcheck disable=SC2086
    $cc $2 $common "$root"/csrc/*.c "$3" "$here/run_bvp.c" $libs -o "$out/$1" || {
        echo "BUILD FAILED: $1"
        status=1
        return 1
    }
}

run() {  # binary args...
    bin=$1
    shift
    echo "== $bin $*"
    if ! timeout 600 "$out/$bin" "$@"; then
        status=1
    fi
}

pass() {  # suffix flags
    sfx=$1
    flags=$2
    build "hopf$sfx" "$flags" "$here/hopf_nf.c" &&
        for t in selftest hopf bp pd tr errors; do run "hopf$sfx" "$t"; done
    if [ -f "$root/examples/ab.c" ]; then
        build "ab$sfx" "$flags" "$root/examples/ab.c" && run "ab$sfx" ab 20 && run "ab$sfx" ab 100
    else
        echo "SKIP ab: examples/ab.c not found"
    fi
    if [ -f "$root/examples/lor.c" ]; then
        build "lor$sfx" "$flags" "$root/examples/lor.c" && run "lor$sfx" lor
    else
        echo "SKIP lor: examples/lor.c not found"
    fi
}

pass "" "-O2 -g"
# (run_bvp bench prints the cost per step for NTST 25..400: timing, not a check, so not here)
if [ "${1:-}" != "fast" ]; then
    export ASAN_OPTIONS=detect_leaks=1
    export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
    pass "_asan" "-O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer"
fi
if [ $status -eq 0 ]; then echo "run_bvp.sh: ALL PASSED"; else echo "run_bvp.sh: FAILURES"; fi
exit $status

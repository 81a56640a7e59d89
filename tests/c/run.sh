#!/usr/bin/env bash
# Known-answer checks of the algebraic kernel (IPS 0/1), built with
# AddressSanitizer + UndefinedBehaviorSanitizer.  Exits non-zero on any
# failed check, sanitizer report, or compiler warning in the kernel.
#
#   tests/c/run.sh            # ASan/UBSan build (default)
#   SAN=0 tests/c/run.sh      # plain -O2 build (faster; timing numbers meaningful)
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
OUT=${OUT:-$(mktemp -d /tmp/abk_tests.XXXXXX)}
G=$ROOT/tests/data/auto07p    # AUTO-07p's own runs of the demo problems
PY=${PY:-python3}

CFLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined"
if [ "${SAN:-1}" = "0" ]; then CFLAGS="-O2"; fi
CFLAGS="$CFLAGS -Wall -Wextra -std=gnu17 -Icsrc/include -Icsrc"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:exitcode=99
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

mkdir -p "$OUT"
fail=0
note() { printf '%s\n' "$*"; }

# The kernel's AE files must compile without warnings with the project flags.
for f in csrc/work.c csrc/usercall.c csrc/events.c csrc/linalg.c csrc/newton.c \
         csrc/cont_ae.c csrc/testfn.c csrc/stepctl.c csrc/cont_loci.c csrc/lyapunov.c; do
    gcc -O2 -Wall -Wextra -Werror -std=gnu17 -fPIC -Icsrc/include -Icsrc -c "$f" -o "$OUT/k.o" \
        || { note "FAIL: warnings/errors compiling $f"; fail=1; }
done

# kernel (all of csrc/, as the model library is built) and driver, compiled once
mkdir -p "$OUT/obj"
KOBJS=""
for f in csrc/*.c tests/c/run_ae.c; do
    o="$OUT/obj/$(basename "$f" .c).o"
    gcc $CFLAGS -c "$f" -o "$o" 2>>"$OUT/build_kernel.txt" || { note "FAIL: compile $f"; fail=1; }
    KOBJS="$KOBJS $o"
done

build() {   # build NAME USERFILE [extra flags]
    local name=$1 user=$2; shift 2
    gcc $CFLAGS "$@" $KOBJS "$user" -llapack -lblas -lm -o "$OUT/run_$name" \
        2>"$OUT/build_$name.txt" || { note "FAIL: build $name"; cat "$OUT/build_$name.txt"; fail=1; return 1; }
}

run() {     # run LABEL EXE ARGS...
    local label=$1 exe=$2; shift 2
    # (timeout: a hung run fails its check instead of stopping the harness)
    if timeout 600 "$OUT/run_$exe" "$@" --quiet >"$OUT/$label.log" 2>&1; then
        note "ok    $label"
    else
        note "FAIL  $label (log: $OUT/$label.log)"
        grep -E "CHECK FAIL|!!|GOLDEN:|ERROR|runtime error|Sanitizer" "$OUT/$label.log" | head -20
        fail=1
    fi
}

build ab examples/ab.c
build lor examples/lor.c
build pf examples/pf.c
build ab8 examples/ab8.c
build jump tests/c/jump.c
build sqrtend tests/c/sqrtend.c
build hopf2 tests/c/hopf2.c
build hopf2b tests/c/hopf2.c -DHOPF_BACK

# AUTO's demo runs: golden b. files (same sections, same special points in
# the same order, same PT numbers and stability signs) and the known answers
# (--golden-rows: the row-by-row |dPAR| + |dL2| bound, 2x what each run reaches: AUTO's
# EPSS-located special points (ab1 2.6e-5 at its LP and HB), its printed digits elsewhere)
run ab1-golden      ab  ab1  --golden "$G/ab/b.ab.1"   --golden-rows 5e-5 --check
run lor1-golden     lor lor1 --golden "$G/lor/b.lor.1" --golden-rows 8e-6 --check
run pf-golden       pf  pf   --golden "$G/pf/b.pf"     --golden-rows 2e-7 --check
run ab8-golden      ab8 ab8  --golden "$G/ab8/b.ab8.1" --golden-rows 6e-8 --check
# Jacobian modes, IPS = 0, detection switches, labels and stops
run ab1-jac1        ab  ab1 JAC=1  --check
run ab1-jacm1       ab  ab1 JAC=-1 --check
run ab1-ips0        ab  ab1 IPS=0  --types 9,2,2,9
run ab1-sp-lp0      ab  ab1 SP=2:0 --types 9,3,9
run ab1-sp-hb0      ab  ab1 SP=3:0 --types 9,2,2,9
run ab1-ilp0        ab  ab1 ILP=0  --types 9,3,9
run ab1-stop-hb1    ab  ab1 STOP=3:1 --types 9,2,2,3
run ab1-npr20       ab  ab1 NPR=20 --types 9,4,2,4,4,2,4,3,9
run ab1-nmx5        ab  ab1 NMX=5  --types 9,9
run ab1-dsmax1      ab  ab1 DSMAX=1.0 RL1=0.2 --types 9,2,2,3,9
run lor1-uzstop     lor lor1 UZR=-1:24 --types 9,-4
run pf-ds-neg       pf  pf DS=-0.1 --types 9,9
run pf-mxbf-1dir    pf  pf MXBF=-5 --sections 2
# restarts: from an LP with its stored direction, backwards from the HB,
# branch switching at a BP record (ISW = -1)
run ab1-restart-lp  ab  ab1 --restart 2 --types 2,3,9
run ab1-restart-hb  ab  ab1 --restart 4 DS=-0.01 --types 2,2,9
run pf-isw-1        pf  pf  --restart 2 ISW=-1 MXBF=0 --types 9 --sections 1
run lor1-restart-uz lor lor1 --restart 2 --types 3,9
# two Hopf points inside one step (same direction, and out-and-back)
run hopf2-same      hopf2  hopf2 --check
run hopf2-back      hopf2b hopf2 --check
# error paths: MX below DSMIN, NaN from func
run jump-mx         jump    jump    --status 1
run sqrt-nonfinite  sqrtend sqrtend --status -3 --msg "func returned a non-finite value: F(1)"

# ABHV Case 1 (constants/c.case1a): the fold with a Hopf point on each side,
# which the stock AUTO-07p misses at DSMAX = 0.2.  Needs the Python code
# generator for the model file.
if "$PY" -c "from abhv_auto.vehicle.codegen import write_model_c; write_model_c('$OUT/abhv.c')" 2>"$OUT/codegen.txt"; then
    build abhv "$OUT/abhv.c" && {
        run case1a       abhv case1a --check
        run case1a-ds2   abhv case1a DSMAX=2 --check
        run case1b       abhv case1b --check
    }
else
    note "FAIL  case1a: the code generator did not run ($PY): $(tail -1 "$OUT/codegen.txt")"
    fail=1
fi

if [ $fail -ne 0 ]; then note "SOME CHECKS FAILED (logs in $OUT)"; exit 1; fi
note "ALL CHECKS PASSED (logs in $OUT)"

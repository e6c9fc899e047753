#!/usr/bin/env bash
# Side-by-side timings of saltation-powerlaw against the C library plfit 0.9.4
# (Debian libplfit-dev) and, when it is installed, Python powerlaw 2.0 (PyPI
# `powerlaw`; runs up to PY_MAX values, default 10000, since its scan is
# O(n^2) in Python: ~330 s at n = 1e5), on identical samples, in one run.
#
#   bash benches/powerlaw/compare_plfit.sh            # n = 1e3, 1e4, 1e5
#   NS="1000 10000" bash benches/powerlaw/compare_plfit.sh
#
# Needs gcc, libplfit-dev and python3 (only to write the samples). plfit's
# exhaustive (linear) scan is O(n^2); it runs up to PLFIT_LINEAR_MAX values
# (default 100000), above that only its approximate stratified search.
# Columns: wall seconds of the fit alone (file reading excluded on both sides).
set -euo pipefail
cd "$(dirname "$0")/../.."
NS=${NS:-"1000 10000 100000"}
PLFIT_LINEAR_MAX=${PLFIT_LINEAR_MAX:-100000}
PY_MAX=${PY_MAX:-10000}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
gcc -O2 -o "$work/plfit_driver" benches/powerlaw/plfit_driver.c -lplfit -lm
cargo build -q --release -p saltation-powerlaw --example fit_file
ours=target/release/examples/fit_file
for n in $NS; do
  python3 - "$n" "$work/c$n.txt" <<'PY'
import random, sys
n = int(sys.argv[1]); random.seed(n)
with open(sys.argv[2], "w") as f:
    f.write("".join("%.17g\n" % ((1 - random.random()) ** (-1 / 1.5)) for _ in range(n)))
PY
done
printf "%-34s %10s %12s %12s %s\n" "case" "seconds" "xmin" "alpha" "ratio (peer/ours)"
row() { printf "%-34s %10s %12.6g %12.8g %s\n" "$1" "$2" "$3" "$4" "${5:-}"; }
for n in $NS; do
  read -r ox oa _ _ _ _ os _ _ < <("$ours" c clauset 2 "$work/c$n.txt")
  row "ours exhaustive (Clauset KS) n=$n" "$os" "$ox" "$oa"
  read -r tx ta _ _ _ _ ts _ _ < <("$ours" c two-sided 10 "$work/c$n.txt")
  row "ours exhaustive (two-sided) n=$n" "$ts" "$tx" "$ta"
  if [ "$n" -le "$PLFIT_LINEAR_MAX" ]; then
    read -r px pa _ _ _ ps _ < <("$work/plfit_driver" c linear 0 1 "$work/c$n.txt")
    row "plfit linear (exhaustive) n=$n" "$ps" "$px" "$pa" "$(python3 -c "print(f'{$ps/$os:.1f}x')")"
  fi
  read -r sx sa _ _ _ ss _ < <("$work/plfit_driver" c stratified 0 1 "$work/c$n.txt")
  row "plfit stratified (approx.) n=$n" "$ss" "$sx" "$sa" "$(python3 -c "print(f'{$ss/$os:.1f}x')")"
  if [ "$n" -le "$PY_MAX" ] && python3 -c "import powerlaw" 2>/dev/null; then
    read -r yx ya ys < <(python3 - "$work/c$n.txt" <<'PY'
import sys, time, warnings
import numpy as np, powerlaw
warnings.filterwarnings("ignore")
x = np.loadtxt(sys.argv[1])
t = time.perf_counter()
f = powerlaw.Fit(x, discrete=False, verbose=False)
s = time.perf_counter() - t
print(f.xmin, f.alpha, f"{s:.6f}")
PY
)
    row "python powerlaw 2.0 n=$n" "$ys" "$yx" "$ya" "$(python3 -c "print(f'{$ys/$ts:.1f}x vs two-sided')")"
  fi
done
# Bootstrap p, n = 1e3 (plfit's exact method with its linear scan; ours with the Clauset KS).
n1=$(echo $NS | awk '{print $1}')
for reps in 100 2500; do
  read -r _ _ _ _ _ _ _ op ob < <("$ours" c clauset 2 "$work/c$n1.txt" "$reps" 1)
  row "ours bootstrap $reps reps n=$n1" "$ob" 0 "$op"
  read -r _ _ _ _ pp _ pb < <("$work/plfit_driver" c linear "$reps" 1 "$work/c$n1.txt")
  row "plfit bootstrap $reps reps n=$n1" "$pb" 0 "$pp" "$(python3 -c "print(f'{$pb/$ob:.1f}x')")"
done
echo "(alpha column of the bootstrap rows: the p-value)"

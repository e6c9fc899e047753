#!/bin/bash
# The sleeping tables of docs/performance.md (## saltation-dem), one invocation:
# sleeping off (`run` and a loop of `step`), a nearly awake bed with sleeping on,
# the settling table (S = 5 000 / 60 000 / 150 000 damped settling steps) and fixed
# awake fractions. One thread; prints one line per run: label, awake at end,
# particle-steps per CPU-second (M), per wall second (M), max speed at end, CPU s.
#
# Usage (from the workspace root): benches/lammps/sleep_table.sh [OTHER_BED_BENCH]
# OTHER_BED_BENCH: a bed_bench binary of another build (e.g. main's) to alternate with.
set -e
cargo build --release -q -p saltation-dem --example bed_bench
NEW=target/release/examples/bed_bench
OTHER=${1:-}
BED=../shared/data/bed20k.csv
run() {
  label=$1; bin=$2; shift 2
  echo -n "$label "
  $bin --bed $BED --json --threads 1 "$@" | python3 -c "import json,sys; d=json.load(sys.stdin); print(d['awake_at_end'], round(d['particle_steps_per_cpu_s']/1e6,2), round(d['particle_steps_per_s']/1e6,2), d['max_speed_at_end'], round(d['cpu_s'],3))"
}
date -u; uptime
for r in 1 2; do
  [ -n "$OTHER" ] && run off_other $OTHER --particles 20000 --steps 2000
  run off_run $NEW --particles 20000 --steps 2000
  run off_steploop $NEW --particles 20000 --steps 2000 --step-loop
done
for r in 1 2; do
  [ -n "$OTHER" ] && run settle0_other $OTHER --particles 20000 --steps 1000 --sleep --settle-steps 0
  run settle0 $NEW --particles 20000 --steps 1000 --sleep --settle-steps 0
  run settle0_off_steploop $NEW --particles 20000 --steps 1000 --step-loop
done
for s in 5000 60000 150000; do
  [ -n "$OTHER" ] && run sleep_${s}_other $OTHER --particles 20000 --steps 4000 --sleep --settle-steps $s
  run sleep_$s $NEW --particles 20000 --steps 4000 --sleep --settle-steps $s
  run off_run_after_$s $NEW --particles 20000 --steps 4000
  run off_steploop_after_$s $NEW --particles 20000 --steps 4000 --step-loop
done
for f in 0.05 0.35 0.55 0.8 0.95; do
  run frac_$f $NEW --particles 20000 --steps 1000 --asleep-fraction $f
done
run off_steploop_end $NEW --particles 20000 --steps 1000 --step-loop
date -u; uptime

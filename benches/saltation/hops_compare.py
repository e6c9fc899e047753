"""Row-by-row comparison of two runs' hop records, for a change of the hop
observer that must leave the dynamics alone.

    python3 benches/saltation/hops_compare.py OLD_OUT NEW_OUT [T_MAX]

OLD_OUT and NEW_OUT are `saltation simulate --out` folders of the same
scene and seed. Hops (rows of hops.csv, keyed by particle and lift-off
time) that end before T_MAX s (default: the shorter run's camera record)
are compared: those only in the old run, only in the new one, and those
whose fields differ. Also checks that camera.csv and series.csv agree over
their common length, which is what says the dynamics did not change.
"""
import csv
import sys


def hops(folder, t_max):
    with open(f"{folder}/hops.csv") as f:
        return [r for r in csv.DictReader(f)
                if float(r["lift_off_time"]) + float(r["duration"]) < t_max - 0.01]


def last_time(folder):
    with open(f"{folder}/camera.csv") as f:
        rows = list(csv.reader(f))
    return float(rows[-1][0])


def describe(r):
    return (f"particle {r['particle']} at {float(r['lift_off_time']):.5f} s, "
            f"lift-off {float(r['lift_off_speed']):.2e} m/s, impact {float(r['impact_speed']):.2e} m/s")


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    old_dir, new_dir = sys.argv[1], sys.argv[2]
    t_max = float(sys.argv[3]) if len(sys.argv) > 3 else min(last_time(old_dir), last_time(new_dir))
    key = lambda r: (r["particle"], r["lift_off_time"])
    old = {key(r): r for r in hops(old_dir, t_max)}
    new = {key(r): r for r in hops(new_dir, t_max)}
    gone = [old[k] for k in old if k not in new]
    added = [new[k] for k in new if k not in old]
    changed = [k for k in old if k in new and old[k] != new[k]]
    print(f"hops ending before {t_max} s: {len(old)} -> {len(new)}; "
          f"only in the old {len(gone)}, only in the new {len(added)}, changed {len(changed)}")
    for r in gone:
        print("  only old:", describe(r))
    for r in added:
        print("  only new:", describe(r))
    for k in changed:
        print("  changed: ", describe(old[k]), "->", describe(new[k]))
    for name in ("camera.csv", "series.csv"):
        with open(f"{old_dir}/{name}") as f:
            a = f.read().splitlines()
        with open(f"{new_dir}/{name}") as f:
            b = f.read().splitlines()
        n = min(len(a), len(b))
        print(f"{name}: first {n} lines {'identical' if a[:n] == b[:n] else 'DIFFER'}")


if __name__ == "__main__":
    main()

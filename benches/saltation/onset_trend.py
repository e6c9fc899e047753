#!/usr/bin/env python3
"""Does the burst rate of a record change over the record? A Laplace trend test
of the onsets after each record's first burst, on the quiet-time clock.

Each record (a run's `camera.csv`) is detected by `saltation bursts` with the
rule of docs/validation.md (`--time-column --threshold 0 --gap 0.25
--from-rest`). After the end of the first burst, the quiet time accumulated up
to each later onset is divided by the record's whole quiet time after its first
burst (the censored quiet at the end included). If onsets come at a rate that
is constant in quiet time (a Poisson process on that clock), these fractions
are independent and uniform on [0, 1] given their number n, and

    Z = (sum of the fractions - n/2) / sqrt(n/12)

is close to standard normal (Laplace's test; exact for the sum's mean and
variance, normal from n of about 5). Z < 0: the onsets come early, the rate
falls over the record; Z > 0: it rises. Records are pooled by pooling their
fractions.

Beside each camera.csv the run's series.csv, if there, gives the bed height h0
(solid-fraction rule) averaged over the record's first and last tenth, in grain
diameters (metadata.json's scene diameter): a bed whose surface settles lower
over the record shows it there.

    cargo build --release -p saltation
    python3 benches/saltation/onset_trend.py target/release/saltation out_s7/camera.csv out_s8/camera.csv
"""
import csv
import json
import math
import os
import subprocess
import sys


def bed_height_drift(camera):
    """Mean h0 (D) over the first and the last tenth of the record, or None."""
    folder = os.path.dirname(camera)
    series, meta = os.path.join(folder, "series.csv"), os.path.join(folder, "metadata.json")
    if not (os.path.exists(series) and os.path.exists(meta)):
        return None
    with open(meta) as f:
        diameter = json.load(f)["scene"]["diameter"]
    times, heights = [], []
    with open(series) as f:
        for row in csv.DictReader(f):
            times.append(float(row["time"]))
            heights.append(float(row["bed_height"]))
    if len(times) < 20:
        return None
    tenth = (times[-1] - times[0]) / 10
    first = [h for t, h in zip(times, heights) if t < times[0] + tenth]
    last = [h for t, h in zip(times, heights) if t >= times[-1] - tenth]
    return sum(first) / len(first) / diameter, sum(last) / len(last) / diameter


def fractions(binary, camera):
    out = subprocess.run(
        [binary, "bursts", camera, "--time-column", "--threshold", "0", "--gap", "0.25",
         "--from-rest", "--json"],
        capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    bursts = d["bursts"]
    quiet_after = d["between_bursts"]["quiet_time"]
    q, u = 0.0, []
    for prev, nxt in zip(bursts, bursts[1:]):
        q += nxt["start"] - prev["end"]
        u.append(q / quiet_after)
    return u, quiet_after


def laplace(u):
    n = len(u)
    z = (sum(u) - n / 2) / math.sqrt(n / 12)
    return z, math.erfc(abs(z) / math.sqrt(2))


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    binary, cameras = sys.argv[1], sys.argv[2:]
    pooled = []
    for camera in cameras:
        u, quiet = fractions(binary, camera)
        if not u:
            print(f"{camera}: no onset after the first burst ({quiet:.0f} s of quiet after it)")
            continue
        z, p = laplace(u)
        drift = bed_height_drift(camera)
        h0 = "" if drift is None else f"; h0 {drift[0]:.3f} D in the first tenth, {drift[1]:.3f} D in the last"
        print(f"{camera}: {len(u)} onsets after the first burst in {quiet:.0f} s of quiet; "
              f"fractions {' '.join(f'{x:.2f}' for x in u)}; Z = {z:+.2f} (p = {p:.2g}){h0}")
        pooled += u
    if pooled:
        z, p = laplace(pooled)
        early = sum(1 for x in pooled if x < 0.5)
        print(f"pooled: {len(pooled)} onsets, {early} in the first half of their record's quiet "
              f"time; Z = {z:+.2f}, two-sided p = {p:.2g}")


if __name__ == "__main__":
    main()

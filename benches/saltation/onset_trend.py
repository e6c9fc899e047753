#!/usr/bin/env python3
"""Does the burst rate of a record change over the record? Laplace's trend
test of the onsets after each record's first burst, on the quiet-time clock,
beside the drift of the bed height over each record.

The test is `saltation bursts`' `onset_trend` (saltation_bursts::trend: the
onsets after each record's first burst, as fractions of that record's quiet
time after it, uniform under a constant rate; Z = (sum - n/2) / sqrt(n/12),
Z < 0 when the rate falls; exact Irwin-Hall p-value up to n = 20). Each
record (a run's `camera.csv`) is detected with the rule of docs/validation.md
(`--time-column --threshold 0 --gap 0.25 --from-rest`), and records are
pooled by pooling their fractions.

Beside each camera.csv the run's series.csv, if there, gives the bed height h0
(solid-fraction rule) averaged over the record's first and last tenth, in grain
diameters (metadata.json's scene diameter): a bed whose surface settles lower
over the record shows it there.

    cargo build --release -p saltation
    python3 benches/saltation/onset_trend.py target/release/saltation out_s7/camera.csv out_s8/camera.csv
"""
import csv
import json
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


def trend(binary, cameras):
    """The pooled test and each record's, from one `saltation bursts` call."""
    out = subprocess.run(
        [binary, "bursts", *cameras, "--time-column", "--threshold", "0", "--gap", "0.25",
         "--from-rest", "--json"],
        capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    if len(cameras) == 1:
        return d["onset_trend"], [d["onset_trend"]]
    return d["onset_trend"], [r["onset_trend"] for r in d["records"]]


def describe(t):
    if "error" in t:
        return t["error"]
    return (f"{t['onsets']} onsets after the first burst, {t['early']} in the first half of the "
            f"quiet time after it; fractions {' '.join(f'{x:.2f}' for x in t['fractions'])}; "
            f"Z = {t['z']:+.2f}, two-sided p = {t['p_value']:.2g}{lewis_robinson(t)}")


def lewis_robinson(t):
    lr = t.get("lewis_robinson", {})
    if "cv" not in lr:
        return ""
    return (f"; Lewis-Robinson (CV of the {lr['waits']} waits {lr['cv']:.2f}): "
            f"Z = {lr['z']:+.2f}, p = {lr['p_value']:.2g}")


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    binary, cameras = sys.argv[1], sys.argv[2:]
    pooled, per_record = trend(binary, cameras)
    for camera, t in zip(cameras, per_record):
        drift = bed_height_drift(camera)
        h0 = "" if drift is None else f"; h0 {drift[0]:.3f} D in the first tenth, {drift[1]:.3f} D in the last"
        print(f"{camera}: {describe(t)}{h0}")
    if len(cameras) > 1:
        print(f"pooled: {describe(pooled)}")


if __name__ == "__main__":
    main()

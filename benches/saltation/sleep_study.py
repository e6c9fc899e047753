#!/usr/bin/env python3
"""Speed against error of sleeping settings in the paper scene under transport.

Runs `saltation simulate --json` (one rayon thread each, `--jobs` at a time) for
every setting x seed, plus the chaotic baseline (the default setting with
theta/theta_c perturbed by 1e-7 relative), and prints a table: wall time, mean
awake grains (particle_steps / steps), mean flux, airborne, bursts, and the
change of each against the default run of the same seed.

    cargo build --release -p saltation
    python3 benches/saltation/sleep_study.py --seeds 1 2 3 4 --duration 0.2 --jobs 2

Raw results are appended to --out (JSON lines), so a study can be resumed.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

SETTINGS = {
    # The reference of every study: the plain sleeping rule of the DEM crate
    # everywhere (the scene's default before 2026-12-14, when deep_sleep,
    # 1e-3 m/s below h0 - 2 D, became the default: that is "deep1e-3"; and
    # "scene_default", today's default, is "deep1e-3_steps100" since
    # 2026-12-22). --reference picks another setting as the reference.
    "default": {"deep_sleep": None},
    "scene_default": {},
    "steps300": {"sleep_steps": 300},
    "steps100": {"sleep_steps": 100},
    "speed2e-4": {"sleep_speed": 2e-4},
    "speed3e-4": {"sleep_speed": 3e-4},
    "speed1e-3": {"sleep_speed": 1e-3},
    "speed3e-4_steps300": {"sleep_speed": 3e-4, "sleep_steps": 300},
    "wake3e-3": {"wake_speed": 3e-3},
    "wake1e-2": {"wake_speed": 1e-2},
    # A higher sleep speed below h0 - 2 D (SceneConfig::deep_sleep). The raw
    # rows of deep3e-4 in benches/saltation/sleep_study_dem_2026-12-14.jsonl
    # carry the config {"deep_sleep": {}}: DeepSleep's default was 3e-4 m/s
    # when they ran (it is 1e-3 m/s now).
    "deep3e-4": {"deep_sleep": {"speed": 3e-4}},
    "deep1e-3": {"deep_sleep": {"speed": 1e-3}},
    # Fewer quiet steps for the deep grains (DeepSleep::steps; the surface
    # grains keep the rule's 1000). A deep_sleep object without "steps" gives
    # the rule's 1000 (so "deep1e-3" is the scene default of 2026-12-14 to
    # 2026-12-22); since 2026-12-22 the scene default ("scene_default") is
    # "deep1e-3_steps100".
    "deep1e-3_steps250": {"deep_sleep": {"speed": 1e-3, "steps": 250}},
    "deep1e-3_steps100": {"deep_sleep": {"speed": 1e-3, "steps": 100}},
    "deep1e-3_steps50": {"deep_sleep": {"speed": 1e-3, "steps": 50}},
    # The displacement rule (SceneConfig::still_sleep, its defaults).
    "still": {"still_sleep": {}},
}


def run(binary, name, cfg, seed, duration, dissipation, shields, bed_cache):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(cfg, f)
        path = f.name
    cmd = [binary, "simulate", "--config", path, "--dissipation", str(dissipation),
           "--duration", str(duration), "--seed", str(seed),
           "--shields-ratio", repr(shields), "--json"]
    if bed_cache:
        cmd += ["--bed-cache", bed_cache]
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True).stdout
    os.unlink(path)
    d = json.loads(out)
    d.update(setting=name, seed=seed, shields=shields, config=cfg)
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--binary", default="target/release/saltation")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--duration", type=float, default=0.2)
    ap.add_argument("--dissipation", type=float, default=0.02)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS))
    ap.add_argument("--out", default="target/sleep_study.jsonl")
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--extra", default=None,
                    help="a JSON object merged into every setting's scene config, e.g. a feed kick "
                         "'{\"feed_rate\": {\"knots\": [[0, 0.02], [0.05, 0.02], [0.05, 0]]}}'")
    ap.add_argument("--bed-cache", default=None, help="folder of cached beds (the CLI's default if not given)")
    ap.add_argument("--reference", default="default",
                    help="the setting every change is taken against (default: the plain rule)")
    ap.add_argument("--perturb", nargs="*", default=None,
                    help="settings also run with theta/theta_c x (1 + 1e-7)")
    a = ap.parse_args()
    if a.perturb is None:
        a.perturb = [a.reference]
    R = a.reference
    base = 1.02
    perturbed = base * (1 + 1e-7)
    done = []
    if os.path.exists(a.out):
        done = [json.loads(l) for l in open(a.out) if l.strip()]
    key = lambda d: (d["setting"], d["seed"], d["shields"], d["duration"] if "duration" in d else None)
    have = {(d["setting"], d["seed"], d["shields"]) for d in done
            if abs(d["duration"] - a.duration) < 1e-9}
    jobs = []
    for seed in a.seeds:
        todo = [(n, base) for n in a.settings] + [(n, perturbed) for n in a.perturb]
        for n, s in todo:
            if (n, seed, s) not in have:
                cfg = dict(SETTINGS[n], **(json.loads(a.extra) if a.extra else {}))
                jobs.append((n, cfg, seed, s))
    if not a.report_only and jobs:
        with ThreadPoolExecutor(a.jobs) as ex, open(a.out, "a") as out:
            futs = [ex.submit(run, a.binary, n, c, seed, a.duration, a.dissipation, s, a.bed_cache)
                    for n, c, seed, s in jobs]
            for f in futs:
                d = f.result()
                out.write(json.dumps(d) + "\n")
                out.flush()
                done.append(d)
                print(f"{d['setting']:>20} seed {d['seed']} theta {d['shields']}: "
                      f"wall {d['wall_s']:.1f} s, flux {d['mean_flux']:.4g}", file=sys.stderr)
    rows = [d for d in done if abs(d["duration"] - a.duration) < 1e-9 and d["seed"] in a.seeds]
    ref = {d["seed"]: d for d in rows if d["setting"] == R and d["shields"] == base}
    print(f"duration {a.duration} s, dissipation {a.dissipation}, seeds {a.seeds}")
    print("| setting | seed | wall s | mean awake | mean_flux | change | airborne | bursts |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    order = [(n, base) for n in a.settings] + [(n, perturbed) for n in a.perturb]
    for n, s in order:
        for seed in a.seeds:
            for d in rows:
                if d["setting"] == n and d["seed"] == seed and d["shields"] == s:
                    r = ref.get(seed)
                    ch = (d["mean_flux"] / r["mean_flux"] - 1) * 100 if r and r["mean_flux"] > 0 else float("nan")
                    label = n if s == base else f"{n}, theta x (1 + 1e-7)"
                    print(f"| {label} | {seed} | {d['wall_s']:.1f} | {d['particle_steps'] / d['steps']:.0f} | "
                          f"{d['mean_flux']:.3e} | {ch:+.0f} % | {d['airborne_mean']:.2f} | {d['bursts']} |")
    # Summary per setting: mean awake relative to the default (summed over the
    # seeds), and the rms of the per-seed log flux ratio to the default run;
    # the perturbed-theta rows of the default give the chaos floor.
    import math
    print()
    print(f"| setting | awake grain-steps / {R}'s | rms log flux ratio to {R} (seeds with flux > 1e-5) | mean airborne |")
    print("|---|---:|---:|---:|")
    for n, s in order:
        sel = [d for d in rows if d["setting"] == n and d["shields"] == s and d["seed"] in ref]
        if not sel:
            continue
        aw = sum(d["particle_steps"] for d in sel) / sum(ref[d["seed"]]["particle_steps"] for d in sel)
        lr = [math.log(d["mean_flux"] / ref[d["seed"]]["mean_flux"]) for d in sel
              if ref[d["seed"]]["mean_flux"] > 1e-5]
        rms = math.sqrt(sum(x * x for x in lr) / len(lr)) if lr else float("nan")
        air = sum(d["airborne_mean"] for d in sel) / len(sel)
        label = n if s == base else f"{n}, theta x (1 + 1e-7)"
        print(f"| {label} | {aw:.2f} | {rms:.2f} (n = {len(lr)}) | {air:.2f} |")
    # Paired summary for the settings run both ways: per seed, the mean of
    # ln q over its unperturbed and perturbed runs minus the default's, over
    # the seeds where all four runs carry flux (> 1e-5); mean ± standard
    # error over the seeds, and the default's own spread (the rms over the
    # seeds of half the ln ratio of its two runs: the noise of a pair mean).
    both = [n for n in a.settings if n in a.perturb and n != R]
    if R in a.perturb and both:
        def runs(n, seed):
            return [d for d in rows if d["setting"] == n and d["seed"] == seed]
        print()
        print(f"| setting | seeds | per-seed change of the pair mean of ln q | mean ± s.e. | {R}'s pair noise (rms) | awake grain-steps / {R}'s, all runs |")
        print("|---|---:|---|---:|---:|---:|")
        for n in both:
            diffs, noise, aw_n, aw_d = [], [], 0, 0
            for seed in a.seeds:
                rs, rd = runs(n, seed), runs(R, seed)
                if len(rs) != 2 or len(rd) != 2:
                    continue
                aw_n += sum(d["particle_steps"] for d in rs)
                aw_d += sum(d["particle_steps"] for d in rd)
                if min(d["mean_flux"] for d in rs + rd) <= 1e-5:
                    continue
                ls = sum(math.log(d["mean_flux"]) for d in rs) / 2
                ld = sum(math.log(d["mean_flux"]) for d in rd) / 2
                diffs.append((seed, ls - ld))
                noise.append(0.5 * (math.log(rd[0]["mean_flux"]) - math.log(rd[1]["mean_flux"])))
            if not diffs:
                continue
            k = len(diffs)
            m = sum(x for _, x in diffs) / k
            se = math.sqrt(sum((x - m) ** 2 for _, x in diffs) / (k - 1) / k) if k > 1 else float("nan")
            pn = math.sqrt(sum(x * x for x in noise) / len(noise))
            per = ", ".join(f"{s_}: {x:+.3f}" for s_, x in diffs)
            print(f"| {n} | {k} | {per} | {m:+.3f} ± {se:.3f} | {pn:.3f} | {aw_n / aw_d:.2f} |")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Side-by-side throughput of saltation-dem and LAMMPS on the same settled bed, one core each.

Usage (from the workspace root):
    python3 benches/lammps/run_compare.py --steps 2000 [--bed ../shared/data/bed20k.csv] [--repeat 3]

Both codes advance the same packing with the same parameters (kn = 1e4 N/m, kt = 2/7 kn,
e = 0.9 for a pair of 200 um grains, mu = 0.5, dt = tc/50, skin 0.1 D, gravity, bottom wall,
periodic x and z). Runs alternate (LAMMPS, ours, LAMMPS, ours, ...) so that machine load
affects both alike; prints one JSON object with the medians and the ratio.
"""
import argparse, json, math, os, re, statistics, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

def read_bed(path):
    lx = lz = None
    rows = []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                m = re.search(r"x in \[0, ([0-9.eE+-]+)\)", line)
                if m: lx = float(m.group(1))
                m = re.search(r"z in \[0, ([0-9.eE+-]+)\)", line)
                if m: lz = float(m.group(1))
                continue
            if line.startswith("diameter"):
                continue
            rows.append([float(v) for v in line.split(",")])
    return lx, lz, rows

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bed", default=os.path.join(ROOT, "..", "shared", "data", "bed20k.csv"))
    ap.add_argument("--lmp", default="lmp")
    args = ap.parse_args()

    lx, lz, rows = read_bed(args.bed)
    rho, d, kn, e, mu = 2650.0, 2e-4, 1e4, 0.9, 0.5
    m = rho * math.pi / 6 * d**3
    meff = 0.5 * m
    ln_e = math.log(e)
    gamma = -2 * ln_e * math.sqrt(meff * kn) / math.sqrt(math.pi**2 + ln_e**2)
    tc = math.pi / math.sqrt(kn / meff - (gamma / (2 * meff))**2)
    dt = tc / 50
    ymax = max(r[2] for r in rows) + 10 * d

    tmp = tempfile.mkdtemp(prefix="dem_lammps_")
    data = os.path.join(tmp, "bed.data")
    with open(data, "w") as f:
        f.write("bed20k for LAMMPS\n\n%d atoms\n1 atom types\n\n" % len(rows))
        f.write("0 %r xlo xhi\n0 %r ylo yhi\n0 %r zlo zhi\n\nAtoms # sphere\n\n" % (lx, ymax, lz))
        for i, (dia, x, y, z) in enumerate(rows):
            f.write("%d 1 %r %r %r %r %r\n" % (i + 1, dia, rho, x, y, z))

    lmp_cmd = [args.lmp, "-in", os.path.join(ROOT, "benches", "lammps", "in.bed"), "-log", os.path.join(tmp, "log.lammps"),
               "-var", "data", data, "-var", "kn", repr(kn), "-var", "kt", repr(2 / 7 * kn),
               "-var", "gn", repr(gamma / meff), "-var", "mu", repr(mu), "-var", "dt", repr(dt),
               "-var", "skin", repr(0.1 * d), "-var", "steps", str(args.steps), "-var", "warmup", str(args.warmup)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "saltation-dem", "--example", "bed_bench"], cwd=ROOT, check=True)
    ours_cmd = [os.path.join(ROOT, "target", "release", "examples", "bed_bench"), "--particles", str(len(rows)),
                "--steps", str(args.steps), "--warmup", str(args.warmup), "--threads", "1", "--bed", args.bed, "--json"]
    lmp_rates, our_rates, lmp_cpu_rates, our_cpu_rates = [], [], [], []
    for _ in range(args.repeat):
        out = subprocess.run(lmp_cmd, capture_output=True, text=True, env=env, cwd=tmp)
        if out.returncode != 0:
            sys.exit("LAMMPS failed:\n" + out.stdout[-3000:] + out.stderr[-3000:])
        loops = re.findall(r"Loop time of ([0-9.eE+-]+) on 1 procs for (\d+) steps with (\d+) atoms", out.stdout)
        t, n_steps, n_atoms = loops[-1]
        lmp_rates.append(int(n_atoms) * int(n_steps) / float(t))
        # LAMMPS prints the CPU share of the loop ("98.7% CPU use"): its rate per CPU-second.
        cpu = re.findall(r"([0-9.]+)% CPU use", out.stdout)
        if cpu:
            lmp_cpu_rates.append(lmp_rates[-1] / (float(cpu[-1]) / 100.0))
        ours = json.loads(subprocess.run(ours_cmd, capture_output=True, text=True, check=True, env=env).stdout.strip().splitlines()[-1])
        our_rates.append(ours["particle_steps_per_s"])
        if ours.get("particle_steps_per_cpu_s"):
            our_cpu_rates.append(ours["particle_steps_per_cpu_s"])
    res = {
        "particles": len(rows), "steps": args.steps, "dt": dt, "repeat": args.repeat,
        "lammps_particle_steps_per_s": statistics.median(lmp_rates),
        "ours_particle_steps_per_s": statistics.median(our_rates),
        "ratio_ours_over_lammps": statistics.median(our_rates) / statistics.median(lmp_rates),
        "lammps_runs": lmp_rates, "ours_runs": our_rates, "threads": 1,
    }
    if lmp_cpu_rates and our_cpu_rates:
        # Less sensitive to other load on the machine: rates per CPU-second of each process.
        res["lammps_particle_steps_per_cpu_s"] = statistics.median(lmp_cpu_rates)
        res["ours_particle_steps_per_cpu_s"] = statistics.median(our_cpu_rates)
        res["ratio_per_cpu_s"] = res["ours_particle_steps_per_cpu_s"] / res["lammps_particle_steps_per_cpu_s"]
    print(json.dumps(res))

if __name__ == "__main__":
    main()

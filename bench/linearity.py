#!/usr/bin/python3
"""Is the cost per particle-step linear in N? The same physics per grain at every N.

    bench/linearity.py --source two_bpca_1000.txt --copies 1 5 25 50 --steps 1000 \\
        --rounds 5 [--lammps] [--also two_bpca_50000.txt ...] [--agglo build/agglo]

A collision of the bench (bench/make_collision.lua) is copied K times side by side
(bench/make_copies.py): the copies never interact, so every scene does the same work per grain,
grain for grain, from 2 x 10^3 to 10^5 grains. Whatever rises in the cost per particle-step
comes from where the data live (caches, memory), not from the work. The real collisions of
those sizes (--also) differ in their physics per grain too: in a window of the same steps
the small one has already touched, the large ones not yet.

Every file runs in every round, one single-thread run each (agglo pinned to --cpu, and LAMMPS
on one rank pinned to the same core with --lammps), in an order that rotates; each keeps its
fastest run. It prints each scene's fastest cost, its ratio to the first scene's, and
max/min over the copies (the issue's "linear" asks < 1.2), and writes linearity.json.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DT = 1.368e-11  # 0.05 t_c of ice at r = 0.1 um, the bench's step


def agglo_run(args, path):
    fd, out = tempfile.mkstemp(suffix=".json")
    os.close(fd)
    cmd = ["taskset", "-c", str(args.cpu), args.agglo, "run", os.path.join(HERE, "run_agglo.lua"),
           "file=" + path, "steps=%d" % args.steps, "dt=%r" % DT, "warmup=1",
           "sort_every=%d" % args.sort_every, "out=" + out]
    try:
        subprocess.run(cmd, env=dict(os.environ, OMP_NUM_THREADS="1"), check=True,
                       stdout=subprocess.DEVNULL)
        with open(out) as f:
            return json.load(f)["seconds_per_particle_step"] * 1e6
    finally:
        os.unlink(out)


def lammps_run(args, path):
    fd, out = tempfile.mkstemp(suffix=".json")
    os.close(fd)
    cmd = ["taskset", "-c", str(args.cpu), sys.executable, os.path.join(HERE, "lammps", "run_lammps.py"),
           "--particles", path, "--steps", str(args.steps), "--ranks", "1", "--dt", repr(DT),
           "--shrink", "0", "--skin-factor", "0.1", "--out-json", out]
    try:
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        with open(out) as f:
            return json.load(f)["seconds_per_particle_step"] * 1e6
    finally:
        os.unlink(out)


def count_particles(path):
    with open(path) as f:
        for line in f:
            if line.startswith("# particles"):
                return int(line.split()[2])
    sys.exit("linearity.py: %s has no '# particles' line" % path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", required=True, help="the collision to copy (bench/make_collision.lua)")
    ap.add_argument("--copies", type=int, nargs="+", default=[1, 5, 25, 50])
    ap.add_argument("--also", nargs="*", default=[], help="more particle files timed in the same rounds")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=0, help="the core of every run")
    ap.add_argument("--sort-every", type=int, default=4)
    ap.add_argument("--agglo", default=os.path.join(ROOT, "build", "agglo"))
    ap.add_argument("--lammps", action="store_true", help="also time LAMMPS on one rank")
    ap.add_argument("--dir", default="/tmp/linearity", help="where the copies and linearity.json go")
    args = ap.parse_args()
    if not args.copies or min(args.copies) < 1:
        sys.exit("linearity.py: --copies takes counts >= 1")
    for path in [args.source] + args.also:
        if not os.path.isfile(path):
            sys.exit("linearity.py: no particle file %s (make one: build/agglo run "
                     "bench/make_collision.lua n=1000 file=...)" % path)
    os.makedirs(args.dir, exist_ok=True)
    scenes = []
    for k in args.copies:
        path = os.path.join(args.dir, "copies_%d.txt" % k)
        subprocess.run([sys.executable, os.path.join(HERE, "make_copies.py"), args.source, path,
                        "--copies", str(k)], check=True, stdout=subprocess.DEVNULL)
        scenes.append(("%d %s" % (k, "copy" if k == 1 else "copies"), path))
    scenes += [(os.path.basename(p), p) for p in args.also]
    codes = [("agglo", agglo_run)] + ([("lammps", lammps_run)] if args.lammps else [])
    runs = [(name, path, code, fn) for name, path in scenes for code, fn in codes]
    best = {}
    for r in range(args.rounds):
        turn = runs[r % len(runs):] + runs[:r % len(runs)]
        for name, path, code, fn in turn:
            t = fn(args, path)
            best[(name, code)] = min(t, best.get((name, code), t))
        print("round %d of %d done" % (r + 1, args.rounds), flush=True)
    rows = []
    print("\n| scene | N | " + " | ".join("%s (us/particle-step) | ratio to %s" % (c, scenes[0][0])
                                          for c, _ in codes) + " |")
    print("|---|---|" + "---|---|" * len(codes))
    for name, path in scenes:
        row = {"scene": name, "file": path, "n_particles": count_particles(path)}
        cells = []
        for code, _ in codes:
            t = best[(name, code)]
            row[code] = t
            row[code + "_ratio"] = t / best[(scenes[0][0], code)]
            cells.append("%.4f | %.3f" % (t, row[code + "_ratio"]))
        rows.append(row)
        print("| %s | %d | %s |" % (name, row["n_particles"], " | ".join(cells)))
    copies = rows[:len(args.copies)]
    summary = {}
    for code, _ in codes:
        v = [r[code] for r in copies]
        summary[code] = max(v) / min(v)
        print("%s, the copies: max/min = %.3f (%s < 1.2)" %
              (code, summary[code], "met" if summary[code] < 1.2 else "NOT met"))
    result = {"steps": args.steps, "rounds": args.rounds, "cpu": args.cpu, "agglo": args.agglo,
              "source": args.source, "rows": rows, "max_over_min": summary}
    out = os.path.join(args.dir, "linearity.json")
    with open(out + ".tmp", "w") as f:
        json.dump(result, f, indent=1)
    os.replace(out + ".tmp", out)
    print("wrote " + out)


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Interleaved A/B timing of agglo builds or settings on one particle file.

Each variant is a binary followed by optional run_agglo.lua arguments, as one string:

    bench/ab.py --file two_bpca_1000.txt --steps 3000 --rounds 10 --threads 2 \\
        "/tmp/agglo_old" "build/agglo" "build/agglo skin=0.2"

The machine here changes speed within minutes, so the variants run in turns, one run of each
per round, and the order rotates from round to round; the first variant is the baseline.
It prints each round's µs per particle-step, then per variant the median over the rounds and
the median of the per-round ratios to the baseline (the figure docs/performance.md quotes).
One thread runs pinned to --cpu (default 1); more threads are left to the team's binding.
The particle files come from `build/agglo run bench/make_collision.lua n=N file=...`.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def run_once(variant, args):
    binary, *extra = variant.split()
    fd, out = tempfile.mkstemp(suffix=".json")
    os.close(fd)
    cmd = [binary, "run", os.path.join(HERE, "run_agglo.lua"), "file=" + args.file,
           "steps=%d" % args.steps, "warmup=1", "sort_every=%d" % args.sort_every, "out=" + out] + extra
    if args.threads == 1:
        cmd = ["taskset", "-c", str(args.cpu)] + cmd
    env = dict(os.environ, OMP_NUM_THREADS=str(args.threads))
    try:
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
        with open(out) as f:
            return json.load(f)["seconds_per_particle_step"] * 1e6
    finally:
        os.unlink(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variants", nargs="+", help='"BINARY [key=value ...]", the first is the baseline')
    ap.add_argument("--file", required=True, help="particle file (bench/make_collision.lua)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cpu", type=int, default=1, help="core for 1-thread runs")
    ap.add_argument("--sort-every", type=int, default=4)
    args = ap.parse_args()
    if len(args.variants) < 2:
        sys.exit("ab.py: give at least two variants (the first is the baseline)")
    times = {v: [] for v in args.variants}
    ratios = {v: [] for v in args.variants}
    n = len(args.variants)
    for r in range(args.rounds):
        order = args.variants[r % n:] + args.variants[:r % n]
        got = {v: run_once(v, args) for v in order}
        for v in args.variants:
            times[v].append(got[v])
            ratios[v].append(got[v] / got[args.variants[0]])
        print("round %d: %s" % (r + 1, "  ".join("%.4f" % got[v] for v in args.variants)), flush=True)
    for v in args.variants:
        print("%-40s median %.4f us per particle-step, ratio %.3f" %
              (v, statistics.median(times[v]), statistics.median(ratios[v])))


if __name__ == "__main__":
    main()

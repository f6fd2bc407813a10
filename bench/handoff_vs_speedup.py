#!/usr/bin/python3
"""Does agglo's 2-thread speed-up follow where the host puts the two vCPUs?

Each sample probes the vCPUs (build/bench/agglo_core_speed: each one's arithmetic speed and
a cache line's hand-off between them), then times the same collision on 1 thread (pinned to
core 0) and on 2 threads, back to back. The host moves the vCPUs within minutes; a sample
list spanning such moves shows whether the speed-up tracks the hand-off.

    /usr/bin/python3 bench/handoff_vs_speedup.py --file two_bpca_1000.txt --minutes 10 \\
        [--agglo build/agglo] [--steps 2000] [--out samples.json]

It prints one line per sample and, at the end, the median speed-up of the samples whose
hand-off was below and above --split ns (default 150).
"""
import argparse
import json
import os
import statistics
import subprocess
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def cost(args, threads):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_PROC_BIND="close", OMP_WAIT_POLICY="active")
    cmd = [args.agglo, "run", os.path.join(HERE, "run_agglo.lua"), "file=" + args.file,
           "steps=%d" % args.steps, "warmup=1", "sort_every=4", "out=" + args.scratch]
    if threads == 1:
        cmd = ["taskset", "-c", "0"] + cmd
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    with open(args.scratch) as f:
        return json.load(f)["seconds_per_particle_step"] * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--file", required=True, help="particle file (bench/make_collision.lua)")
    ap.add_argument("--agglo", default="build/agglo")
    ap.add_argument("--probe", default=None, help="agglo_core_speed (default: next to --agglo, else build/bench)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--minutes", type=float, default=10)
    ap.add_argument("--split", type=float, default=150, help="hand-off (ns) that separates near from far")
    ap.add_argument("--out", default=None, help="write the samples as JSON")
    args = ap.parse_args()
    args.scratch = "/tmp/handoff_vs_speedup.%d.json" % os.getpid()
    probe = args.probe
    if probe is None:
        probe = os.path.join(os.path.dirname(os.path.abspath(args.agglo)), "bench", "agglo_core_speed")
        if not os.path.exists(probe):
            probe = os.path.join(HERE, "..", "build", "bench", "agglo_core_speed")
    samples = []
    end = time.time() + 60 * args.minutes
    while time.time() < end:
        p = json.loads(subprocess.run([probe], check=True, capture_output=True, text=True).stdout)
        one, two = cost(args, 1), cost(args, 2)
        s = {"handoff_ns": p["handoff_ns"], "chain_ns": p["chain_ns"], "one": one, "two": two, "speedup": one / two}
        samples.append(s)
        print("hand-off %4.0f ns  chain ns %s  1 thread %.4f  2 threads %.4f us/particle-step  speed-up %.2f"
              % (s["handoff_ns"], "/".join("%.2f" % c for c in s["chain_ns"]), one, two, s["speedup"]), flush=True)
    os.remove(args.scratch)
    for name, group in (("near", [s for s in samples if s["handoff_ns"] < args.split]),
                        ("far", [s for s in samples if s["handoff_ns"] >= args.split])):
        if group:
            print("%s (hand-off %s %g ns): %d samples, median speed-up %.2f (range %.2f-%.2f), median hand-off %.0f ns"
                  % (name, "<" if name == "near" else ">=", args.split, len(group),
                     statistics.median(s["speedup"] for s in group), min(s["speedup"] for s in group),
                     max(s["speedup"] for s in group), statistics.median(s["handoff_ns"] for s in group)))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(samples, f, indent=1)


if __name__ == "__main__":
    main()

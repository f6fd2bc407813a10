#!/usr/bin/python3
"""agglo vs LAMMPS on the same collision, side by side.

For every N (grains per aggregate) this builds one collision of two BPCA ice aggregates with
agglo (bench/make_collision.lua: the main job's set-up, written with io.write_particles), then
runs, in turn and on that same particle file with the same material, dt and step count:

  * LAMMPS (bench/lammps/run_lammps.py: pair granular jkr + damping + mindlin + rolling sds +
    twisting marshall) on 1 and 2 MPI ranks;
  * agglo (bench/run_agglo.lua: linked_cells + adhesive_friction + velocity_verlet, no
    recorders) with OMP_NUM_THREADS = 1 and 2.

Each timing is the minimum over --repeat runs (the machine is shared: noise only adds time);
the sizes, the two codes and the thread counts take turns, one run each per round, so that a
slow spell hits all of them (the ratios, the speed-ups and the cost's variation over N are
then comparable).
Prints wall seconds per particle-step, the ratios, and writes a JSON and a markdown table.

  /usr/bin/python3 bench/compare_lammps.py [--n 1000 5000 25000 50000] [--steps 2000]
      [--threads 1 2] [--repeat 3] [--agglo build/agglo] [--out bench/results]
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
T_C = 2.736e-10  # s, t_c of ice grains (scenes/lib/ice.lua); dt = 0.05 t_c as in the main job


def run(cmd, env=None):
    p = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       universal_newlines=True)
    if p.returncode != 0:
        sys.stderr.write(p.stdout[-4000:])
        raise SystemExit("failed (rc=%d): %s" % (p.returncode, " ".join(cmd)))
    return p.stdout


def pinned(args, threads, core=None):
    """Single-thread (single-rank) runs of both codes on the same core: the two vCPUs of this
    machine do not always run at the same speed (one may share its host core)."""
    core = args.pin if core is None else core
    return ["taskset", "-c", str(core)] if threads == 1 and core >= 0 and shutil.which("taskset") else []


def agglo_timing(args, file, steps, threads, out_json, core=None):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_PROC_BIND="close", OMP_WAIT_POLICY="active")
    cmd = pinned(args, threads, core) + [args.agglo, "run", "bench/run_agglo.lua", "file=" + file, "steps=%d" % steps,
           "dt=%.17g" % args.dt, "repeat=1", "warmup=%d" % args.warmup,
           "out=" + out_json, "skin=%g" % args.skin, "sort_every=%d" % args.sort_every]
    run(cmd, env)
    with open(out_json) as f:
        r = json.load(f)
    r["command"] = "OMP_NUM_THREADS=%d %s" % (threads, " ".join(cmd))
    return r


def lammps_timing(args, file, steps, ranks, out_json):
    cmd = pinned(args, ranks) + ["/usr/bin/python3", "bench/lammps/run_lammps.py", "--particles", file, "--steps", str(steps),
           "--ranks", str(ranks), "--dt", "%.17g" % args.dt, "--shrink", "0", "--repeat", "1",
           "--skin-factor", "%g" % args.skin, "--out-json", out_json]
    run(cmd)
    with open(out_json) as f:
        r = json.load(f)
    r["command"] = " ".join(cmd)
    return r


def core_probe(args):
    """The vCPUs' state right now (bench/micro/core_speed.cpp): each one's time for a chain of
    dependent arithmetic, and a cache line's hand-off between them; None if not built."""
    probe = os.path.join(os.path.dirname(os.path.abspath(args.agglo)), "bench", "agglo_core_speed")
    if not os.path.exists(probe):  # (--agglo a copy of the binary elsewhere: this tree's probe)
        probe = os.path.join("build", "bench", "agglo_core_speed")
    if not os.path.exists(probe):
        return None
    return json.loads(run([probe]))


def keep_fastest(results, t, r):
    """Keeps the fastest of the runs for t threads, with every run's cost in all_runs."""
    runs = results.get(t, {}).get("all_runs", []) + [r["seconds_per_particle_step"]]
    if t not in results or r["seconds_per_particle_step"] < results[t]["seconds_per_particle_step"]:
        results[t] = r
    results[t]["all_runs"] = runs


def probe_text(p):
    chain = p["chain_ns"]
    text = "chain ns %s" % "/".join("%.2f" % c for c in chain)
    if len(chain) > 1:
        text += " (core 1 / core 0 %.2f)" % (chain[1] / chain[0])
    if "handoff_ns" in p:
        text += ", hand-off %.0f ns" % p["handoff_ns"]
    return text


def targets(rows, threads):
    """The issue's targets, each with the measured values and whether they are met."""
    def cost(res, code, t):
        return res[code].get(t, {}).get("seconds_per_particle_step")

    def verdict(ok):
        return "met" if ok else "NOT met"

    out = []
    ratios = [(r["n_particles"], cost(r, "lammps", 1) / cost(r, "agglo", 1)) for r in rows
              if cost(r, "lammps", 1) and cost(r, "agglo", 1)]
    if ratios:
        out.append("1 thread, LAMMPS 1 rank / agglo >= 3: %s (%s)" % (
            verdict(min(x for _, x in ratios) >= 3), ", ".join("N=%d: %.2f" % nr for nr in ratios)))
    if 2 in threads:
        ups = [(r["n_particles"], cost(r, "agglo", 1) / cost(r, "agglo", 2)) for r in rows
               if cost(r, "agglo", 1) and cost(r, "agglo", 2)]
        if ups:
            out.append("2 threads >= 1.8x agglo's 1 thread: %s (%s)" % (
                verdict(min(x for _, x in ups) >= 1.8), ", ".join("N=%d: %.2f" % nr for nr in ups)))
        # The vCPUs' speeds differ (by up to 30 % for agglo's single thread, and which one is
        # faster changes within minutes): against the faster core's single thread too.
        best = [(r["n_particles"], min(cost(r, "agglo", 1), cost(r, "agglo_other_core", 1)) / cost(r, "agglo", 2))
                for r in rows if cost(r, "agglo", 1) and cost(r, "agglo_other_core", 1) and cost(r, "agglo", 2)]
        if best:
            out.append("2 threads vs the faster core's 1 thread (strict): %s" %
                       ", ".join("N=%d: %.2f" % nr for nr in best))
        # Round by round: a size's 1- and 2-thread runs follow each other within a minute, so
        # their ratio sees one spell of the machine (the minima above may come from two).
        # (In round order, to set beside the hand-off probe's figures of the same rounds.)
        rounds = [(r["n_particles"], [a / b for a, b in zip(r["agglo"][1]["all_runs"], r["agglo"][2]["all_runs"])])
                  for r in rows if cost(r, "agglo", 1) and cost(r, "agglo", 2)]
        if rounds:
            out.append("2 threads, speed-up within each round, in round order: %s" % ", ".join(
                "N=%d: %s (median %.2f)" % (n, "/".join("%.2f" % x for x in v), sorted(v)[len(v) // 2])
                for n, v in rounds))
        # What two threads could gain at best against the faster core's single thread, each
        # core at the speed its own single thread ran: 1 + t_fast / t_slow (2 for equal cores).
        bound = [(r["n_particles"], 1 + min(cost(r, "agglo", 1), cost(r, "agglo_other_core", 1)) /
                  max(cost(r, "agglo", 1), cost(r, "agglo_other_core", 1)),
                  min(cost(r, "agglo", 1), cost(r, "agglo_other_core", 1)) / cost(r, "agglo", 2))
                 for r in rows if cost(r, "agglo", 1) and cost(r, "agglo_other_core", 1) and cost(r, "agglo", 2)]
        if bound:
            out.append("2 threads, the bound set by the two cores' speeds (1 + t_fast/t_slow) and the "
                       "share of it reached: %s" % ", ".join("N=%d: %.2f, %.0f %%" % (n, b, 100 * u / b)
                                                               for n, b, u in bound))
        vs = [(r["n_particles"], cost(r, "lammps", 2) / cost(r, "agglo", 2)) for r in rows
              if cost(r, "lammps", 2) and cost(r, "agglo", 2)]
        if vs:
            out.append("2 threads, LAMMPS 2 ranks / agglo (for reference): %s" %
                       ", ".join("N=%d: %.2f" % nr for nr in vs))
            lead = {n: x for n, x in ratios}
            pairs = [(n, x, lead[n]) for n, x in vs if n in lead]
            out.append("2 threads, agglo's lead over LAMMPS at least its 1-thread lead: %s (%s)" % (
                verdict(all(x >= l for _, x, l in pairs)),
                ", ".join("N=%d: %.2f vs %.2f" % p for p in pairs)))
        # A ratio of speed-ups favours the code with the longer step. In absolute terms: what a
        # step on 2 threads or ranks costs beyond half the 1-thread step (the price of
        # splitting it: hand-offs, waits, data crossing between the cores), in us per step.
        extra = [(r["n_particles"],) + tuple(
            1e6 * r["n_particles"] * (cost(r, code, 2) - cost(r, code, 1) / 2) for code in ("agglo", "lammps"))
            for r in rows if all(cost(r, c, t) for c in ("agglo", "lammps") for t in (1, 2))]
        if extra:
            out.append("2 threads, a step's cost beyond half the 1-thread step (us per step): %s" %
                       ", ".join("N=%d: agglo %.1f, LAMMPS %.1f" % e for e in extra))
    for t in threads:
        cs = [cost(r, "agglo", t) for r in rows if cost(r, "agglo", t)]
        if len(cs) > 1:
            out.append("cost linear in N, %d thread(s): max/min = %.3f over N = %s: %s (< 1.2)" % (
                t, max(cs) / min(cs), "/".join(str(r["n_particles"]) for r in rows),
                verdict(max(cs) / min(cs) < 1.2)))
    # The same, round by round: the sizes of one round ran within minutes of each other, so
    # their spread is the code's, less the machine's drift over the whole run.
    per_round = [[r["agglo"][1]["all_runs"][k] for r in rows] for k in range(min(
        len(r["agglo"].get(1, {}).get("all_runs", [])) for r in rows))] if len(rows) > 1 else []
    if per_round:
        spreads = sorted(max(c) / min(c) for c in per_round)
        out.append("cost linear in N, 1 thread, within each round: max/min = %s (median %.3f): %s (< 1.2)" % (
            ", ".join("%.3f" % x for x in spreads), spreads[len(spreads) // 2],
            verdict(spreads[len(spreads) // 2] < 1.2)))
    both = [min(cost(r, "agglo", 1), cost(r, "agglo_other_core", 1)) for r in rows
            if cost(r, "agglo", 1) and cost(r, "agglo_other_core", 1)]
    if len(both) > 1 and len(both) == len(rows):
        out.append("cost linear in N, 1 thread on each size's faster core: max/min = %.3f: %s (< 1.2)" % (
            max(both) / min(both), verdict(max(both) / min(both) < 1.2)))
    asym = [(r["n_particles"], cost(r, "agglo_other_core", 1) / cost(r, "agglo", 1)) for r in rows
            if cost(r, "agglo", 1) and cost(r, "agglo_other_core", 1)]
    if asym:
        out.append("vCPU asymmetry, agglo 1 thread on the other core / on the pinned core: %s" %
                   ", ".join("N=%d: %.2f" % nr for nr in asym))
    probes = [(r["n_particles"], r["core_probes"]) for r in rows if r.get("core_probes")]
    if probes and len(probes[0][1][0]["chain_ns"]) > 1:
        out.append("vCPU probe before each round, chain time core 1 / core 0: %s" % ", ".join(
            "N=%d: %s" % (n, "/".join("%.2f" % (p["chain_ns"][1] / p["chain_ns"][0]) for p in ps)) for n, ps in probes))
        out.append("vCPU probe, cache-line hand-off (ns): %s" % ", ".join(
            "N=%d: %s" % (n, "/".join("%.0f" % p.get("handoff_ns", 0) for p in ps)) for n, ps in probes))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[1000, 5000, 25000, 50000],
                    help="grains per aggregate (the issue: 2 x 10^3 to 2 x 5 x 10^4 grains)")
    ap.add_argument("--steps", type=int, default=2000, help="steps per timed run (at most; see --work)")
    ap.add_argument("--work", type=float, default=1e8,
                    help="cap on particle-steps per timed run: steps = min(steps, work / N_total) "
                         "(1e8: 1000 steps at 2 x 5 x 10^4 grains, enough that the first list "
                         "builds and first-touch page faults are a small part of either code's time)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1,
                    help="agglo steps before timing (1: the first step, which holds agglo's one-time renumbering "
                         "of the input into cell order, the counterpart of the atom sort LAMMPS makes in its "
                         "setup, outside its loop time)")
    ap.add_argument("--dt", type=float, default=0.05 * T_C)
    ap.add_argument("--skin", type=float, default=0.1, help="Verlet skin of both codes, in radii (the main job's: 0.5)")
    ap.add_argument("--sort-every", type=int, default=0, help="agglo: renumber particles every K list builds")
    ap.add_argument("--agglo", default=os.path.join(ROOT, "build", "agglo"))
    ap.add_argument("--no-lammps", action="store_true", help="agglo only")
    ap.add_argument("--pin", type=int, default=0,
                    help="core for the 1-thread / 1-rank runs of both codes (-1: not pinned)")
    ap.add_argument("--other-core", type=int, default=1,
                    help="also time agglo's single thread on this core (-1: not), to show how far "
                         "the two vCPUs differ in speed at the time of the run")
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    args = ap.parse_args(argv)

    if not args.no_lammps and not shutil.which("lmp"):
        raise SystemExit("compare_lammps: LAMMPS (lmp) not found; install it with tools/install_peers.sh, "
                         "or pass --no-lammps")
    os.makedirs(args.out, exist_ok=True)
    rows = []
    load0 = os.getloadavg()
    t_start = time.time()
    for n in args.n:
        file = os.path.join(args.out, "two_bpca_%d.txt" % n)
        if not os.path.exists(file):
            run([args.agglo, "run", "bench/make_collision.lua", "n=%d" % n, "file=" + file])
        ntot = 2 * n
        rows.append({"n_per_aggregate": n, "n_particles": ntot, "file": file,
                     "steps": max(100, min(args.steps, int(args.work / ntot))), "agglo": {}, "lammps": {},
                     "agglo_other_core": {}, "core_probes": []})
    # Rounds outermost: in each, every size, code and thread count runs once, so that a slow
    # spell of this shared machine hits all of them; each keeps its fastest run (noise only
    # adds time), and every run's cost stays in all_runs, in round order.
    for k in range(args.repeat):
        for res in rows:
            n, file, steps = res["n_per_aggregate"], res["file"], res["steps"]
            probe = core_probe(args)
            if probe:
                res["core_probes"].append(probe)
            for t in args.threads:
                if not args.no_lammps:
                    r = lammps_timing(args, file, steps, t, os.path.join(args.out, "lammps_%d_%d.json" % (n, t)))
                    keep_fastest(res["lammps"], t, r)
                r = agglo_timing(args, file, steps, t, os.path.join(args.out, "agglo_%d_%d.json" % (n, t)))
                keep_fastest(res["agglo"], t, r)
                if t == 1 and args.pin >= 0 and args.other_core >= 0:
                    r = agglo_timing(args, file, steps, 1, os.path.join(args.out, "agglo_%d_1_other.json" % n),
                                     core=args.other_core)
                    keep_fastest(res["agglo_other_core"], 1, r)
        print("round %d of %d done (%.0f s, load %.1f)" % (k + 1, args.repeat, time.time() - t_start,
                                                           os.getloadavg()[0]), flush=True)
    for res in rows:
        ntot = res["n_particles"]
        for t in args.threads:
            for code in ("lammps", "agglo", "agglo_other_core"):
                if t in res[code]:
                    r = res[code][t]
                    print("N = %6d  %-6s %d thread(s)/rank(s): %.4g us/particle-step (runs: %s)" % (
                        ntot, code, t, 1e6 * r["seconds_per_particle_step"],
                        " ".join("%.4g" % (1e6 * x) for x in r["all_runs"])), flush=True)
        if res["core_probes"]:
            print("N = %6d  vCPUs before each round: %s" % (ntot, "; ".join(probe_text(p) for p in res["core_probes"])))

    # Table.
    lines = ["| N | steps | threads / ranks | agglo (us/particle-step) | LAMMPS (us/particle-step) | "
             "LAMMPS / agglo | agglo speed-up vs 1 thread |", "|---|---|---|---|---|---|---|"]
    for res in rows:
        a1 = res["agglo"].get(1, {}).get("seconds_per_particle_step")
        for t in args.threads:
            a = res["agglo"][t]["seconds_per_particle_step"]
            l = res["lammps"].get(t, {}).get("seconds_per_particle_step")
            lines.append("| %d | %d | %d | %.4f | %s | %s | %s |" % (
                res["n_particles"], res["steps"], t, 1e6 * a,
                "%.4f" % (1e6 * l) if l else "-", "%.2f" % (l / a) if l else "-",
                "%.2f" % (a1 / a) if a1 else "-"))
    table = "\n".join(lines)
    summary = {
        "rows": rows,
        "loadavg_before": load0,
        "loadavg_after": os.getloadavg(),
        "seconds": time.time() - t_start,
        "targets": targets(rows, args.threads),
    }
    with open(os.path.join(args.out, "compare.json"), "w") as f:
        json.dump(summary, f, indent=2, default=str)
    with open(os.path.join(args.out, "compare.md"), "w") as f:
        f.write(table + "\n\n" + "\n".join("- " + t for t in summary["targets"]) +
                "\n\nload average (1 min) before %.2f, after %.2f\n" % (load0[0], os.getloadavg()[0]))
    print()
    print(table)
    print()
    for line in summary["targets"]:
        print(line)
    print("load average (1 min) before %.2f, after %.2f; wrote %s/compare.{json,md}" %
          (load0[0], os.getloadavg()[0], args.out))


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""The speed-accuracy study of agglo (issue 7): writes docs/accuracy.md and docs/accuracy/*.png.

    OMP_NUM_THREADS=1 /usr/bin/python3 bench/accuracy/run_study.py [--quick] [--reuse] [--jobs N]

Runs build/agglo on bench/accuracy/two_grain.lua (sticking threshold, restitution, rolling
dissipation of two ice grains) and on scenes/aggregate_collision.lua (a small reference
collision of two BPCA aggregates), varying the time step dt/t_c, the a(delta) solver tolerance
(law parameter jkr_tolerance), the aggregate size and the sub-model switches. Each quantity is
compared with a converged reference (smallest dt, tightest tolerance, largest aggregate, all
sub-models on). Results are cached as JSON under out/accuracy/ (--reuse keeps them, so the
document can be regenerated without re-running); --quick is a < 2 min smoke version with
fewer points (it writes out/accuracy-quick/accuracy.md, never the full study's page).
t_c = sqrt(m1 delta_c / F_c) = 2.736e-10 s throughout (docs/physics.md §1).
"""
import argparse
import concurrent.futures as cf
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
AGGLO = os.path.join(ROOT, "build", "agglo")
TWO = "bench/accuracy/two_grain.lua"
COLL = "scenes/aggregate_collision.lua"
T_C = 2.7361741652076152e-10
DT_LIMIT_TC = 5.02e-11 / T_C  # max_stable_dt of law.adhesive_friction for ice (0.1835 t_c)
V_STICK = 5.954548  # analytic, no viscosity (docs/physics.md §7)

# --- configuration -------------------------------------------------------------------------
FULL = dict(
    dts=[0.005, 0.01, 0.02, 0.05, 0.1, 0.18],
    tols=[1e-14, 1e-12, 1e-10, 1e-8, 1e-6, 1e-4, 1e-3],
    agg_n=200, agg_t_end=0.4e-6, agg_seeds=[1, 2, 3],
    agg_dts=[0.01, 0.02, 0.05, 0.1, 0.18], agg_dt_extra=[(0.005, 1)],  # (dt, seed) extra points
    agg_tols=[1e-6, 1e-3], agg_tol_seeds=[1, 2],
    agg_sizes=[50, 100, 200, 400], agg_size_seeds=[1, 2],
    agg_switch_seeds=[1, 2],
)
QUICK = dict(
    dts=[0.01, 0.05, 0.18],
    tols=[1e-14, 1e-12, 1e-6, 1e-3],
    agg_n=50, agg_t_end=0.25e-6, agg_seeds=[1],
    agg_dts=[0.01, 0.05, 0.18], agg_dt_extra=[],
    agg_tols=[1e-3], agg_tol_seeds=[1],
    agg_sizes=[25, 50], agg_size_seeds=[1],
    agg_switch_seeds=[1],
)
SWITCHES = [  # label, overrides
    ("all on (reference)", {}),
    ("friction off", {"friction": "false"}),
    ("rolling off", {"rolling": "false"}),
    ("sliding off", {"sliding": "false"}),
    ("twisting off", {"twisting": "false"}),
    ("viscous off", {"viscous": "false"}),
]
# Two-grain probes: key, label, overrides, reference (None: smallest dt), analytic (or None)
PROBES = [
    ("stick0", "sticking threshold, no viscosity (m/s)", dict(test="stick", t_vis=0, v_ref=5.9545), V_STICK),
    ("stick6", "sticking threshold, T_vis = 6 ps (m/s)", dict(test="stick", t_vis=6e-12, v_ref=65.24), None),
    ("e10", "restitution at 10 m/s, no viscosity", dict(test="restitution", v=10, t_vis=0),
     math.sqrt(1 - (V_STICK / 10) ** 2)),
    ("e20", "restitution at 20 m/s, no viscosity", dict(test="restitution", v=20, t_vis=0),
     math.sqrt(1 - (V_STICK / 20) ** 2)),
    ("e100v", "restitution at 100 m/s, T_vis = 6 ps", dict(test="restitution", v=100, t_vis=6e-12), None),
    ("roll", "rolling dissipation, spin 10 m/s / r1 (J)", dict(test="rolling", v=10, t_vis=0), "analytic"),
]
AGG_KEYS = [  # key in the flattened summary, label
    ("f_gro", "f_gro"),
    ("n_largest", "N_lar"),
    ("dis_total", "E_dis total / E_kin"),
    ("dis_rolling", "E_dis rolling / E_kin"),
    ("dis_sliding", "E_dis sliding / E_kin"),
    ("dis_twisting", "E_dis twisting / E_kin"),
    ("dis_connection", "E_dis connection / E_kin"),
    ("dis_viscous", "E_dis viscous / E_kin"),
    ("ledger", "ledger error / E_kin"),
]


def fmt(x, d=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if isinstance(x, int):
        return str(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e-2 and abs(x) < 1e4:
        return f"{x:.{d + 1}g}"
    return f"{x:.{d - 1}e}"


class Runner:
    def __init__(self, cache, reuse, jobs):
        self.cache, self.reuse, self.jobs = cache, reuse, jobs
        os.makedirs(cache, exist_ok=True)
        # A private copy of the binary: a rebuild of build/agglo during the study (by anyone)
        # neither breaks it nor mixes two versions.
        self.binary = os.path.join(cache, "agglo")
        shutil.copy2(AGGLO, self.binary)
        self.pending = []
        self.ran = 0

    def path(self, name):
        return os.path.join(self.cache, name)

    def want(self, name, cmd):
        """Queue a run whose JSON result goes to cache/name.json (skipped if cached and --reuse)."""
        out = self.path(name)
        if self.reuse and (os.path.exists(out + ".json") or os.path.exists(os.path.join(out, "summary.json"))):
            return
        self.pending.append((name, cmd))

    def _run(self, item):
        name, cmd = item
        env = dict(os.environ, OMP_NUM_THREADS="1")
        t = time.time()
        r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{name}: {' '.join(cmd)}\n{r.stdout}\n{r.stderr}")
        return name, time.time() - t

    def flush(self):
        if not self.pending:
            return
        n = len(self.pending)
        print(f"running {n} cases with {self.jobs} job(s)", flush=True)
        with cf.ThreadPoolExecutor(self.jobs) as ex:
            for k, (name, sec) in enumerate(ex.map(self._run, self.pending), 1):
                print(f"  [{k}/{n}] {name}: {sec:.1f} s", flush=True)
        self.ran += n
        self.pending = []

    def load(self, name):
        with open(self.path(name) + ".json") as f:
            return json.load(f)


def kv(d):
    return [f"{k}={v}" for k, v in d.items()]


def two_cmd(runner, name, overrides):
    out = runner.path(name) + ".json"
    return [runner.binary, "run", TWO] + kv(overrides) + [f"out={out}"]


def agg_cmd(runner, name, overrides):
    out = runner.path(name)
    # sort_every=0: the study's figures in docs/accuracy.md were made before the scene renumbered
    # its grains by default; renumbering changes only round-off, and pinning it keeps every
    # figure reproducible to the last digit.
    return [runner.binary, "run", COLL] + kv(overrides) + [f"out={out}", "snapshots=0", "picture=false",
                                                   "progress=false", "sort_every=0"]


def agg_name(n, seed, dt, tol=1e-12, sw=""):
    return f"agg_n{n}_s{seed}_dt{dt:g}_tol{tol:g}{('_' + sw) if sw else ''}"


def agg_load(runner, name):
    with open(os.path.join(runner.path(name), "summary.json")) as f:
        s = json.load(f)
    e = s["energy"]
    k0 = e["initial_kinetic"]
    d = e["dissipated"]
    return dict(f_gro=s["f_gro"], n_largest=s["n_largest"], dis_total=d["total"] / k0,
                dis_rolling=d["rolling"] / k0, dis_sliding=d["sliding"] / k0,
                dis_twisting=d["twisting"] / k0, dis_connection=d["connection"] / k0,
                dis_viscous=d["viscous"] / k0, ledger=e["ledger_error"], wall=s["wall_seconds"],
                steps=s["steps"], particles=s["n_target"] + s["n_projectile"],
                contacts0=s["contacts_initial"])


def mean_std(xs):
    xs = [x for x in xs if x is not None]
    if not xs:
        return float("nan"), float("nan")
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, float("nan")
    return m, math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


def fit_order(xs, ys):
    """Least-squares slope of log y on log x (points with y > 0)."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if y and y > 0]
    if len(pts) < 2:
        return float("nan"), float("nan")
    n = len(pts)
    sx = sum(p[0] for p in pts); sy = sum(p[1] for p in pts)
    sxx = sum(p[0] ** 2 for p in pts); sxy = sum(p[0] * p[1] for p in pts)
    p = (n * sxy - sx * sy) / (n * sxx - sx * sx)
    c = math.exp((sy - p * sx) / n)
    return p, c


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="< 2 min smoke version (out/accuracy-quick/accuracy.md)")
    ap.add_argument("--reuse", action="store_true", help="keep cached results in out/accuracy*/")
    ap.add_argument("--jobs", type=int, default=1, help="cases run at once (default 1: clean timings)")
    args = ap.parse_args()
    cfg = QUICK if args.quick else FULL
    tag = "quick" if args.quick else "full"
    runner = Runner(os.path.join(ROOT, "out", "accuracy-" + tag), args.reuse, args.jobs)
    # The full study writes docs/accuracy.md; --quick writes out/accuracy-quick/accuracy.md.
    docpath = os.path.join(runner.cache if args.quick else os.path.join(ROOT, "docs"), "accuracy.md")
    figdir = os.path.join(os.path.dirname(docpath), "accuracy")
    os.makedirs(figdir, exist_ok=True)
    if not os.access(AGGLO, os.X_OK):
        sys.exit(f"{AGGLO} not found: cmake --build build --target agglo")
    t_start = time.time()

    # ---- two-grain probes ----
    dts, tols = cfg["dts"], cfg["tols"]
    for key, _, ov, _ in PROBES:
        for dt in dts:
            runner.want(f"two_{key}_dt{dt:g}", two_cmd(runner, f"two_{key}_dt{dt:g}", dict(ov, dt_tc=dt)))
        for tol in tols:
            runner.want(f"two_{key}_tol{tol:g}",
                        two_cmd(runner, f"two_{key}_tol{tol:g}", dict(ov, dt_tc=0.05, jkr_tolerance=tol)))
    # ---- aggregate collisions ----
    n0, t_end = cfg["agg_n"], cfg["agg_t_end"]
    base = dict(n=n0, t_end=t_end)
    agg_dt_runs = [(dt, s) for dt in cfg["agg_dts"] for s in cfg["agg_seeds"]] + list(cfg["agg_dt_extra"])
    for dt, s in agg_dt_runs:
        nm = agg_name(n0, s, dt)
        runner.want(nm, agg_cmd(runner, nm, dict(base, seed=s, dt_tc=dt)))
    for tol in cfg["agg_tols"]:
        for s in cfg["agg_tol_seeds"]:
            nm = agg_name(n0, s, 0.05, tol)
            runner.want(nm, agg_cmd(runner, nm, dict(base, seed=s, dt_tc=0.05, jkr_tolerance=tol)))
    for n in cfg["agg_sizes"]:
        for s in cfg["agg_size_seeds"]:
            if n == n0:
                continue
            nm = agg_name(n, s, 0.05)
            te = t_end * (n / n0) ** (1 / 3)
            runner.want(nm, agg_cmd(runner, nm, dict(n=n, t_end=f"{te:.4g}", seed=s, dt_tc=0.05)))
    for label, ov in SWITCHES[1:]:
        sw = "_".join(k for k in ov)
        for s in cfg["agg_switch_seeds"]:
            nm = agg_name(n0, s, 0.05, sw=sw + "_off")
            runner.want(nm, agg_cmd(runner, nm, dict(base, seed=s, dt_tc=0.05, **ov)))
    runner.flush()
    run_seconds = time.time() - t_start

    # ---- analysis ----
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    md = []
    w = md.append
    w("# Accuracy and cost: time step, solver tolerance, aggregate size, sub-models\n")
    w(f"*Generated by `OMP_NUM_THREADS=1 /usr/bin/python3 bench/accuracy/run_study.py"
      f"{' --quick' if args.quick else ''}` ({tag} study; {runner.ran} cases run in {run_seconds:.0f} s "
      f"on {platform.node()}, {os.cpu_count()} cores shared with other jobs, so wall seconds are "
      f"indicative; steps are exact). Do not edit by hand: change the script and re-run it.*\n")
    w("Ice (Table 1 of the reference paper), `law.adhesive_friction` with its defaults, "
      "velocity Verlet. **t_c = sqrt(m1 δ_c/F_c) = 2.736e-10 s** (docs/physics.md §1; the "
      "reduced-mass convention would be √2 smaller). The stability limit that `Simulation::run` "
      f"enforces is `max_stable_dt()` = 5.02e-11 s = {DT_LIMIT_TC:.4f} t_c; the largest step studied "
      "is 0.18 t_c.\n")

    # two-grain tables
    res = {}
    for key, label, ov, ana in PROBES:
        rd = {dt: runner.load(f"two_{key}_dt{dt:g}") for dt in dts}
        rt = {tol: runner.load(f"two_{key}_tol{tol:g}") for tol in tols}
        if ana == "analytic":
            ana = rd[dts[0]]["analytic"]
        res[key] = (label, rd, rt, ana)

    w("## 1. Two grains\n")
    w("Scenes: `bench/accuracy/two_grain.lua` (grains start exactly touching, so the contact forms "
      "at δ = 0 in the first step; docs/physics.md §7). *Sticking threshold*: bisection on the "
      "relative speed to 1e-7. *Restitution*: head-on, e = |v_after|/v. *Rolling*: two bonded grains "
      "at the equilibrium distance spinning oppositely at ω = 10 m/s / r1 about an axis normal "
      "to the contact (pure rolling); the rolling torque stops them after ~0.6 rad; the quantity "
      "is the rolling dissipation after 20 ns (analytic: E_rot(0) − ½k_rξ_crit², the spring energy "
      "left in the final elastic oscillation). Reference = the value at the smallest dt "
      f"({dts[0]} t_c) for the dt scan, at the tightest tolerance ({tols[0]:g}) for the tolerance scan.\n")
    w("### 1.1 Time step (jkr_tolerance = 1e-12)\n")
    head = "| quantity | analytic | " + " | ".join(f"{dt:g} t_c" for dt in dts) + " |"
    w("Value at each dt/t_c:\n")
    w(head)
    w("|" + "---|" * (len(dts) + 2))
    for key, (label, rd, rt, ana) in res.items():
        w(f"| {label} | {fmt(ana, 6) if ana else '—'} | " +
          " | ".join(fmt(rd[dt]["value"], 6) for dt in dts) + " |")
    w("\nRelative error against the smallest-dt reference, |Q(dt) − Q_ref| / |Q_ref|, and the "
      "fitted order p (error ∝ dt^p over the points above 1e-12):\n")
    w("| quantity | " + " | ".join(f"{dt:g} t_c" for dt in dts[1:]) + " | p | error vs analytic at 0.05 t_c |")
    w("|" + "---|" * (len(dts) + 2))
    orders = {}
    for key, (label, rd, rt, ana) in res.items():
        ref = rd[dts[0]]["value"]
        errs = [abs(rd[dt]["value"] - ref) / abs(ref) for dt in dts[1:]]
        p, c = fit_order(dts[1:], [e if e > 1e-12 else 0 for e in errs])
        orders[key] = (p, c, errs)
        ea = abs(rd[0.05]["value"] - ana) / abs(ana) if ana and 0.05 in rd else None
        w(f"| {label} | " + " | ".join(fmt(e, 2) for e in errs) + f" | {p:.2f} | {fmt(ea, 2)} |")
    cost_row = [sum(res[k][1][dt]["steps"] for k in res) for dt in dts]
    wall_row = [sum(res[k][1][dt]["wall_seconds"] for k in res) for dt in dts]
    w("\nCost of the six probes together (steps of a 2-grain scene; wall seconds):\n")
    w("| | " + " | ".join(f"{dt:g} t_c" for dt in dts) + " |")
    w("|" + "---|" * (len(dts) + 1))
    w("| steps | " + " | ".join(str(c) for c in cost_row) + " |")
    w("| wall s | " + " | ".join(f"{c:.2f}" for c in wall_row) + " |")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, (label, rd, rt, ana) in res.items():
        p, c, errs = orders[key]
        ax[0].loglog(dts[1:], [max(e, 1e-13) for e in errs], "o-", label=f"{label} (p = {p:.1f})")
    x = [dts[1], dts[-1]]
    ax[0].loglog(x, [1e-4 * (xx / 0.05) ** 2 for xx in x], "k--", lw=0.8, label="∝ dt²")
    ax[0].axvline(DT_LIMIT_TC, color="r", lw=0.8)
    ax[0].set_xlabel("dt / t_c"); ax[0].set_ylabel("relative error vs smallest dt")
    ax[0].legend(fontsize=6.5); ax[0].set_title("two grains: error vs time step")
    for key, (label, rd, rt, ana) in res.items():
        ref = rt[tols[0]]["value"]
        ax[1].loglog(tols[1:], [max(abs(rt[t]["value"] - ref) / abs(ref), 1e-17) for t in tols[1:]],
                     "o-", label=label)
    ax[1].set_xlabel("jkr_tolerance"); ax[1].set_ylabel("relative error vs tightest tolerance")
    ax[1].set_title("two grains, dt = 0.05 t_c: error vs a(δ) tolerance (1e-17 = exact)")
    ax[1].legend(fontsize=6.5)
    fig.tight_layout(); fig.savefig(os.path.join(figdir, "two_grains.png"), dpi=110); plt.close(fig)
    rel = os.path.relpath(figdir, os.path.dirname(docpath))
    w(f"\n![two grains](./{rel}/two_grains.png)\n")

    w("### 1.2 a(δ) solver tolerance (dt = 0.05 t_c)\n")
    w("Relative difference from the tightest tolerance at the same step, and the wall seconds "
      "of all six probes:\n")
    w("| quantity | " + " | ".join(f"{t:g}" for t in tols[1:]) + " |")
    w("|" + "---|" * len(tols))
    for key, (label, rd, rt, ana) in res.items():
        ref = rt[tols[0]]["value"]
        w(f"| {label} | " + " | ".join(fmt(abs(rt[t]["value"] - ref) / abs(ref), 2) for t in tols[1:]) + " |")
    w("| wall s (six probes) | " + " | ".join(f"{sum(res[k][2][t]['wall_seconds'] for k in res):.3f}"
                                            for t in tols[1:]) + " |")

    # ---- aggregates ----
    seeds = cfg["agg_seeds"]
    A = {}
    for dt, s in agg_dt_runs:
        A[(dt, s)] = agg_load(runner, agg_name(n0, s, dt))
    ref_dt = cfg["agg_dts"][0]
    w("\n## 2. Reference aggregate collision\n")
    a0 = A[(ref_dt, seeds[0])]
    w(f"`scenes/aggregate_collision.lua n={n0} t_end={t_end:g} sort_every=0` (two BPCA aggregates of {n0} grains, "
      f"v = 39.8 m/s, B² = 0.5, the paper's ice; {a0['contacts0']} initial contacts), seeds "
      f"{', '.join(map(str, seeds))} (the seed sets both aggregates and the impact geometry). By "
      f"t_end = {t_end * 1e6:g} µs the fragments have separated and ≳95 % of the final dissipation "
      "is booked. Dissipation is given as a fraction of the initial kinetic energy; the ledger "
      "error is (E(t_end) − E(0)) / E_kin(0). Reference: dt = "
      f"{ref_dt} t_c of the same seed.\n")
    w("**Chaos.** A collision of hundreds of grains is chaotic: a change of the last bit at one "
      "contact grows until the two runs differ like two seeds. So the difference to the reference "
      "has a systematic part (the discretisation error) and a chaotic part, bounded by the "
      "seed-to-seed scatter (physical variability of the experiment). A step is accurate enough "
      "when its systematic error is well below that scatter.\n")
    dts_a = cfg["agg_dts"]
    w("### 2.1 Time step\n")
    w("Mean over seeds (± standard deviation across seeds):\n")
    w("| quantity | " + " | ".join(f"{dt:g} t_c" for dt in dts_a) + " |")
    w("|" + "---|" * (len(dts_a) + 1))
    for k, label in AGG_KEYS:
        cells = []
        for dt in dts_a:
            m, sd = mean_std([A[(dt, s)][k] for s in seeds])
            cells.append(fmt(m) + ("" if math.isnan(sd) else f" ± {fmt(sd, 2)}"))
        w(f"| {label} | " + " | ".join(cells) + " |")
    walls = [mean_std([A[(dt, s)]["wall"] for s in seeds])[0] for dt in dts_a]
    w("| wall s | " + " | ".join(f"{x:.1f}" for x in walls) + " |")
    w("| steps | " + " | ".join(str(A[(dt, seeds[0])]["steps"]) for dt in dts_a) + " |")
    w("\nMean over seeds of |Q(dt) − Q(dt_ref)| (same seed), against the seed-to-seed standard "
      "deviation at the reference step (the physical scatter):\n")
    w("| quantity | " + " | ".join(f"{dt:g} t_c" for dt in dts_a[1:]) + " | seed scatter |")
    w("|" + "---|" * (len(dts_a) + 1))
    agg_err = {}
    for k, label in AGG_KEYS:
        errs = [mean_std([abs(A[(dt, s)][k] - A[(ref_dt, s)][k]) for s in seeds])[0] for dt in dts_a[1:]]
        agg_err[k] = errs
        scat = mean_std([A[(ref_dt, s)][k] for s in seeds])[1]
        w(f"| {label} | " + " | ".join(fmt(e, 2) for e in errs) + f" | {fmt(scat, 2)} |")
    extra = [(dt, s) for dt, s in cfg["agg_dt_extra"]]
    if extra:
        w("\nConvergence of the reference itself (same seed, smaller step):\n")
        w("| quantity | " + " | ".join(f"{dt:g} t_c (seed {s})" for dt, s in extra) +
          f" | {ref_dt:g} t_c | difference |")
        w("|---|" + "---|" * (len(extra) + 2))
        for k, label in AGG_KEYS:
            for dt, s in extra:
                w(f"| {label} | {fmt(A[(dt, s)][k])} | {fmt(A[(ref_dt, s)][k])} | "
                  f"{fmt(abs(A[(dt, s)][k] - A[(ref_dt, s)][k]), 2)} |")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for k, label in AGG_KEYS:
        if k == "n_largest":
            continue
        ax[0].loglog(dts_a[1:], [max(e, 1e-9) for e in agg_err[k]], "o-", label=label)
    ax[0].loglog(x := [dts_a[1], dts_a[-1]], [1e-3 * (xx / 0.05) ** 2 for xx in x], "k--", lw=0.8, label="∝ dt²")
    ax[0].set_xlabel("dt / t_c"); ax[0].set_ylabel(f"mean |Q(dt) − Q({ref_dt:g} t_c)| over seeds")
    ax[0].set_title(f"aggregate collision, n = {n0} + {n0}"); ax[0].legend(fontsize=6.5)
    for s in seeds:
        ax[1].semilogx(dts_a, [A[(dt, s)]["dis_total"] for dt in dts_a], "o-", label=f"E_dis/E_kin seed {s}")
        ax[1].semilogx(dts_a, [A[(dt, s)]["f_gro"] for dt in dts_a], "s--", label=f"f_gro seed {s}")
    ax[1].set_xlabel("dt / t_c"); ax[1].set_title("values per seed"); ax[1].legend(fontsize=6.5)
    fig.tight_layout(); fig.savefig(os.path.join(figdir, "aggregate_dt.png"), dpi=110); plt.close(fig)
    w(f"\n![aggregate dt](./{rel}/aggregate_dt.png)\n")

    # tolerance
    w("### 2.2 a(δ) solver tolerance (dt = 0.05 t_c)\n")
    w("| quantity | " + " | ".join(f"tol {t:g}, seed {s}" for t in cfg["agg_tols"] for s in cfg["agg_tol_seeds"]) + " |")
    w("|---|" + "---|" * (len(cfg["agg_tols"]) * len(cfg["agg_tol_seeds"])))
    T = {(t, s): agg_load(runner, agg_name(n0, s, 0.05, t)) for t in cfg["agg_tols"] for s in cfg["agg_tol_seeds"]}
    for k, label in AGG_KEYS + [("wall", "wall s")]:
        w(f"| {label} (Δ vs 1e-12) | " + " | ".join(
            fmt(T[(t, s)][k] - A[(0.05, s)][k], 2) for t in cfg["agg_tols"] for s in cfg["agg_tol_seeds"]) + " |")

    # size
    w("\n### 2.3 Aggregate size (dt = 0.05 t_c, t_end ∝ n^{1/3})\n")
    w("Smaller aggregates are a different experiment, not a discretisation of the same one: the "
      "table shows how the observables and the cost move with n, with the largest n as reference.\n")
    S = {}
    for n in cfg["agg_sizes"]:
        for s in cfg["agg_size_seeds"]:
            S[(n, s)] = A[(0.05, s)] if n == n0 else agg_load(runner, agg_name(n, s, 0.05))
    w("| quantity | " + " | ".join(f"n = {n}" for n in cfg["agg_sizes"]) + " |")
    w("|---|" + "---|" * len(cfg["agg_sizes"]))
    for k, label in AGG_KEYS + [("wall", "wall s"), ("steps", "steps")]:
        cells = []
        for n in cfg["agg_sizes"]:
            m, sd = mean_std([S[(n, s)][k] for s in cfg["agg_size_seeds"]])
            cells.append(fmt(m) + ("" if math.isnan(sd) else f" ± {fmt(sd, 2)}"))
        w(f"| {label} | " + " | ".join(cells) + " |")
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    ns = cfg["agg_sizes"]
    for k, label in AGG_KEYS:
        if k in ("n_largest", "ledger"):
            continue
        ms = [mean_std([S[(n, s)][k] for s in cfg["agg_size_seeds"]]) for n in ns]
        ax[0].errorbar(ns, [m for m, _ in ms], yerr=[0 if math.isnan(sd) else sd for _, sd in ms],
                       marker="o", capsize=3, label=label)
    ax[0].set_xscale("log"); ax[0].set_xlabel("grains per aggregate"); ax[0].legend(fontsize=6.5)
    ax[0].set_title("observables vs aggregate size (dt = 0.05 t_c)")
    ax[1].loglog(ns, [mean_std([S[(n, s)]["wall"] for s in cfg["agg_size_seeds"]])[0] for n in ns], "o-")
    ax[1].set_xlabel("grains per aggregate"); ax[1].set_ylabel("wall s"); ax[1].set_title("cost")
    fig.tight_layout(); fig.savefig(os.path.join(figdir, "aggregate_size.png"), dpi=110); plt.close(fig)
    w(f"\n![aggregate size](./{rel}/aggregate_size.png)\n")

    # switches
    w("### 2.4 Sub-models switched off (dt = 0.05 t_c)\n")
    w("Mean over seeds; 'Δ' columns are the change against all-on for the same seeds:\n")
    SW = {}
    for label, ov in SWITCHES:
        sw = "_".join(k for k in ov)
        SW[label] = [A[(0.05, s)] if not ov else agg_load(runner, agg_name(n0, s, 0.05, sw=sw + "_off"))
                     for s in cfg["agg_switch_seeds"]]
    cols = [k for k, _ in AGG_KEYS] + ["wall"]
    w("| variant | " + " | ".join(lbl for _, lbl in AGG_KEYS) + " | wall s |")
    w("|---|" + "---|" * len(cols))
    for label, runs in SW.items():
        w(f"| {label} | " + " | ".join(fmt(mean_std([r[k] for r in runs])[0]) for k in cols) + " |")
    fig, ax = plt.subplots(figsize=(9, 4))
    mech = ["rolling", "sliding", "twisting", "connection", "viscous"]
    bottom = [0.0] * len(SW)
    labels = list(SW)
    for mname in mech:
        vals = [mean_std([r["dis_" + mname] for r in SW[l]])[0] for l in labels]
        ax.bar(labels, vals, bottom=bottom, label=mname)
        bottom = [b + v for b, v in zip(bottom, vals)]
    ax.plot(labels, [mean_std([r["f_gro"] for r in SW[l]])[0] for l in labels], "k*", ms=10, label="f_gro")
    ax.set_ylabel("E_dis / E_kin (stacked); f_gro"); ax.legend(fontsize=7); ax.tick_params(axis="x", labelsize=7)
    ax.set_title(f"sub-models off, n = {n0} + {n0}, dt = 0.05 t_c")
    fig.tight_layout(); fig.savefig(os.path.join(figdir, "aggregate_switches.png"), dpi=110); plt.close(fig)
    w(f"\n![switches](./{rel}/aggregate_switches.png)\n")

    # ---- recommendations and the integrator question ----
    p_st, c_st, e_st = orders["stick0"]
    err05 = {k: orders[k][2][dts[1:].index(0.05)] for k in orders if 0.05 in dts[1:]}
    wall05 = mean_std([A[(0.05, s)]["wall"] for s in seeds])[0]
    w("\n## 3. Recommendations\n")
    N = {}  # numbers for the hand-written text: <probe>_<dt*1000> relative errors etc.
    tag_dt = lambda dt: f"{round(dt * 1000):03d}"
    for key in orders:
        for dt, e in zip(dts[1:], orders[key][2]):
            N[f"{key}_{tag_dt(dt)}"] = fmt(e, 2)
        N[f"{key}_p"] = f"{orders[key][0]:.1f}"
        ana = res[key][3]
        for dt in dts:
            N[f"{key}_ana_{tag_dt(dt)}"] = fmt(abs(res[key][1][dt]["value"] - ana) / abs(ana), 2) if ana else "—"
        N[f"{key}_tolmax"] = fmt(max(abs(res[key][2][t]["value"] - res[key][2][tols[0]]["value"])
                                     / abs(res[key][2][tols[0]]["value"]) for t in tols), 2)
    for k, _ in AGG_KEYS:
        for dt, e in zip(dts_a[1:], agg_err[k]):
            N[f"agg_{k}_{tag_dt(dt)}"] = fmt(e, 2)
        N[f"agg_{k}_scatter"] = fmt(mean_std([A[(ref_dt, s)][k] for s in seeds])[1], 2)
        N[f"agg_{k}_ref"] = fmt(mean_std([A[(ref_dt, s)][k] for s in seeds])[0], 3)
    for dt in dts_a:
        N[f"ledger_{tag_dt(dt)}"] = fmt(mean_std([abs(A[(dt, s)]["ledger"]) for s in seeds])[0], 2)
        N[f"wall_{tag_dt(dt)}"] = f"{mean_std([A[(dt, s)]['wall'] for s in seeds])[0]:.1f}"
        N[f"steps_{tag_dt(dt)}"] = str(A[(dt, seeds[0])]["steps"])
    N["n0"] = str(n0)
    with open(os.path.join(runner.cache, "numbers.json"), "w") as f:
        json.dump(N, f, indent=1, sort_keys=True)
    w(RECOMMEND.format_map(Missing(N)))
    w("\n## 4. Would a second integrator pay for itself?\n")
    w(INTEGRATOR.format_map(Missing(N)))
    w("\n## 5. Reproduce\n")
    w("```\ncmake --build build -j2 --target agglo\n"
      f"OMP_NUM_THREADS=1 /usr/bin/python3 bench/accuracy/run_study.py{' --quick' if args.quick else ''}"
      "   # --reuse: only re-render from out/accuracy-*/\n```\n"
      "The stability tests that go with this page are in `tests/stability/` "
      "(`build/tests/agglo_tests_stability`); §6 summarises them (hand-written in "
      "`bench/accuracy/stability.md`; §3–4 in `recommend.md.in`, `integrator.md.in`, filled in with "
      "the measured numbers).\n")
    w(STABILITY.format_map(Missing(N)))
    with open(docpath, "w") as f:
        f.write("\n".join(md) + "\n")
    print(f"wrote {os.path.relpath(docpath, ROOT)} and {os.path.relpath(figdir, ROOT)}/*.png "
          f"({runner.ran} cases, {time.time() - t_start:.0f} s)")


class Missing(dict):
    """Numbers the quick study does not measure show as n/a in the text."""
    def __missing__(self, key):
        return "n/a"


def _read(name):
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), name)) as f:
        return f.read()


RECOMMEND = _read("recommend.md.in")
INTEGRATOR = _read("integrator.md.in")
STABILITY = _read("stability.md")

if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""LAMMPS side of the agglo-vs-LAMMPS performance benchmark.

Reads an agglo particle file (``# agglo-particles 1``), converts it to a LAMMPS
data file (atom_style sphere, with velocities), writes a LAMMPS input that uses
``pair_style granular`` with JKR + viscoelastic damping + Mindlin sliding +
SDS rolling + Marshall twisting (constants mapped from our adhesive law, see
MAPPING.md), runs LAMMPS on 1 or 2 MPI ranks, parses the loop time and writes
a JSON report with the wall-clock cost per particle-step.

Only the standard library and numpy are used (run with /usr/bin/python3).

Example:
    /usr/bin/python3 bench/lammps/run_lammps.py --particles two_bpca.txt \
        --steps 5000 --ranks 2 --out-json lammps_2r.json
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HEADER = "# agglo-particles 1"

# ---------------------------------------------------------------------------
# Material constants (ice; /work/shared/physics-reference.md section 1)
# ---------------------------------------------------------------------------
ICE = dict(
    rho=1000.0,      # kg/m^3 (not in the particle file)
    E=7.0e9,         # Young's modulus, Pa
    nu=0.25,         # Poisson ratio
    gamma=0.1,       # surface energy per surface, J/m^2 (work of adhesion 2*gamma)
    t_vis=6.0e-12,   # viscoelastic time scale T_vis, s
    xi_crit=0.8e-9,  # critical rolling displacement, m
)


def read_particles(path):
    """Read an agglo particle file. Returns (pos[N,3], radius[N], vel[N,3], group[N])."""
    with open(path, "r") as f:
        first = f.readline().rstrip("\n")
        if first.strip() != HEADER:
            raise ValueError("%s: first line must be %r, got %r" % (path, HEADER, first))
        rows = []
        for lineno, line in enumerate(f, start=2):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            parts = s.split()
            if len(parts) != 8:
                raise ValueError("%s:%d: expected 8 columns 'x y z radius vx vy vz group', got %d"
                                 % (path, lineno, len(parts)))
            vals = [float(p) for p in parts[:7]]
            grp = int(parts[7])
            rows.append(vals + [grp])
    if not rows:
        raise ValueError("%s: no particles" % path)
    a = np.array(rows, dtype=float)
    return a[:, 0:3].copy(), a[:, 3].copy(), a[:, 4:7].copy(), a[:, 7].astype(int)


def shrink_groups(pos, group, eps):
    """Scale positions about each group's centre by (1 - eps).

    Hit-and-stick aggregates are built with neighbours exactly touching
    (delta = 0); LAMMPS's jkr model only creates a contact for a strictly
    positive overlap (rsq < (ri+rj)^2), so a tiny compression makes the
    initial bonds register. eps = 1e-6 gives an overlap of 2e-13 m for
    r = 1e-7 m touching pairs (2.4e-4 delta_c), far above round-off."""
    out = pos.copy()
    for g in np.unique(group):
        m = group == g
        c = pos[m].mean(axis=0)
        out[m] = c + (pos[m] - c) * (1.0 - eps)
    return out


def lammps_params(r1, mat):
    """Map our adhesive law constants to LAMMPS pair_style granular parameters.

    All identical spheres of radius r1. See MAPPING.md for the reasoning."""
    E, nu, gamma = mat["E"], mat["nu"], mat["gamma"]
    R = r1 / 2.0                                   # reduced radius
    Estar = E / (2.0 * (1.0 - nu * nu))            # = LAMMPS E_eff for identical particles
    G = E / (2.0 * (1.0 + nu))
    Gstar = G / (2.0 * (2.0 - nu))                 # = LAMMPS mix_stiffnessG (NULL k_t uses 8*G*)
    m1 = 4.0 / 3.0 * math.pi * mat["rho"] * r1 ** 3
    meff = m1 / 2.0
    Fc = 3.0 * math.pi * gamma * R                 # pull-off force, = LAMMPS F_pulloff
    a0 = (9.0 * math.pi * gamma * R * R / Estar) ** (1.0 / 3.0)
    # normal damping: ours F_vis = c_v a ddelta/dt, c_v = 2 E* T_vis / nu^2;
    # LAMMPS viscoelastic: F_damp = eta_n0 * a * meff * ddelta/dt
    c_v = 2.0 * Estar * mat["t_vis"] / nu ** 2
    eta_n0 = c_v / meff
    # sliding: ours k_s = 8 a0 G*, cap F_s,crit = k_s zeta_crit (zeta_crit = (2-nu) a0/(16 pi));
    # LAMMPS mindlin NULL: k_t a = 8 G* a (= k_s at a = a0), cap mu_s |F_ne + 2 F_c| = 2 mu_s F_c at eq.
    k_s = 8.0 * a0 * Gstar
    zeta_crit = (2.0 - nu) * a0 / (16.0 * math.pi)
    Fs_crit = k_s * zeta_crit
    mu_s = Fs_crit / (2.0 * Fc)
    # rolling: ours k_r = 4 F_c / R, torque k_r R xi, M_r,crit = 4 F_c xi_crit;
    # LAMMPS sds: torque R k_roll xi_roll, cap R mu_roll |F_ne + 2 F_c| = 2 R mu_roll F_c at eq.
    k_roll = 4.0 * Fc / R
    M_r_crit = 4.0 * Fc * mat["xi_crit"]
    mu_roll = M_r_crit / (R * 2.0 * Fc)            # = 2 xi_crit / R
    # LAMMPS jkr breaks an existing contact at delta = delta_pulloff (< 0), where its
    # contact radius is a_p = (9 pi gamma R^2 / (4 E*))^(1/3) = a0 / 4^(1/3)
    a_p = (9.0 * math.pi * gamma * R * R / (4.0 * Estar)) ** (1.0 / 3.0)
    delta_pulloff = a_p * a_p / R - 2.0 * math.sqrt(math.pi * gamma * a_p / Estar)
    delta_c = a0 * a0 / (2.0 * 6.0 ** (1.0 / 3.0) * R)
    # twisting (only for --twisting sds): ours k_t = (16/3) G_t a0^3 with G_t = G/2,
    # M_t,crit = k_t phi_crit, phi_crit = 1/(16 pi); LAMMPS sds cap mu_twist |F_ne + 2 F_c|
    k_t = 16.0 / 3.0 * (G / 2.0) * a0 ** 3
    M_t_crit = k_t / (16.0 * math.pi)
    mu_twist_sds = M_t_crit / (2.0 * Fc)
    return dict(R=R, Estar=Estar, k_t=k_t, M_t_crit=M_t_crit, mu_twist_sds=mu_twist_sds,
                delta_pulloff=delta_pulloff, delta_c=delta_c, G=G, Gstar=Gstar, m1=m1, meff=meff, Fc=Fc, a0=a0,
                c_v=c_v, eta_n0=eta_n0, k_s=k_s, zeta_crit=zeta_crit, Fs_crit=Fs_crit,
                mu_s=mu_s, k_roll=k_roll, M_r_crit=M_r_crit, mu_roll=mu_roll,
                # derived LAMMPS twisting marshall values at a = a0 (for the report)
                k_twist_marshall_a0=0.5 * 8.0 * Gstar * a0 ** 3,
                M_twist_crit_marshall_a0=(2.0 / 3.0) * a0 * mu_s * 2.0 * Fc)


def write_data(path, pos, rad, vel, group, rho, margin):
    n = len(rad)
    lo = pos.min(axis=0) - rad.max() - margin
    hi = pos.max(axis=0) + rad.max() + margin
    types = group - group.min() + 1
    ntypes = int(types.max())
    with open(path, "w") as f:
        f.write("LAMMPS data file from agglo particle file (atom_style sphere, SI)\n\n")
        f.write("%d atoms\n%d atom types\n\n" % (n, ntypes))
        for k, ax in enumerate("xyz"):
            f.write("%.17g %.17g %slo %shi\n" % (lo[k], hi[k], ax, ax))
        f.write("\nAtoms # sphere\n\n")
        for i in range(n):
            # atom-ID atom-type diameter density x y z
            f.write("%d %d %.17g %.17g %.17g %.17g %.17g\n"
                    % (i + 1, types[i], 2.0 * rad[i], rho, pos[i, 0], pos[i, 1], pos[i, 2]))
        f.write("\nVelocities\n\n")
        for i in range(n):
            # atom-ID vx vy vz wx wy wz
            f.write("%d %.17g %.17g %.17g 0 0 0\n" % (i + 1, vel[i, 0], vel[i, 1], vel[i, 2]))
    return ntypes


def twist_spec(args, p):
    if args.twisting == "marshall":
        # k_twist = 0.5 (8 G* a) a^2, mu_twist = (2/3) a mu_s (all from the sliding model)
        return "twisting marshall"
    # sds with our constants: k_t = (16/3) G_t a0^3 (G_t = G/2), cap k_t phi_crit at F_ne = 0
    return "twisting sds %.10g 0.0 %.10g" % (p["k_t"], p["mu_twist_sds"])


def write_input(path, data_name, p, args, r1, rmax, check):
    skin = args.skin_factor * r1
    lines = [
        "# agglo benchmark: LAMMPS pair_style granular (jkr) -- generated by run_lammps.py",
        "units si",
        "atom_style sphere",
        "atom_modify map array",
        "boundary m m m",
        "newton on",
        "comm_modify vel yes",
        "read_data %s" % data_name,
        "neighbor %.6g bin" % skin,
        "neigh_modify delay 0 every 1 check yes",
        # Explicit global cutoff: in this LAMMPS build (29Sep2021) the automatic cutoff is
        # 2 r_max + delta_pulloff with delta_pulloff < 0, i.e. *shorter* than contact; harmless
        # for the forces while skin >> |delta_pulloff|, but we set it right: 2 r_max + 1.01|delta_pulloff|.
        "pair_style granular %.10g" % (2.0 * rmax - 1.01 * p["delta_pulloff"]),
        # jkr E eta_n0 nu gamma | damping viscoelastic | tangential mindlin k_t x_gamma,t mu_s |
        # rolling sds k_roll gamma_roll mu_roll | twisting marshall
        "pair_coeff * * jkr %.10g %.10g %.10g %.10g damping viscoelastic "
        "tangential mindlin NULL 0.0 %.10g rolling sds %.10g 0.0 %.10g %s"
        % (args.E, p["eta_n0"], args.nu, args.gamma, p["mu_s"], p["k_roll"], p["mu_roll"],
           twist_spec(args, p)),
        "fix integ all nve/sphere",
        "timestep %.10g" % args.dt,
    ]
    if check:
        # Diagnostics (only with --check; they add cost on thermo steps):
        # overlapping pairs (delta > 0) = sum(contact/atom)/2 and radius of gyration per group.
        lines += [
            "group g0 type 1",
            "group g1 type 2",
            "compute cn all contact/atom",
            "compute ncont all reduce sum c_cn",
            "variable npairs equal c_ncont/2",
            "compute rg0 g0 gyration",
            "compute rg1 g1 gyration",
            "compute ke all ke",
            "compute erot all erotate/sphere",
            "thermo_style custom step time v_npairs c_rg0 c_rg1 c_ke c_erot",
            "thermo_modify norm no",
            "thermo %d" % max(1, args.steps // 10),
        ]
    else:
        lines += [
            "thermo_style custom step time ke",
            "thermo_modify norm no",
            "thermo %d" % max(1, args.steps),
        ]
    lines.append("run %d" % args.steps)
    if check:
        # fragment analysis: clusters of particles within LAMMPS's jkr breaking
        # distance 2 r1 - delta_pulloff (which is also the pair cutoff)
        lines += [
            "compute clus all cluster/atom %.10g" % (2.0 * r1 - 0.999 * p["delta_pulloff"]),
            "dump fin all custom 1 final.dump id type c_clus c_cn",
            "dump_modify fin sort id",
            "run 0 post no",
        ]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def mpirun_cmd(args):
    if args.ranks == 1 and not args.force_mpirun:
        return []
    launcher = shutil.which(args.mpirun)
    if launcher is None:
        raise SystemExit("run_lammps: MPI launcher %r not found; install it with tools/install_peers.sh"
                         % args.mpirun)
    cmd = [launcher, "-np", str(args.ranks)]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    cmd += ["-x", "OMP_NUM_THREADS=1"]
    return cmd


LOOP_RE = re.compile(r"Loop time of\s+([0-9.eE+-]+)\s+on\s+(\d+)\s+procs\s+for\s+(\d+)\s+steps\s+with\s+(\d+)\s+atoms")
VERSION_RE = re.compile(r"^LAMMPS \((.*)\)\s*$", re.M)


def parse_log(text):
    loops = [(float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4)))
             for m in LOOP_RE.finditer(text)]
    vm = VERSION_RE.search(text)
    return loops, (vm.group(1) if vm else None)


def parse_thermo(text):
    """Return the rows of the first thermo block (list of dict)."""
    out = []
    lines = text.splitlines()
    for i, l in enumerate(lines):
        if l.split()[:1] == ["Step"]:
            keys = l.split()
            for l2 in lines[i + 1:]:
                if l2.startswith("Loop time"):
                    break
                vals = l2.split()
                if len(vals) == len(keys):
                    try:
                        out.append(dict(zip(keys, map(float, vals))))
                    except ValueError:
                        break
            break
    return out


def analyse_dump(path):
    with open(path) as f:
        lines = f.read().splitlines()
    i = lines.index("ITEM: ATOMS id type c_clus c_cn")
    arr = np.array([l.split() for l in lines[i + 1:]], dtype=float)
    clus = arr[:, 2].astype(int)
    _, counts = np.unique(clus, return_counts=True)
    counts = np.sort(counts)[::-1]
    return dict(n_fragments=int(len(counts)), largest_fragments=[int(c) for c in counts[:5]],
                n_overlapping_pairs_final=int(round(arr[:, 3].sum() / 2)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--particles", required=True, help="agglo particle file (# agglo-particles 1)")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--ranks", type=int, default=1, choices=[1, 2])
    ap.add_argument("--dt", type=float, default=1.4e-11, help="time step in s (default 1.4e-11)")
    ap.add_argument("--out-json", default=None)
    ap.add_argument("--lmp", default="lmp", help="LAMMPS binary (Debian: /usr/bin/lmp)")
    ap.add_argument("--mpirun", default="mpirun", help="MPI launcher (Debian: OpenMPI mpirun)")
    ap.add_argument("--force-mpirun", action="store_true", help="use mpirun also for 1 rank")
    ap.add_argument("--shrink", type=float, default=1e-6,
                    help="scale positions about each group centre by (1-shrink) (default 1e-6)")
    ap.add_argument("--skin-factor", type=float, default=0.1, help="neighbor skin in units of r1")
    ap.add_argument("--xi-crit", type=float, default=ICE["xi_crit"], help="critical rolling displacement (m)")
    ap.add_argument("--t-vis", type=float, default=ICE["t_vis"], help="viscoelastic time T_vis (s)")
    ap.add_argument("--E", type=float, default=ICE["E"])
    ap.add_argument("--nu", type=float, default=ICE["nu"])
    ap.add_argument("--gamma", type=float, default=ICE["gamma"], help="surface energy per surface (J/m^2)")
    ap.add_argument("--twisting", choices=["marshall", "sds"], default="marshall",
                    help="marshall (default; k and cap derived from mindlin) or sds with our k_t, M_t,crit")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run LAMMPS this many times; loop_seconds is the minimum (all are reported)")
    ap.add_argument("--check", action="store_true",
                    help="add diagnostics (contacts, R_g, fragments); do not use for timing")
    ap.add_argument("--workdir", default=None, help="keep LAMMPS files here (default: temp dir, removed)")
    args = ap.parse_args(argv)

    pos, rad, vel, group = read_particles(args.particles)
    n = len(rad)
    r1 = float(rad[0])
    if not np.allclose(rad, r1, rtol=1e-12):
        print("warning: radii differ; friction caps are mapped for r1 = %g m" % r1, file=sys.stderr)
    mat = dict(ICE, E=args.E, nu=args.nu, gamma=args.gamma, t_vis=args.t_vis, xi_crit=args.xi_crit)
    p = lammps_params(r1, mat)
    pos_l = shrink_groups(pos, group, args.shrink) if args.shrink > 0 else pos

    workdir = args.workdir or tempfile.mkdtemp(prefix="agglo_lammps_")
    os.makedirs(workdir, exist_ok=True)
    write_data(os.path.join(workdir, "data.lmp"), pos_l, rad, vel, group, mat["rho"], margin=2.0 * r1)
    write_input(os.path.join(workdir, "in.lmp"), "data.lmp", p, args, r1, float(rad.max()), args.check)

    lmp = shutil.which(args.lmp)
    if not lmp:
        raise SystemExit("run_lammps: LAMMPS binary %r not found; install it with tools/install_peers.sh"
                         % args.lmp)
    cmd = mpirun_cmd(args) + [lmp, "-in", "in.lmp", "-log", "log.lammps", "-screen", "none", "-nocite"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    logpath = os.path.join(workdir, "log.lammps")
    all_loops = []
    load_before = os.getloadavg()
    for _ in range(max(1, args.repeat)):
        proc = subprocess.run(cmd, cwd=workdir, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              universal_newlines=True)
        text = open(logpath).read() if os.path.exists(logpath) else ""
        if proc.returncode != 0:
            sys.stderr.write(proc.stdout[-4000:] + "\n" + text[-4000:] + "\n")
            raise SystemExit("LAMMPS failed (rc=%d), files in %s" % (proc.returncode, workdir))
        loops, version = parse_log(text)
        if not loops:
            raise SystemExit("could not find 'Loop time' in %s" % logpath)
        all_loops.append(loops[0])                  # the timed run is the first run
    load_after = os.getloadavg()
    loop_s, nprocs, nsteps, natoms = min(all_loops)
    report = dict(
        n_particles=int(natoms),
        steps=int(nsteps),
        ranks=int(nprocs),
        dt=args.dt,
        loop_seconds=loop_s,
        seconds_per_particle_step=loop_s / (natoms * nsteps),
        core_seconds_per_particle_step=loop_s * nprocs / (natoms * nsteps),
        loop_seconds_all=[l[0] for l in all_loops],
        loadavg_1min_before_after=[load_before[0], load_after[0]],
        lammps_version=version,
        command=" ".join(cmd),
        diagnostics_enabled=bool(args.check),
        lammps_parameters=dict(
            pair_coeff=[l for l in open(os.path.join(workdir, "in.lmp")) if l.startswith("pair_coeff")][0].strip(),
            **{k: p[k] for k in ("eta_n0", "mu_s", "k_roll", "mu_roll", "Fc", "a0",
                                 "k_s", "Fs_crit", "delta_c", "delta_pulloff", "k_t", "M_t_crit", "M_r_crit", "k_twist_marshall_a0",
                                 "M_twist_crit_marshall_a0")}),
    )
    if args.check:
        rows = parse_thermo(text)
        if rows:
            report["thermo_first"] = rows[0]
            report["thermo_last"] = rows[-1]
        dump = os.path.join(workdir, "final.dump")
        if os.path.exists(dump):
            report.update(analyse_dump(dump))
    js = json.dumps(report, indent=2)
    if args.out_json:
        with open(args.out_json, "w") as f:
            f.write(js + "\n")
    print(js)
    if args.workdir is None:
        shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()

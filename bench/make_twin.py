#!/usr/bin/python3
"""Writes two copies of an agglo particle file, the second shifted along x.

    bench/make_twin.py two_bpca_1000.txt twin_1000.txt [--shift 2e-5]

The copies never interact (the default 20 um is far beyond any reach), so the twin scene does
twice the work of the original, with few grains near the cut between two threads' parts. The
experiment of docs/performance-history.md (fourteenth pass, "where a 2-thread step goes")
compares the two files' speed-ups on two threads to separate the cost of the grains at the cut
from all the rest.
"""
import argparse
import os
import tempfile


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source")
    ap.add_argument("target")
    ap.add_argument("--shift", type=float, default=2e-5, help="x offset of the second copy (m)")
    args = ap.parse_args()
    with open(args.source) as f:
        lines = f.read().splitlines()
    header = [l for l in lines if l.startswith("#")]
    rows = [l for l in lines if l.strip() and not l.startswith("#")]
    out = ["# particles %d" % (2 * len(rows)) if h.startswith("# particles") else h for h in header]
    out += rows
    for row in rows:
        x, rest = row.split(None, 1)
        out.append("%r %s" % (float(x) + args.shift, rest))
    # Written beside the target and renamed: a half-written file never takes its name.
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.target)))
    with os.fdopen(fd, "w") as f:
        f.write("\n".join(out) + "\n")
    os.replace(tmp, args.target)
    print("wrote %s: two copies of %d grains" % (args.target, len(rows)))


if __name__ == "__main__":
    main()

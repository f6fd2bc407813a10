#!/usr/bin/python3
"""Writes K copies of an agglo particle file side by side along x (K = 2 by default).

    bench/make_copies.py two_bpca_1000.txt twin_1000.txt [--copies 2] [--shift 2e-5]

Copy c is shifted by c * shift along x. The copies never interact (the default 20 um is far
beyond any reach and beyond what a grain travels in a bench run), so the scene does K times the
work of the original, grain for grain. Along x, the major axis of the collider's cell order,
each copy stays one stretch of the renumbered particles. Two experiments use it
(docs/performance.md):
- K = 2, "the grains at the cut": the twin's speed-up on two threads, against the original's,
  separates the cost of the grains near the cut between two threads' parts from all the rest
  (fourteenth pass);
- K = 1, 5, 25, 50, "is the cost linear in N?": the same physics per grain at 2 x 10^3 to
  10^5 grains, so a rise in the cost per particle-step comes from the memory, not the work
  (twentieth pass).
"""
import argparse
import os
import tempfile


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source")
    ap.add_argument("target")
    ap.add_argument("--copies", type=int, default=2, help="number of copies K (>= 1)")
    ap.add_argument("--shift", type=float, default=2e-5, help="x offset between copies (m)")
    args = ap.parse_args()
    if args.copies < 1:
        ap.error("--copies must be at least 1 (got %d)" % args.copies)
    try:
        with open(args.source) as f:
            lines = f.read().splitlines()
    except OSError as e:
        ap.error("cannot read %s: %s" % (args.source, e.strerror))
    header = [l for l in lines if l.startswith("#")]
    rows = [l for l in lines if l.strip() and not l.startswith("#")]
    out = ["# particles %d" % (args.copies * len(rows)) if h.startswith("# particles") else h
           for h in header]
    out += rows
    for c in range(1, args.copies):
        for row in rows:
            x, rest = row.split(None, 1)
            out.append("%r %s" % (float(x) + c * args.shift, rest))
    # Written beside the target and renamed: a half-written file never takes its name.
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.target)))
    with os.fdopen(fd, "w") as f:
        f.write("\n".join(out) + "\n")
    os.replace(tmp, args.target)
    print("wrote %s: %d copies of %d grains" % (args.target, args.copies, len(rows)))


if __name__ == "__main__":
    main()

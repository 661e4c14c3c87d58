#!/usr/bin/env python3
"""The rotating drum of bench/run_flow.sh as an ASCII STL, shared by demcal and LIGGGHTS so that
both codes see the same triangles: a closed cylinder about the y axis (radius R, from y = -L/2 to
+L/2) with flat end caps, every facet's normal pointing into the drum (a container: demcal's
"side": "inside").

    make_drum_stl.py OUT.stl [R_m] [L_m] [segments] [layers] [rings]
"""
import math
import sys


def main():
    out = sys.argv[1]
    radius = float(sys.argv[2]) if len(sys.argv) > 2 else 0.06
    length = float(sys.argv[3]) if len(sys.argv) > 3 else 0.08
    segments = int(sys.argv[4]) if len(sys.argv) > 4 else 96
    layers = int(sys.argv[5]) if len(sys.argv) > 5 else 8
    rings = int(sys.argv[6]) if len(sys.argv) > 6 else 4
    half = 0.5 * length
    facets = []

    def point(r, k, y):
        a = 2.0 * math.pi * (k % segments) / segments
        return (r * math.cos(a), y, r * math.sin(a))

    def add(a, b, c, inward):
        # Wind the facet so that its normal points along `inward` (into the drum).
        u = [b[i] - a[i] for i in range(3)]
        v = [c[i] - a[i] for i in range(3)]
        n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
        if sum(n[i] * inward[i] for i in range(3)) < 0.0:
            b, c = c, b
            n = [-x for x in n]
        s = math.sqrt(sum(x * x for x in n))
        facets.append(([x / s for x in n], a, b, c))

    for k in range(segments):
        mid = 2.0 * math.pi * (k + 0.5) / segments
        inward = (-math.cos(mid), 0.0, -math.sin(mid))
        for m in range(layers):
            y0 = -half + length * m / layers
            y1 = -half + length * (m + 1) / layers
            a, b = point(radius, k, y0), point(radius, k + 1, y0)
            c, d = point(radius, k + 1, y1), point(radius, k, y1)
            add(a, b, c, inward)
            add(a, c, d, inward)
        for y, inward_cap in ((half, (0.0, -1.0, 0.0)), (-half, (0.0, 1.0, 0.0))):
            add((0.0, y, 0.0), point(radius / rings, k, y), point(radius / rings, k + 1, y),
                inward_cap)
            for q in range(1, rings):
                r0, r1 = radius * q / rings, radius * (q + 1) / rings
                a, b = point(r0, k, y), point(r0, k + 1, y)
                c, d = point(r1, k + 1, y), point(r1, k, y)
                add(a, b, c, inward_cap)
                add(a, c, d, inward_cap)

    with open(out, "w") as f:
        f.write("solid drum\n")
        for n, a, b, c in facets:
            f.write("  facet normal %.9e %.9e %.9e\n    outer loop\n" % tuple(n))
            for p in (a, b, c):
                f.write("      vertex %.9e %.9e %.9e\n" % p)
            f.write("    endloop\n  endfacet\n")
        f.write("endsolid drum\n")


if __name__ == "__main__":
    main()

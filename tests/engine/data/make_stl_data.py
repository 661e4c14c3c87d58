#!/usr/bin/env python3
"""Writes the small STL files used by tests/engine/test_mesh.cpp (run from anywhere; the files go
next to this script). Deterministic: running it again gives the same bytes.

  cube_ascii.stl               unit cube [0,1]^3, 12 facets, outward winding and normals (ASCII)
  cube_binary_solid_header.stl the same cube, binary, whose 80-byte header begins with "solid"
  cube_inverted.stl            the cube with every facet reversed (winding and normals inward)
  cube_bad_normals.stl         outward winding but every stored normal pointing inward
  cube_truncated.stl           the binary cube cut in the middle of its 6th record
  garbage.stl                  200 pseudo-random bytes, not an STL
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def cube_facets():
    """12 triangles of the unit cube, counter-clockwise seen from outside (right-hand normal out)."""
    v = [(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)]  # index = x + 2y + 4z
    quads = [
        (0, 2, 3, 1),  # z = 0, normal -z
        (4, 5, 7, 6),  # z = 1, normal +z
        (0, 1, 5, 4),  # y = 0, normal -y
        (2, 6, 7, 3),  # y = 1, normal +y
        (0, 4, 6, 2),  # x = 0, normal -x
        (1, 3, 7, 5),  # x = 1, normal +x
    ]
    tris = []
    for a, b, c, d in quads:
        tris.append((v[a], v[b], v[c]))
        tris.append((v[a], v[c], v[d]))
    return tris


def normal(t):
    a, b, c = t
    u = [b[i] - a[i] for i in range(3)]
    w = [c[i] - a[i] for i in range(3)]
    n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
    length = sum(x * x for x in n) ** 0.5
    return [x / length for x in n]


def ascii_stl(name, tris, flip_normals=False):
    lines = ["solid " + name]
    for t in tris:
        n = normal(t)
        if flip_normals:
            n = [-x for x in n]
        lines.append("  facet normal %r %r %r" % tuple(float(x) for x in n))
        lines.append("    outer loop")
        for p in t:
            lines.append("      vertex %r %r %r" % tuple(float(x) for x in p))
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append("endsolid " + name)
    return ("\n".join(lines) + "\n").encode()


def binary_stl(header, tris):
    out = header.encode().ljust(80, b"\0")[:80]
    out += struct.pack("<I", len(tris))
    for t in tris:
        out += struct.pack("<3f", *normal(t))
        for p in t:
            out += struct.pack("<3f", *p)
        out += struct.pack("<H", 0)
    return out


def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data)


def main():
    tris = cube_facets()
    write("cube_ascii.stl", ascii_stl("cube", tris))
    write("cube_binary_solid_header.stl",
          binary_stl("solid cube: a binary STL whose header begins with solid", tris))
    write("cube_inverted.stl", ascii_stl("inverted", [(a, c, b) for a, b, c in tris]))
    write("cube_bad_normals.stl", ascii_stl("bad_normals", tris, flip_normals=True))
    write("cube_truncated.stl", binary_stl("demcal test: truncated", tris)[: 84 + 50 * 5 + 17])
    state = 12345
    junk = bytearray()
    for _ in range(200):  # 32-bit LCG (Numerical Recipes), first byte forced away from 's'
        state = (1664525 * state + 1013904223) % 2**32
        junk.append(state >> 24)
    junk[0] = 0x7F
    write("garbage.stl", bytes(junk))


if __name__ == "__main__":
    main()

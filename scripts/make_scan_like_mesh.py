#!/usr/bin/env python3
"""Writes a binary STL like a scanner's output, for timing how graspbed loads such meshes:
an open pot (no top), every triangle with its own three vertices, noise on the wall, and 500
degenerate triangles; 186,200 triangles. Standard library only.

    python3 scripts/make_scan_like_mesh.py pot.stl
"""
import math
import random
import struct
import sys

random.seed(1)
R, H, NU, NV, RINGS = 0.04, 0.08, 300, 160, 150


def wall(u, v):
    a = 2 * math.pi * u / NU
    r = R * (1 + 0.01 * math.sin(7 * a))
    return (r * math.cos(a) + random.gauss(0, 2e-4), r * math.sin(a) + random.gauss(0, 2e-4), H * v / NV)


grid = [[wall(u, v) for u in range(NU)] for v in range(NV + 1)]
tris = []
for v in range(NV):
    for u in range(NU):
        a, b = grid[v][u], grid[v][(u + 1) % NU]
        c, d = grid[v + 1][(u + 1) % NU], grid[v + 1][u]
        tris += [(a, b, c), (a, c, d)]
for ring in range(RINGS):
    r0, r1 = R * ring / RINGS, R * (ring + 1) / RINGS
    for u in range(NU):
        a0, a1 = 2 * math.pi * u / NU, 2 * math.pi * (u + 1) / NU
        q = lambda r, a: (r * math.cos(a), r * math.sin(a), 0.0)
        tris.append((q(r0, a0), q(r1, a1), q(r1, a0)))
        if ring > 0:
            tris.append((q(r0, a0), q(r0, a1), q(r1, a1)))
for i in range(500):
    tris.append((tris[i][0], tris[i][0], tris[i][1]))
with open(sys.argv[1], "wb") as f:
    f.write(b"\0" * 80 + struct.pack("<I", len(tris)))
    for t in tris:
        f.write(struct.pack("<3f", 0, 0, 0))
        for p in t:
            f.write(struct.pack("<3f", *p))
        f.write(b"\0\0")
print(f"{len(tris)} triangles -> {sys.argv[1]}")

#!/usr/bin/env python3
"""Generate every mesh file shipped in robots/ and tests/fixtures/.

Run from anywhere:  python3 robots/tools/make_meshes.py
Stdlib only; the output is byte-for-byte deterministic (fixed float formatting,
fixed binary STL headers, no timestamps), so rerunning it leaves `git diff` clean.

All shapes are convex polytopes (or a convex polytope with one face removed, for
the deliberately open fixture), built from a polygon extruded along one axis or
from a box, so each collision element is a single convex piece. Faces are wound
counter-clockwise seen from outside (outward normals), which the generator checks.

Units are metres unless a file says otherwise (box_mm.stl is in millimetres, the
mesh_formats fixtures are in cm/mm/unit sizes and get their size from the URDF
`scale`).
"""

import math
import os
import struct

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))


# --------------------------------------------------------------------------- geometry

def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def normalize(a):
    n = math.sqrt(dot(a, a))
    return (a[0] / n, a[1] / n, a[2] / n)


class Mesh:
    """Vertices plus polygon faces (index lists, CCW seen from outside)."""

    def __init__(self, vertices, faces):
        self.vertices = [tuple(float(c) for c in v) for v in vertices]
        self.faces = [list(f) for f in faces]

    def centroid(self):
        n = len(self.vertices)
        return tuple(sum(v[k] for v in self.vertices) / n for k in range(3))

    def orient_outward(self):
        """Flip faces whose normal points towards the vertex centroid (valid for convex shapes)."""
        c = self.centroid()
        for f in self.faces:
            n = self.face_normal(f)
            fc = tuple(sum(self.vertices[i][k] for i in f) / len(f) for k in range(3))
            if dot(n, sub(fc, c)) < 0:
                f.reverse()
        return self

    def face_normal(self, f):
        # Newell's method: robust for planar polygons.
        nx = ny = nz = 0.0
        for i in range(len(f)):
            a = self.vertices[f[i]]
            b = self.vertices[f[(i + 1) % len(f)]]
            nx += (a[1] - b[1]) * (a[2] + b[2])
            ny += (a[2] - b[2]) * (a[0] + b[0])
            nz += (a[0] - b[0]) * (a[1] + b[1])
        return normalize((nx, ny, nz))

    def triangles(self):
        """Fan triangulation (faces are convex polygons)."""
        tris = []
        for f in self.faces:
            for i in range(1, len(f) - 1):
                tris.append((f[0], f[i], f[i + 1]))
        return tris

    def signed_volume(self):
        vol = 0.0
        for a, b, c in self.triangles():
            vol += dot(self.vertices[a], cross(self.vertices[b], self.vertices[c])) / 6.0
        return vol


def box(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
         (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    f = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    return Mesh(v, f).orient_outward()


def centred_box(size):
    hx, hy, hz = (s / 2.0 for s in size)
    return box((-hx, -hy, -hz), (hx, hy, hz))


def extrude_x(polygon_yz, x0, x1):
    """Prism: a convex polygon in the (y, z) plane extruded from x0 to x1."""
    n = len(polygon_yz)
    v = [(x0, y, z) for (y, z) in polygon_yz] + [(x1, y, z) for (y, z) in polygon_yz]
    f = [list(range(n)), list(range(2 * n - 1, n - 1, -1))]
    for i in range(n):
        j = (i + 1) % n
        f.append([i, j, n + j, n + i])
    return Mesh(v, f).orient_outward()


def cylinder_z(radius, height, segments):
    """Closed cylinder, axis z, centred at the origin, triangle fans on the caps."""
    h = height / 2.0
    v = []
    for z in (-h, h):
        for i in range(segments):
            a = 2.0 * math.pi * i / segments
            v.append((radius * math.cos(a), radius * math.sin(a), z))
    bottom_c = len(v)
    v.append((0.0, 0.0, -h))
    top_c = len(v)
    v.append((0.0, 0.0, h))
    f = []
    for i in range(segments):
        j = (i + 1) % segments
        f.append([i, j, segments + j])
        f.append([i, segments + j, segments + i])
        f.append([bottom_c, j, i])
        f.append([top_c, segments + i, segments + j])
    return Mesh(v, f).orient_outward()


# --------------------------------------------------------------------------- writers

def fmt(x):
    """Shortest stable decimal for a float (no '-0')."""
    s = "%.9g" % x
    return "0" if s in ("-0", "0") else s


def write(path, data):
    path = os.path.join(ROOT, path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(path, mode, **({} if mode == "wb" else {"newline": "\n", "encoding": "ascii"})) as fh:
        fh.write(data)
    print("wrote", os.path.relpath(path, ROOT))


def obj_text(mesh, comment, triangulate=True):
    lines = ["# " + line for line in comment.splitlines()]
    lines.append("o " + "shape")
    for v in mesh.vertices:
        lines.append("v %s %s %s" % tuple(fmt(c) for c in v))
    faces = mesh.triangles() if triangulate else mesh.faces
    for f in faces:
        lines.append("f " + " ".join(str(i + 1) for i in f))
    return "\n".join(lines) + "\n"


def stl_ascii_text(mesh, name):
    out = ["solid " + name]
    for a, b, c in mesh.triangles():
        va, vb, vc = (mesh.vertices[i] for i in (a, b, c))
        n = normalize(cross(sub(vb, va), sub(vc, va)))
        out.append("  facet normal %s %s %s" % tuple(fmt(x) for x in n))
        out.append("    outer loop")
        for v in (va, vb, vc):
            out.append("      vertex %s %s %s" % tuple(fmt(x) for x in v))
        out.append("    endloop")
        out.append("  endfacet")
    out.append("endsolid " + name)
    return "\n".join(out) + "\n"


def stl_binary_bytes(mesh, header):
    # The header deliberately does not start with "solid", so no reader mistakes it for ASCII.
    assert not header.lower().startswith("solid")
    hb = header.encode("ascii")[:80].ljust(80, b" ")
    tris = mesh.triangles()
    parts = [hb, struct.pack("<I", len(tris))]
    for a, b, c in tris:
        va, vb, vc = (mesh.vertices[i] for i in (a, b, c))
        n = normalize(cross(sub(vb, va), sub(vc, va)))
        parts.append(struct.pack("<12fH", *n, *va, *vb, *vc, 0))
    return b"".join(parts)


def ply_ascii_text(mesh, comment):
    tris = mesh.triangles()
    out = ["ply", "format ascii 1.0"]
    out += ["comment " + line for line in comment.splitlines()]
    out += ["element vertex %d" % len(mesh.vertices),
            "property float x", "property float y", "property float z",
            "element face %d" % len(tris),
            "property list uchar int vertex_indices",
            "end_header"]
    for v in mesh.vertices:
        out.append("%s %s %s" % tuple(fmt(c) for c in v))
    for t in tris:
        out.append("3 %d %d %d" % t)
    return "\n".join(out) + "\n"


def collada_text(mesh, name, primitive, comment, unit_meter=1.0):
    """COLLADA 1.4.1 with one geometry, instanced once in the visual scene.

    primitive = "triangles" (fan-triangulated) or "polylist" (the polygons as they are).
    up_axis is Z_UP so no reader needs to rotate anything.
    """
    positions = " ".join(fmt(c) for v in mesh.vertices for c in v)
    if primitive == "triangles":
        faces = mesh.triangles()
        prim = ('        <triangles count="%d">\n'
                '          <input semantic="VERTEX" source="#%s-vertices" offset="0"/>\n'
                '          <p>%s</p>\n'
                '        </triangles>\n') % (len(faces), name, " ".join(str(i) for f in faces for i in f))
    elif primitive == "polylist":
        faces = mesh.faces
        prim = ('        <polylist count="%d">\n'
                '          <input semantic="VERTEX" source="#%s-vertices" offset="0"/>\n'
                '          <vcount>%s</vcount>\n'
                '          <p>%s</p>\n'
                '        </polylist>\n') % (len(faces), name, " ".join(str(len(f)) for f in faces),
                                           " ".join(str(i) for f in faces for i in f))
    else:
        raise ValueError(primitive)
    return ('<?xml version="1.0" encoding="utf-8"?>\n'
            '<!-- %s -->\n'
            '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">\n'
            '  <asset>\n'
            '    <contributor><authoring_tool>graspbed robots/tools/make_meshes.py</authoring_tool></contributor>\n'
            '    <unit name="meter" meter="%s"/>\n'
            '    <up_axis>Z_UP</up_axis>\n'
            '  </asset>\n'
            '  <library_geometries>\n'
            '    <geometry id="%s-mesh" name="%s">\n'
            '      <mesh>\n'
            '        <source id="%s-positions">\n'
            '          <float_array id="%s-positions-array" count="%d">%s</float_array>\n'
            '          <technique_common>\n'
            '            <accessor source="#%s-positions-array" count="%d" stride="3">\n'
            '              <param name="X" type="float"/>\n'
            '              <param name="Y" type="float"/>\n'
            '              <param name="Z" type="float"/>\n'
            '            </accessor>\n'
            '          </technique_common>\n'
            '        </source>\n'
            '        <vertices id="%s-vertices">\n'
            '          <input semantic="POSITION" source="#%s-positions"/>\n'
            '        </vertices>\n'
            '%s'
            '      </mesh>\n'
            '    </geometry>\n'
            '  </library_geometries>\n'
            '  <library_visual_scenes>\n'
            '    <visual_scene id="Scene" name="Scene">\n'
            '      <node id="%s" name="%s" type="NODE">\n'
            '        <instance_geometry url="#%s-mesh" name="%s"/>\n'
            '      </node>\n'
            '    </visual_scene>\n'
            '  </library_visual_scenes>\n'
            '  <scene>\n'
            '    <instance_visual_scene url="#Scene"/>\n'
            '  </scene>\n'
            '</COLLADA>\n') % (comment, fmt(unit_meter), name, name, name, name, 3 * len(mesh.vertices),
                               positions, name, len(mesh.vertices), name, name, prim, name, name, name, name)


def check_closed(mesh, label):
    """Every directed edge must appear once and its reverse once (closed, consistently wound)."""
    edges = {}
    for f in mesh.faces:
        for i in range(len(f)):
            e = (f[i], f[(i + 1) % len(f)])
            edges[e] = edges.get(e, 0) + 1
    for (a, b), n in edges.items():
        assert n == 1 and edges.get((b, a)) == 1, "%s: edge %d-%d not manifold" % (label, a, b)
    assert mesh.signed_volume() > 0, label + ": inside out"


# --------------------------------------------------------------------------- robots

def franka_like():
    # Hand body: an octagon in the (y, z) plane, extruded along x. The hand origin is the
    # flange (z = 0); the fingers' joints sit at z = 0.0584 and the body ends at z = 0.0575.
    hand = extrude_x([(-0.090, 0.000), (0.090, 0.000), (0.100, 0.010), (0.100, 0.040),
                      (0.085, 0.0575), (-0.085, 0.0575), (-0.100, 0.040), (-0.100, 0.010)],
                     -0.030, 0.030)
    check_closed(hand, "franka hand")
    write("robots/franka_like/meshes/hand.dae",
          collada_text(hand, "hand", "polylist",
                       "franka_like hand body, metres, hand frame; written by robots/tools/make_meshes.py"))
    # Left finger in its own frame (origin on the joint, y = closing axis, inward = -y):
    # the pad (a URDF box) covers y in [0, 0.004]; this body is behind it and tapers to the tip.
    finger = extrude_x([(0.004, 0.000), (0.022, 0.000), (0.011, 0.057), (0.004, 0.057)],
                       -0.0105, 0.0105)
    check_closed(finger, "franka finger")
    write("robots/franka_like/meshes/finger.STL",
          stl_binary_bytes(finger, "graspbed franka_like finger body, metres, binary STL"))


def linkage_2f():
    # Base (palm) housing, base frame: z in [0, 0.056].
    base = extrude_x([(-0.045, 0.000), (0.045, 0.000), (0.055, 0.010), (0.055, 0.046),
                      (0.045, 0.056), (-0.045, 0.056), (-0.055, 0.046), (-0.055, 0.010)],
                     -0.030, 0.030)
    # Bars along their link's local z, chamfered ends, 8 mm thick (y), 16 mm wide (x).
    def bar(length):
        return extrude_x([(-0.003, 0.0), (0.003, 0.0), (0.004, 0.001), (0.004, length - 0.001),
                          (0.003, length), (-0.003, length), (-0.004, length - 0.001), (-0.004, 0.001)],
                         -0.008, 0.008)
    outer_knuckle = bar(0.022)   # pivot A to the outer finger (fixed joint at local z = 0.022)
    outer_finger = bar(0.033)    # to the inner-finger pivot C (A + 0.055 along the bar)
    inner_knuckle = bar(0.052)   # pivot B towards D, stopping 3 mm short of D (loop not modelled)
    # Inner finger in its frame (origin at C, axes parallel to the base, left side: inward = -y).
    # The pad box is at y in [-0.02058, -0.01658], z in [0.019, 0.041]; this block is behind it.
    inner_finger = extrude_x([(-0.01658, 0.014), (-0.00858, 0.014), (-0.00858, 0.038),
                              (-0.01158, 0.044), (-0.01658, 0.044)], -0.011, 0.011)
    for name, m in [("base", base), ("outer_knuckle", outer_knuckle), ("outer_finger", outer_finger),
                    ("inner_knuckle", inner_knuckle), ("inner_finger", inner_finger)]:
        check_closed(m, name)
        write("robots/linkage_2f/meshes/%s.obj" % name,
              obj_text(m, "linkage_2f %s, metres, in the link's own frame\n"
                          "written by robots/tools/make_meshes.py" % name))
        # The Robotiq description's conventions: the same bars in millimetres, scaled 0.001.
        mm = Mesh([tuple(1000.0 * c for c in v) for v in m.vertices], m.faces)
        write("tests/fixtures/urdf/linkage_mm/meshes/%s_mm.obj" % name,
              obj_text(mm, "linkage_2f %s in MILLIMETRES (the URDF scales it by 0.001)\n"
                           "written by robots/tools/make_meshes.py" % name))
    linkage_mm_urdf()


def linkage_mm_urdf():
    """tests/fixtures/urdf/linkage_mm/gripper.urdf: linkage_2f as Robotiq's description is
    written: millimetre meshes behind package://<package>/..., and a drake: tag whose prefix is
    never declared. Derived from robots/linkage_2f/gripper.urdf so the two never drift."""
    import re
    src = open(os.path.join(ROOT, "robots/linkage_2f/gripper.urdf")).read()
    body = src[src.index("<robot"):]
    body = body.replace('<robot name="linkage_2f">', '<robot name="linkage_mm">')
    body = re.sub(r'<mesh filename="meshes/(\w+)\.obj"/>',
                  r'<mesh filename="package://linkage_mm/meshes/\1_mm.obj" scale="0.001 0.001 0.001"/>',
                  body)
    body = body.replace("</robot>",
                        '  <drake:collision_filter_group name="fingers">\n'
                        '    <drake:member link="left_inner_finger"/>\n'
                        '    <drake:member link="left_inner_knuckle"/>\n'
                        '    <drake:ignored_collision_filter_group name="fingers"/>\n'
                        '  </drake:collision_filter_group>\n</robot>')
    head = ('<?xml version="1.0"?>\n'
            "<!-- linkage_mm: robots/linkage_2f (see its URDF for the geometry) written as the\n"
            "     Robotiq 2F-85 descriptions are: meshes in millimetres with scale 0.001, referenced as\n"
            "     package://linkage_mm/meshes/... (the package is this folder), and a drake: tag whose\n"
            "     prefix is never declared. The four-bar is one actuated revolute plus five mimics.\n"
            "     Written by robots/tools/make_meshes.py from robots/linkage_2f/gripper.urdf. -->\n")
    write("tests/fixtures/urdf/linkage_mm/gripper.urdf", head + body)


# --------------------------------------------------------------------------- test fixtures

def fixture_meshes():
    cube = centred_box((0.05, 0.05, 0.05))
    check_closed(cube, "cube")
    write("tests/fixtures/meshes/box_5cm.obj",
          obj_text(cube, "closed 5 cm cube centred at the origin, metres, 8 vertices, 12 triangles"))
    write("tests/fixtures/meshes/box_5cm_ascii.stl", stl_ascii_text(cube, "box_5cm"))
    write("tests/fixtures/meshes/box_5cm_binary.STL",
          stl_binary_bytes(cube, "graspbed fixture: closed 5 cm cube centred at origin, metres"))
    cyl = cylinder_z(0.025, 0.08, 64)
    check_closed(cyl, "cylinder")
    write("tests/fixtures/meshes/cylinder_r25_h80.ply",
          ply_ascii_text(cyl, "closed cylinder r = 0.025 m, h = 0.08 m, axis z, centred at the origin\n"
                              "64 segments, 130 vertices, 256 triangles, written by robots/tools/make_meshes.py"))
    # Open box: the cube without its two +z triangles (not watertight).
    open_box = Mesh(cube.vertices, [f for f in cube.faces
                                    if not all(cube.vertices[i][2] > 0 for i in f)])
    assert len(open_box.faces) == 5
    write("tests/fixtures/meshes/open_box.obj",
          obj_text(open_box, "5 cm cube centred at the origin WITHOUT its top (+z) face: not watertight\n"
                             "8 vertices, 10 triangles"))
    mm = box((0.0, 0.0, 0.0), (50.0, 50.0, 50.0))
    check_closed(mm, "mm box")
    write("tests/fixtures/meshes/box_mm.stl", stl_ascii_text(mm, "box_mm_millimetres"))
    write("tests/fixtures/meshes/empty.obj", b"")
    write("tests/fixtures/meshes/bad_index.obj",
          "# one triangle whose third corner is vertex 99; only 3 vertices exist\n"
          "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\nf 1 3 99\n")

    # mesh_formats: canonical shapes that get their real size from the URDF <mesh scale>.
    palm_cm = centred_box((8.0, 12.0, 3.0))          # centimetres; scale 0.01 -> 8 x 12 x 3 cm
    check_closed(palm_cm, "palm_cm")
    write("tests/fixtures/urdf/mesh_formats/meshes/palm_cm.dae",
          collada_text(palm_cm, "palm", "triangles",
                       "8 x 12 x 3 box in CENTIMETRES centred at the origin; the URDF scales it by 0.01"))
    mount_mm = centred_box((20.0, 20.0, 10.0))       # millimetres; scale 0.001 -> 2 x 2 x 1 cm
    write("tests/fixtures/urdf/mesh_formats/meshes/mount_mm.obj",
          obj_text(mount_mm, "20 x 20 x 10 box in MILLIMETRES centred at the origin; "
                             "the URDF scales it by 0.001"))
    unit = centred_box((1.0, 1.0, 1.0))              # unit cube; anisotropic scale sizes it
    write("tests/fixtures/urdf/mesh_formats/meshes/unit_cube_binary.Stl",
          stl_binary_bytes(unit, "graspbed fixture: unit cube centred at origin (binary)"))
    write("tests/fixtures/urdf/shared_meshes/unit_cube_ascii.stl", stl_ascii_text(unit, "unit_cube"))

    # bad/empty_mesh: a 0-byte STL and an OBJ with vertices but no faces.
    write("tests/fixtures/bad/empty_mesh/meshes/empty.stl", b"")
    write("tests/fixtures/bad/empty_mesh/meshes/no_faces.obj",
          "# vertices only, no 'f' lines: a mesh with no faces\n"
          "v -0.01 -0.01 0\nv 0.01 -0.01 0\nv 0.01 0.01 0\nv -0.01 0.01 0\n")


def main():
    franka_like()
    linkage_2f()
    fixture_meshes()


if __name__ == "__main__":
    main()

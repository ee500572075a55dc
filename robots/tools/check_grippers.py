#!/usr/bin/env python3
"""Independent stdlib-only checker for graspbed gripper assets (URDF + gripper.toml + meshes).

It re-implements, in one stdlib-only file, what the Rust loader is meant to do, so
that the shipped grippers and the test fixtures can be checked without building the crate:

* parses gripper.toml (tomllib) and the URDF (xml.etree), strictly: unknown toml keys,
  non-finite numbers, unknown links/joints, mimic leaders, xacro, missing meshes ... are errors;
* loads every collision mesh (OBJ, ASCII/binary STL with any extension case, COLLADA
  <triangles>/<polylist>/<polygons>, ASCII PLY), applies <mesh scale>, and checks that it is
  non-empty, closed (every edge shared by exactly two faces, consistently wound) and outward;
* checks masses and inertias of the bodies that will be dynamic (positive mass, positive
  principal moments, triangle inequality, plausible magnitude for the collision geometry);
* runs forward kinematics at `open`, `closed` and along the stroke (mimic joints follow
  multiplier * q_leader + offset) and reports, in the TCP frame, the pad-to-pad opening along
  y, the pad centres, the TCP-to-palm distance, fingertip overshoot and grasp clearances
  against the test objects (5 cm cube, r 2.5 cm x 8 cm cylinder, grasped at their centre).

Usage:
    python3 robots/tools/check_grippers.py                 # every robots/*/gripper.toml, design rules on
    python3 robots/tools/check_grippers.py robots/linkage_2f
    python3 robots/tools/check_grippers.py --fixtures      # every tests/fixtures case vs. its expected outcome
    python3 robots/tools/check_grippers.py --suggest-inertia robots/franka_like
Exit status 0 when everything checked is as expected.
"""

import math
import os
import re
import struct
import sys
import tomllib
import xml.etree.ElementTree as ET

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))

# Design rules for the shipped grippers (ARCHITECTURE.md conventions + the grasp targets in tests).
MIN_TCP_TO_PALM = 0.045
OPEN_RANGE = (0.07, 0.09)
MAX_TIP_BEYOND_TCP = 0.015
TIP_OVERSHOOT = (0.002, 0.005)
MIN_PAD_SIDE = 0.015
MOVING_MASS_RANGE = (0.02, 0.1)
CUBE_HALF = 0.025
CYL_R, CYL_HALF_H = 0.025, 0.04


class Problems:
    def __init__(self):
        self.items = []  # (severity, code, message)

    def error(self, code, msg):
        self.items.append(("error", code, msg))

    def warn(self, code, msg):
        self.items.append(("warning", code, msg))

    def codes(self, severity):
        return {c for s, c, _ in self.items if s == severity}


class Fatal(Exception):
    """Stops checking one asset (after the problem was recorded)."""


# --------------------------------------------------------------------------- small linear algebra

def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mat_vec(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def eye():
    return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def rpy_matrix(r, p, y):
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def axis_angle(axis, angle):
    x, y, z = axis
    c, s, t = math.cos(angle), math.sin(angle), 1.0 - math.cos(angle)
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]


class Tf:
    def __init__(self, rot=None, pos=None):
        self.rot = rot or eye()
        self.pos = list(pos or [0.0, 0.0, 0.0])

    def __mul__(self, other):
        return Tf(mat_mul(self.rot, other.rot), [a + b for a, b in zip(mat_vec(self.rot, other.pos), self.pos)])

    def apply(self, v):
        return [a + b for a, b in zip(mat_vec(self.rot, v), self.pos)]

    def inverse(self):
        rt = transpose(self.rot)
        return Tf(rt, [-c for c in mat_vec(rt, self.pos)])


def sym_eigenvalues(m):
    """Eigenvalues of a symmetric 3x3 matrix (cyclic Jacobi)."""
    a = [row[:] for row in m]
    for _ in range(50):
        off = a[0][1] ** 2 + a[0][2] ** 2 + a[1][2] ** 2
        if off < 1e-30 * max(1e-300, sum(a[i][i] ** 2 for i in range(3))):
            break
        for p, q in ((0, 1), (0, 2), (1, 2)):
            if abs(a[p][q]) < 1e-300:
                continue
            theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q])
            t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
            c = 1.0 / math.sqrt(t * t + 1.0)
            s = t * c
            j = eye()
            j[p][p] = j[q][q] = c
            j[p][q], j[q][p] = s, -s
            a = mat_mul(transpose(j), mat_mul(a, j))
    return sorted(a[i][i] for i in range(3))


# --------------------------------------------------------------------------- strict number parsing

def parse_floats(text, count, where, probs):
    parts = (text or "").split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        probs.error("number", "%s: %r is not %d numbers" % (where, text, count))
        raise Fatal()
    if len(vals) != count:
        probs.error("number", "%s: %r has %d values, expected %d" % (where, text, len(vals), count))
        raise Fatal()
    if not all(math.isfinite(v) for v in vals):
        probs.error("non-finite", "%s: %r contains NaN or infinity" % (where, text))
        raise Fatal()
    return vals


def parse_origin(elem, where, probs):
    if elem is None:
        return Tf()
    xyz = parse_floats(elem.get("xyz", "0 0 0"), 3, where + " <origin xyz>", probs)
    rpy = parse_floats(elem.get("rpy", "0 0 0"), 3, where + " <origin rpy>", probs)
    return Tf(rpy_matrix(*rpy), xyz)


# --------------------------------------------------------------------------- mesh readers

class MeshError(Exception):
    pass


def read_obj(path):
    verts, tris = [], []
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            parts = line.split("#", 1)[0].split()
            if not parts:
                continue
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                idx = []
                for tok in parts[1:]:
                    i = int(tok.split("/")[0])
                    i = i - 1 if i > 0 else len(verts) + i
                    if not 0 <= i < len(verts):
                        raise MeshError("line %d: face refers to vertex %s, only %d defined" % (lineno, tok, len(verts)))
                    idx.append(i)
                for k in range(1, len(idx) - 1):
                    tris.append((idx[0], idx[k], idx[k + 1]))
    return verts, tris


def read_stl(path):
    data = open(path, "rb").read()
    if len(data) == 0:
        raise MeshError("file is empty (0 bytes)")
    if data.lstrip()[:5].lower() == b"solid":
        try:
            text = data.decode("ascii")
            nums = re.findall(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", text)
            if nums or "facet" not in text:
                verts = [[float(a), float(b), float(c)] for a, b, c in nums]
                if len(verts) % 3:
                    raise MeshError("ASCII STL vertex count %d is not a multiple of 3" % len(verts))
                return verts, [(i, i + 1, i + 2) for i in range(0, len(verts), 3)]
        except UnicodeDecodeError:
            pass  # binary STL whose header happens to start with "solid"
    if len(data) < 84:
        raise MeshError("too small for a binary STL (%d bytes)" % len(data))
    n = struct.unpack_from("<I", data, 80)[0]
    if 84 + 50 * n > len(data):
        raise MeshError("binary STL says %d triangles but has %d bytes" % (n, len(data)))
    verts = []
    for t in range(n):
        vals = struct.unpack_from("<12f", data, 84 + 50 * t)
        verts += [list(vals[3:6]), list(vals[6:9]), list(vals[9:12])]
    return verts, [(i, i + 1, i + 2) for i in range(0, len(verts), 3)]


def read_dae(path):
    root = ET.parse(path).getroot()
    ns = root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    unit = root.find("%sasset/%sunit" % (ns, ns))
    meter = float(unit.get("meter", "1")) if unit is not None else 1.0
    arrays = {fa.get("id"): [float(x) for x in fa.text.split()] for fa in root.iter(ns + "float_array")}
    sources = {}
    for src in root.iter(ns + "source"):
        fa = src.find(ns + "float_array")
        if fa is not None:
            sources[src.get("id")] = arrays[fa.get("id")]
    vert_src = {}
    for v in root.iter(ns + "vertices"):
        for inp in v.findall(ns + "input"):
            if inp.get("semantic") == "POSITION":
                vert_src[v.get("id")] = inp.get("source").lstrip("#")
    if root.find(".//%snode/%smatrix" % (ns, ns)) is not None:
        raise MeshError("node <matrix> transforms are not handled by this checker")
    verts, tris = [], []
    for mesh in root.iter(ns + "mesh"):
        for prim in mesh:
            kind = prim.tag[len(ns):]
            if kind not in ("triangles", "polylist", "polygons"):
                continue
            inputs = prim.findall(ns + "input")
            stride = 1 + max(int(i.get("offset", "0")) for i in inputs)
            vin = [i for i in inputs if i.get("semantic") == "VERTEX"][0]
            off = int(vin.get("offset", "0"))
            pos = sources[vert_src[vin.get("source").lstrip("#")]]
            base = len(verts)
            verts += [[pos[3 * k] * meter, pos[3 * k + 1] * meter, pos[3 * k + 2] * meter] for k in range(len(pos) // 3)]
            if kind == "polygons":
                polys = [[int(x) for x in p.text.split()] for p in prim.findall(ns + "p")]
            else:
                flat = [int(x) for x in prim.find(ns + "p").text.split()]
                counts = ([3] * int(prim.get("count")) if kind == "triangles"
                          else [int(x) for x in prim.find(ns + "vcount").text.split()])
                polys, at = [], 0
                for c in counts:
                    polys.append(flat[at: at + c * stride])
                    at += c * stride
            for p in polys:
                idx = [p[k * stride + off] for k in range(len(p) // stride)]
                for i in idx:
                    if not 0 <= i < len(pos) // 3:
                        raise MeshError("index %d out of range" % i)
                for k in range(1, len(idx) - 1):
                    tris.append((base + idx[0], base + idx[k], base + idx[k + 1]))
    return verts, tris


def read_ply(path):
    with open(path, "rb") as fh:
        data = fh.read()
    head, _, body = data.partition(b"end_header\n")
    lines = head.decode("ascii").splitlines()
    if lines[:2] != ["ply", "format ascii 1.0"]:
        raise MeshError("only ASCII PLY is handled by this checker")
    nv = nf = 0
    for ln in lines:
        p = ln.split()
        if p[:2] == ["element", "vertex"]:
            nv = int(p[2])
        if p[:2] == ["element", "face"]:
            nf = int(p[2])
    rows = body.decode("ascii").splitlines()
    verts = [[float(x) for x in rows[i].split()[:3]] for i in range(nv)]
    tris = []
    for i in range(nv, nv + nf):
        p = [int(x) for x in rows[i].split()]
        idx = p[1: 1 + p[0]]
        if any(not 0 <= j < nv for j in idx):
            raise MeshError("face %d refers to a missing vertex" % (i - nv))
        for k in range(1, len(idx) - 1):
            tris.append((idx[0], idx[k], idx[k + 1]))
    return verts, tris


def load_mesh(path):
    ext = os.path.splitext(path)[1].lower()
    reader = {".obj": read_obj, ".stl": read_stl, ".dae": read_dae, ".ply": read_ply}.get(ext)
    if reader is None:
        raise MeshError("unsupported mesh extension %r" % ext)
    try:
        verts, tris = reader(path)
    except (ValueError, IndexError, ET.ParseError, struct.error) as e:
        raise MeshError("cannot parse: %s" % e)
    if not tris:
        raise MeshError("mesh has no triangles")
    return verts, tris


def weld(verts, tris, tol=1e-7):
    key_of, out_v, remap = {}, [], []
    for v in verts:
        k = tuple(round(c / tol) for c in v)
        if k not in key_of:
            key_of[k] = len(out_v)
            out_v.append(v)
        remap.append(key_of[k])
    return out_v, [(remap[a], remap[b], remap[c]) for a, b, c in tris]


def mesh_topology(verts, tris):
    """Returns (closed, consistently_oriented, signed_volume) after welding coincident vertices."""
    wv, wt = weld(verts, tris)
    directed = {}
    for a, b, c in wt:
        for e in ((a, b), (b, c), (c, a)):
            directed[e] = directed.get(e, 0) + 1
    undirected = {}
    for (a, b), n in directed.items():
        k = (min(a, b), max(a, b))
        undirected[k] = undirected.get(k, 0) + n
    closed = all(n == 2 for n in undirected.values())
    oriented = all(n == 1 and directed.get((b, a)) == 1 for (a, b), n in directed.items())
    vol = 0.0
    for a, b, c in wt:
        pa, pb, pc = wv[a], wv[b], wv[c]
        vol += (pa[0] * (pb[1] * pc[2] - pb[2] * pc[1]) - pa[1] * (pb[0] * pc[2] - pb[2] * pc[0])
                + pa[2] * (pb[0] * pc[1] - pb[1] * pc[0])) / 6.0
    return closed, oriented, vol


# --------------------------------------------------------------------------- mass properties

def mesh_mass_props(verts, tris):
    """Unit-density volume, centroid and second-moment matrix about the centroid (closed mesh)."""
    vol, first, second = 0.0, [0.0] * 3, [[0.0] * 3 for _ in range(3)]
    for a, b, c in tris:
        pa, pb, pc = verts[a], verts[b], verts[c]
        det = (pa[0] * (pb[1] * pc[2] - pb[2] * pc[1]) - pa[1] * (pb[0] * pc[2] - pb[2] * pc[0])
               + pa[2] * (pb[0] * pc[1] - pb[1] * pc[0]))
        vol += det / 6.0
        s = [pa[k] + pb[k] + pc[k] for k in range(3)]
        for k in range(3):
            first[k] += det / 24.0 * s[k]
        for i in range(3):
            for j in range(3):
                second[i][j] += det / 120.0 * (pa[i] * pa[j] + pb[i] * pb[j] + pc[i] * pc[j] + s[i] * s[j])
    com = [f / vol for f in first]
    cov = [[second[i][j] - vol * com[i] * com[j] for j in range(3)] for i in range(3)]
    return vol, com, cov


def primitive_mass_props(kind, dims):
    """(volume, covariance about the centre, unit density) in the element's own frame."""
    if kind == "box":
        a, b, c = dims
        v = a * b * c
        return v, [[v * a * a / 12, 0, 0], [0, v * b * b / 12, 0], [0, 0, v * c * c / 12]]
    if kind == "sphere":
        r = dims[0]
        v = 4.0 / 3.0 * math.pi * r ** 3
        return v, [[v * r * r / 5 if i == j else 0.0 for j in range(3)] for i in range(3)]
    if kind == "cylinder":
        r, h = dims
        v = math.pi * r * r * h
        return v, [[v * r * r / 4, 0, 0], [0, v * r * r / 4, 0], [0, 0, v * h * h / 12]]
    if kind == "capsule":
        r, h = dims
        vc = math.pi * r * r * h
        vh = 2.0 / 3.0 * math.pi * r ** 3  # one hemisphere
        cxx = vc * r * r / 4 + 2 * vh * r * r / 5
        czz = vc * h * h / 12 + 2 * (vh * r * r / 5 + vh * h * h / 4 + vh * h * 3 * r / 8)
        return vc + 2 * vh, [[cxx, 0, 0], [0, cxx, 0], [0, 0, czz]]
    raise ValueError(kind)


def inertia_from_cov(cov):
    tr = cov[0][0] + cov[1][1] + cov[2][2]
    return [[(tr if i == j else 0.0) - cov[i][j] for j in range(3)] for i in range(3)]


# --------------------------------------------------------------------------- URDF model

class Collision:
    def __init__(self, name, origin, kind, dims=None, path=None, scale=None, filename=None):
        self.name, self.origin, self.kind = name or "", origin, kind
        self.dims, self.path, self.scale, self.filename = dims, path, scale, filename
        self.verts = self.tris = None  # mesh data in the element frame, scaled

    def local_points(self, n=16):
        """Points of the element's surface (a superset of its convex hull's vertices) in the link frame."""
        if self.kind == "box":
            hx, hy, hz = (d / 2 for d in self.dims)
            pts = [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        elif self.kind in ("cylinder", "capsule"):
            r, h = self.dims
            ring = [[r * math.cos(2 * math.pi * k / n), r * math.sin(2 * math.pi * k / n)] for k in range(n)]
            pts = [[x, y, s * h / 2] for x, y in ring for s in (-1, 1)]
            if self.kind == "capsule":
                pts += [[0, 0, h / 2 + r], [0, 0, -h / 2 - r]]
        elif self.kind == "sphere":
            r = self.dims[0]
            pts = [[r * s if k == a else 0.0 for k in range(3)] for a in range(3) for s in (-1, 1)]
        else:
            pts = self.verts or []
        return [self.origin.apply(p) for p in pts]

    def mass_props(self):
        """(volume, centroid in link frame, covariance about centroid in link frame) at unit density."""
        if self.kind == "mesh":
            vol, com, cov = mesh_mass_props(self.verts, self.tris)
            if vol < 0:  # inside-out mesh: same solid, every moment flips sign
                vol, cov = -vol, [[-x for x in row] for row in cov]
        else:
            vol, cov = primitive_mass_props(self.kind, self.dims)
            com = [0.0, 0.0, 0.0]
        r = self.origin.rot
        return vol, self.origin.apply(com), mat_mul(r, mat_mul(cov, transpose(r)))


class Link:
    def __init__(self, name):
        self.name = name
        self.has_inertial = False
        self.mass = None
        self.com = Tf()
        self.inertia = None  # 3x3 in the inertial frame, or None when <inertia> is absent
        self.collisions = []


class Joint:
    def __init__(self, name, kind, parent, child, origin, axis, lower, upper, effort, mimic):
        self.name, self.kind, self.parent, self.child = name, kind, parent, child
        self.origin, self.axis = origin, axis
        self.lower, self.upper, self.effort = lower, upper, effort
        self.mimic = mimic  # (leader, multiplier, offset) or None

    def motion(self, q):
        if self.kind in ("revolute", "continuous"):
            return Tf(axis_angle(self.axis, q))
        if self.kind == "prismatic":
            return Tf(pos=[a * q for a in self.axis])
        return Tf()


def resolve_mesh_path(filename, urdf_dir, package_roots, probs, where):
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        pkg, _, sub = rest.partition("/")
        if pkg in package_roots:
            return os.path.normpath(os.path.join(package_roots[pkg], sub))
        # As PyBullet and ROS tools find packages: from the URDF's folder up to the root,
        # NAME/rest and then rest; the first that exists.
        tried, folder = [], os.path.abspath(urdf_dir)
        while True:
            for candidate in (os.path.join(folder, pkg, sub), os.path.join(folder, sub)):
                tried.append(os.path.normpath(candidate))
                if os.path.isfile(candidate):
                    return tried[-1]
            parent = os.path.dirname(folder)
            if parent == folder:
                return tried[0]  # reported missing by the mesh loader
            folder = parent
    if filename.startswith("file://"):
        return filename[len("file://"):]
    if "://" in filename:
        probs.error("mesh-uri", "%s: unsupported URI scheme in %r" % (where, filename))
        raise Fatal()
    return os.path.normpath(os.path.join(urdf_dir, filename))


def parse_urdf(path, package_roots, probs):
    if path.endswith(".xacro"):
        probs.error("xacro", "%s is a xacro file; expand it to plain URDF first (xacro in.xacro > out.urdf)" % path)
        raise Fatal()
    try:
        text = open(path, "rb").read()
    except OSError as e:
        probs.error("io", "cannot read %s: %s" % (path, e))
        raise Fatal()
    # Tool-specific elements with a prefix the file never declares (<drake:...>) make it
    # malformed XML; simulators ignore them, and so does graspbed (with a warning).
    declared = set(re.findall(rb"xmlns:([A-Za-z_][\w.-]*)\s*=", text))
    used = set(re.findall(rb"</?([A-Za-z_][\w.-]*):[A-Za-z_]", text)) - {b"xml", b"xmlns"}
    undeclared = sorted(used - declared)
    if undeclared:
        probs.warn("undeclared-prefix", "%s: ignored elements with undeclared namespace prefixes: %s"
                   % (path, ", ".join(p.decode() for p in undeclared)))
        bindings = b"".join(b' xmlns:%s="urn:undeclared:%s"' % (p, p) for p in undeclared)
        # Declared on the root element: the first <robot outside comments.
        comments = [m.span() for m in re.finditer(rb"<!--.*?-->", text, re.S)]
        at = next((m.end() for m in re.finditer(rb"<robot\b", text)
                   if not any(a <= m.start() < b for a, b in comments)), None)
        if at is not None:  # else the parser reports the missing root below
            text = text[:at] + bindings + text[at:]
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        probs.error("xml", "%s: malformed XML at line %d, column %d: %s" % (path, e.position[0], e.position[1], e))
        raise Fatal()
    if root.tag != "robot":
        probs.error("xml", "%s: root element is <%s>, expected <robot>" % (path, root.tag))
        raise Fatal()
    if any(el.tag.startswith("{http://www.ros.org/wiki/xacro}") for el in root.iter()):
        probs.error("xacro", "%s uses xacro elements; expand it to plain URDF first" % path)
        raise Fatal()
    urdf_dir = os.path.dirname(os.path.abspath(path))
    links, joints = {}, {}
    for le in root.findall("link"):
        name = le.get("name")
        if not name:
            probs.error("structure", "%s: <link> without a name" % path)
            raise Fatal()
        if name in links:
            probs.error("structure", "%s: duplicate link %r" % (path, name))
        link = Link(name)
        links[name] = link
        ie = le.find("inertial")
        if ie is not None:
            link.has_inertial = True
            link.com = parse_origin(ie.find("origin"), "link %r inertial" % name, probs)
            me = ie.find("mass")
            link.mass = parse_floats(me.get("value") if me is not None else None, 1,
                                     "link %r <mass value>" % name, probs)[0]
            ine = ie.find("inertia")
            if ine is not None:
                v = {k: parse_floats(ine.get(k), 1, "link %r <inertia %s>" % (name, k), probs)[0]
                     for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
                link.inertia = [[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                                [v["ixz"], v["iyz"], v["izz"]]]
        for k, ce in enumerate(le.findall("collision")):
            where = "link %r collision %d" % (name, k)
            origin = parse_origin(ce.find("origin"), where, probs)
            g = ce.find("geometry")
            shape = list(g) if g is not None else []
            if len(shape) != 1:
                probs.error("structure", "%s: <geometry> must hold exactly one shape" % where)
                raise Fatal()
            s = shape[0]
            cname = ce.get("name")
            if s.tag == "box":
                c = Collision(cname, origin, "box", parse_floats(s.get("size"), 3, where + " box size", probs))
            elif s.tag == "sphere":
                c = Collision(cname, origin, "sphere", parse_floats(s.get("radius"), 1, where + " radius", probs))
            elif s.tag in ("cylinder", "capsule"):
                c = Collision(cname, origin, s.tag, [parse_floats(s.get("radius"), 1, where + " radius", probs)[0],
                                                     parse_floats(s.get("length"), 1, where + " length", probs)[0]])
            elif s.tag == "mesh":
                fn = s.get("filename", "")
                scale = parse_floats(s.get("scale", "1 1 1"), 3, where + " mesh scale", probs)
                mpath = resolve_mesh_path(fn, urdf_dir, package_roots, probs, where)
                c = Collision(cname, origin, "mesh", path=mpath, scale=scale, filename=fn)
            else:
                probs.error("structure", "%s: unknown geometry <%s>" % (where, s.tag))
                raise Fatal()
            if c.dims is not None and not all(d > 0 for d in c.dims):
                probs.error("geometry", "%s: %s dimensions must be positive: %s" % (where, c.kind, c.dims))
            link.collisions.append(c)
        for k, ve in enumerate(le.findall("visual")):  # visuals only need to parse
            parse_origin(ve.find("origin"), "link %r visual %d" % (name, k), probs)
    for je in root.findall("joint"):
        name, kind = je.get("name"), je.get("type")
        if kind not in ("revolute", "continuous", "prismatic", "fixed", "floating", "planar"):
            probs.error("structure", "%s: joint %r has unknown type %r" % (path, name, kind))
            raise Fatal()
        pe, ce = je.find("parent"), je.find("child")
        parent = pe.get("link") if pe is not None else None
        child = ce.get("link") if ce is not None else None
        for role, ln in (("parent", parent), ("child", child)):
            if ln not in links:
                probs.error("unknown-link", "%s: joint %r %s link %r is not defined" % (path, name, role, ln))
                raise Fatal()
        origin = parse_origin(je.find("origin"), "joint %r" % name, probs)
        ae = je.find("axis")
        axis = parse_floats(ae.get("xyz"), 3, "joint %r <axis>" % name, probs) if ae is not None else [1.0, 0.0, 0.0]
        n = math.sqrt(sum(a * a for a in axis))
        if kind in ("revolute", "continuous", "prismatic") and n < 1e-9:
            probs.error("geometry", "joint %r has a zero axis" % name)
            raise Fatal()
        axis = [a / n for a in axis] if n > 0 else axis
        lim = je.find("limit")
        lower = upper = effort = None
        if lim is not None:
            get = lambda k: (parse_floats(lim.get(k), 1, "joint %r <limit %s>" % (name, k), probs)[0]
                             if lim.get(k) is not None else None)
            lower, upper, effort = get("lower"), get("upper"), get("effort")
        elif kind in ("revolute", "prismatic"):
            probs.error("structure", "joint %r (%s) has no <limit>" % (name, kind))
        me = je.find("mimic")
        mimic = None
        if me is not None:
            mult = parse_floats(me.get("multiplier", "1"), 1, "joint %r mimic multiplier" % name, probs)[0]
            off = parse_floats(me.get("offset", "0"), 1, "joint %r mimic offset" % name, probs)[0]
            mimic = (me.get("joint"), mult, off)
        if name in joints:
            probs.error("structure", "%s: duplicate joint %r" % (path, name))
        joints[name] = Joint(name, kind, parent, child, origin, axis, lower, upper, effort, mimic)
    for j in joints.values():
        if j.mimic and j.mimic[0] not in joints:
            probs.error("mimic-unknown", "joint %r mimics %r, which is not a joint of %s" % (j.name, j.mimic[0], path))
            raise Fatal()
    children = {}
    for j in joints.values():
        if any(o.child == j.child for o in joints.values() if o is not j):
            probs.error("structure", "link %r has two parent joints" % j.child)
            raise Fatal()
        children.setdefault(j.parent, []).append(j)
    return links, joints, children


def load_collision_meshes(links, names, probs):
    for ln in names:
        for k, c in enumerate(links[ln].collisions):
            if c.kind != "mesh":
                continue
            where = "link %r collision %d (%s)" % (ln, k, c.filename)
            if not os.path.isfile(c.path):
                probs.error("mesh-missing", "%s: mesh file not found: %s" % (where, c.path))
                continue
            try:
                verts, tris = load_mesh(c.path)
            except MeshError as e:
                code = "mesh-empty" if ("no triangles" in str(e) or "empty" in str(e)) else "mesh-parse"
                probs.error(code, "%s: %s" % (where, e))
                continue
            c.verts = [[v[0] * c.scale[0], v[1] * c.scale[1], v[2] * c.scale[2]] for v in verts]
            c.tris = tris
            if c.scale[0] * c.scale[1] * c.scale[2] < 0:
                c.tris = [(a, cc, b) for a, b, cc in tris]  # a mirroring scale flips the winding
            closed, oriented, vol = mesh_topology(c.verts, c.tris)
            c.topology = (len(c.tris), closed, oriented and vol > 0, vol)
            if not closed:
                probs.warn("mesh-open", "%s: mesh is not closed (some edge is not shared by exactly two faces)" % where)
            elif not oriented or vol <= 0:
                probs.warn("mesh-orientation", "%s: faces are not consistently wound outwards (volume %.3g)" % (where, vol))


# --------------------------------------------------------------------------- gripper.toml

TOML_KEYS = {"urdf", "base_link", "actuated", "open", "closed", "max_effort", "finger_links", "friction",
             "tcp", "package_roots", "solver_passes", "min_solver_mass", "infer_loops", "loop"}
TCP_KEYS = {"link", "xyz", "rpy"}


def load_toml(toml_path, probs):
    try:
        with open(toml_path, "rb") as fh:
            cfg = tomllib.load(fh)
    except FileNotFoundError:
        probs.error("no-toml", "%s not found: a gripper folder needs a gripper.toml next to its URDF" % toml_path)
        raise Fatal()
    except tomllib.TOMLDecodeError as e:
        probs.error("toml-syntax", "%s: %s" % (toml_path, e))
        raise Fatal()
    unknown = set(cfg) - TOML_KEYS
    for k in sorted(unknown):
        hint = [n for n in TOML_KEYS if _close(k, n)]
        probs.error("toml-unknown-field", "%s: unknown field %r%s" % (toml_path, k, " (did you mean %r?)" % hint[0] if hint else ""))
    for k in sorted(set(cfg.get("tcp", {})) - TCP_KEYS):
        probs.error("toml-unknown-field", "%s: unknown field tcp.%s" % (toml_path, k))
    for k in ("urdf", "base_link", "actuated", "open", "closed", "tcp"):
        if k not in cfg:
            probs.error("toml-missing-field", "%s: missing field %r" % (toml_path, k))
    for i, entry in enumerate(cfg.get("loop", [])):
        links = entry.get("links") if isinstance(entry, dict) else None
        if not (isinstance(links, list) and len(links) == 2 and all(isinstance(x, str) for x in links)) \
                or set(entry) != {"links"}:
            probs.error("toml-value", "%s: [[loop]] %d needs exactly `links = [A, B]`, two link names" % (toml_path, i + 1))
    if probs.codes("error"):
        raise Fatal()
    n = len(cfg["actuated"])
    for k in ("open", "closed", "max_effort"):
        if k in cfg and len(cfg[k]) != n:
            probs.error("toml-value", "%s: %s has %d values for %d actuated joints" % (toml_path, k, len(cfg[k]), n))
            raise Fatal()
    for k in ("open", "closed", "max_effort"):
        for v in cfg.get(k, []):
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                probs.error("toml-value", "%s: %s contains %r" % (toml_path, k, v))
                raise Fatal()
    return cfg


def _close(a, b):
    """Edit distance <= 2 (for 'did you mean')."""
    if abs(len(a) - len(b)) > 2:
        return False
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i]
        for j, cb in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca != cb)))
        prev = cur
    return prev[-1] <= 2


# --------------------------------------------------------------------------- the gripper

class Gripper:
    def __init__(self, toml_path, probs):
        self.toml_path = toml_path
        self.dir = os.path.dirname(os.path.abspath(toml_path))
        self.probs = probs
        cfg = self.cfg = load_toml(toml_path, probs)
        self.package_roots = {k: os.path.normpath(os.path.join(self.dir, v))
                              for k, v in cfg.get("package_roots", {}).items()}
        self.urdf_path = os.path.normpath(os.path.join(self.dir, cfg["urdf"]))
        if not os.path.isfile(self.urdf_path):
            probs.error("io", "%s: urdf %r not found" % (toml_path, cfg["urdf"]))
            raise Fatal()
        self.links, self.joints, self.children = parse_urdf(self.urdf_path, self.package_roots, probs)
        base = cfg["base_link"]
        if base not in self.links:
            probs.error("unknown-link", "%s: base_link %r is not a link of %s (links: %s)"
                        % (toml_path, base, cfg["urdf"], ", ".join(sorted(self.links))))
            raise Fatal()
        self.base = base
        # The sub-tree below the base link; everything else in the URDF is ignored.
        self.sub_links, self.sub_joints, stack = [base], [], [base]
        while stack:
            for j in self.children.get(stack.pop(), []):
                self.sub_joints.append(j)
                self.sub_links.append(j.child)
                stack.append(j.child)
        sub_joint_names = {j.name for j in self.sub_joints}
        self.actuated = cfg["actuated"]
        for jn in self.actuated:
            if jn not in self.joints:
                probs.error("unknown-joint", "%s: actuated joint %r is not in the URDF" % (toml_path, jn))
                raise Fatal()
            if jn not in sub_joint_names:
                probs.error("unknown-joint", "%s: actuated joint %r is not below base_link %r" % (toml_path, jn, base))
                raise Fatal()
            j = self.joints[jn]
            if j.kind not in ("revolute", "prismatic", "continuous"):
                probs.error("toml-value", "%s: actuated joint %r is %s" % (toml_path, jn, j.kind))
                raise Fatal()
            if j.mimic:
                probs.error("toml-value", "%s: actuated joint %r is itself a mimic joint" % (toml_path, jn))
        self.open, self.closed = cfg["open"], cfg["closed"]
        self.max_effort = cfg.get("max_effort") or [self.joints[j].effort for j in self.actuated]
        for jn, o, c, e in zip(self.actuated, self.open, self.closed, self.max_effort):
            j = self.joints[jn]
            if j.kind != "continuous" and j.lower is not None and j.upper is not None:
                for label, v in (("open", o), ("closed", c)):
                    if not j.lower - 1e-9 <= v <= j.upper + 1e-9:
                        probs.error("toml-value", "%s: %s target %g of %r is outside its limits [%g, %g]"
                                    % (toml_path, label, v, jn, j.lower, j.upper))
            if e is None or e <= 0:
                probs.error("toml-value", "%s: no positive max_effort for %r" % (toml_path, jn))
            elif j.effort is not None and e > j.effort + 1e-9:
                probs.warn("effort", "%s: max_effort %g of %r exceeds the URDF limit %g" % (toml_path, e, jn, j.effort))
        # Mimic joints inside the sub-tree must lead back to an actuated joint.
        for j in self.sub_joints:
            if j.mimic and j.kind != "fixed":
                self._leader_chain(j)
        moved = set()
        for j in self.sub_joints:
            if j.name in self.actuated or j.mimic:
                moved.add(j.child)
        self.finger_links = cfg.get("finger_links") or sorted(self._descendants(moved))
        for ln in self.finger_links:
            if ln not in self.sub_links:
                probs.error("unknown-link", "%s: finger link %r is not below base_link %r" % (toml_path, ln, base))
                raise Fatal()
        tcp = cfg["tcp"]
        if tcp.get("link") not in self.sub_links:
            probs.error("unknown-link", "%s: tcp.link %r is not below base_link %r" % (toml_path, tcp.get("link"), base))
            raise Fatal()
        self.tcp_link = tcp["link"]
        self.tcp = Tf(rpy_matrix(*tcp.get("rpy", [0, 0, 0])), tcp.get("xyz", [0, 0, 0]))
        load_collision_meshes(self.links, self.sub_links, probs)
        self._bodies()

    def _descendants(self, roots):
        out, stack = set(roots), list(roots)
        while stack:
            for j in self.children.get(stack.pop(), []):
                out.add(j.child)
                stack.append(j.child)
        return out

    def _leader_chain(self, j):
        seen = [j.name]
        while self.joints[seen[-1]].mimic:
            leader = self.joints[seen[-1]].mimic[0]
            if leader in seen:
                self.probs.error("mimic-cycle", "mimic cycle: %s" % " -> ".join(seen + [leader]))
                raise Fatal()
            seen.append(leader)
        if seen[-1] not in self.actuated:
            self.probs.warn("mimic-unactuated", "joint %r mimics %r, which is not actuated (held at 0)" % (j.name, seen[-1]))
        if len(seen) > 2:
            self.probs.warn("mimic-chain", "joint %r mimics a mimic joint (%s)" % (j.name, " -> ".join(seen)))

    def joint_values(self, s):
        """Joint positions at stroke s (0 = open, 1 = closed)."""
        q = {jn: o + s * (c - o) for jn, o, c in zip(self.actuated, self.open, self.closed)}

        def value(jn):
            if jn in q:
                return q[jn]
            j = self.joints[jn]
            if j.mimic:
                q[jn] = j.mimic[1] * value(j.mimic[0]) + j.mimic[2]
            else:
                q[jn] = 0.0
            return q[jn]

        for j in self.sub_joints:
            value(j.name)
        return q

    def fk(self, s):
        q = self.joint_values(s)
        poses, stack = {self.base: Tf()}, [self.base]
        while stack:
            ln = stack.pop()
            for j in self.children.get(ln, []):
                poses[j.child] = poses[ln] * j.origin * j.motion(q[j.name])
                stack.append(j.child)
        return poses

    def _bodies(self):
        """Group links into rigid bodies: fixed joints merge a child into its parent's body."""
        self.body_of = {self.base: self.base}
        self.moving = []
        for j in self._topo_joints():
            if j.kind == "fixed":
                self.body_of[j.child] = self.body_of[j.parent]
            else:
                self.body_of[j.child] = j.child
                self.moving.append(j.child)

    def _topo_joints(self):
        out, stack = [], [self.base]
        while stack:
            for j in self.children.get(stack.pop(), []):
                out.append(j)
                stack.append(j.child)
        return out

    def geometry_mass_props(self, links, frame_link):
        """Unit-density (volume, com, cov) of the collision geometry of `links`, in frame_link's frame."""
        poses = self.fk(0.0)
        to_frame = poses[frame_link].inverse()
        items = []
        for ln in links:
            t = to_frame * poses[ln]
            for c in self.links[ln].collisions:
                if c.kind == "mesh" and not c.verts:
                    continue
                vol, com, cov = c.mass_props()
                items.append((vol, t.apply(com), mat_mul(t.rot, mat_mul(cov, transpose(t.rot)))))
        vol = sum(i[0] for i in items)
        if vol <= 0:
            return 0.0, [0.0] * 3, [[0.0] * 3 for _ in range(3)]
        com = [sum(i[0] * i[1][k] for i in items) / vol for k in range(3)]
        cov = [[sum(i[2][a][b] + i[0] * (i[1][a] - com[a]) * (i[1][b] - com[b]) for i in items)
                for b in range(3)] for a in range(3)]
        return vol, com, cov


# --------------------------------------------------------------------------- checks

def check_inertials(g, probs):
    for body in g.moving:
        members = [ln for ln in g.sub_links if g.body_of[ln] == body]
        total = 0.0
        for ln in members:
            link = g.links[ln]
            if not link.has_inertial:
                probs.warn("no-inertial", "link %r has no <inertial>: its mass must come from its geometry" % ln)
                continue
            if link.mass is None or link.mass <= 0:
                code = "zero-mass" if ln == body else "zero-mass-merged"
                (probs.error if ln == body else probs.warn)(
                    code, "link %r (moved by a joint) has mass %s; a dynamic body needs a positive mass" % (ln, link.mass))
                continue
            total += link.mass
            if link.inertia is None:
                probs.warn("no-inertia", "link %r has <inertial> but no <inertia> (urdf-rs 0.10 and urdfdom reject this)" % ln)
                continue
            ev = sym_eigenvalues(link.inertia)
            if ev[0] <= 0:
                probs.error("inertia", "link %r: inertia is not positive definite (principal moments %s)" % (ln, ev))
                continue
            if ev[2] > ev[0] + ev[1] + 1e-12 * ev[2]:
                probs.warn("inertia-triangle", "link %r: principal moments %s violate the triangle inequality" % (ln, fmt_list(ev)))
            vol, _, cov = g.geometry_mass_props([ln], ln)
            if vol > 0:
                geo = sym_eigenvalues(inertia_from_cov([[x * link.mass / vol for x in row] for row in cov]))
                ratio = sum(ev) / sum(geo)
                if not 0.2 <= ratio <= 5.0:
                    probs.warn("inertia-magnitude", "link %r: inertia trace is %.3g x that of its collision geometry at %g kg"
                               % (ln, ratio, link.mass))
        if total <= 0 and all(g.links[ln].has_inertial for ln in members):
            probs.error("zero-mass", "body %r has no mass" % body)


def fmt_list(v, f="%.4g"):
    return "[" + ", ".join(f % x for x in v) + "]"


def find_pads(g, poses, to_tcp):
    """Box collisions named *pad* on finger links: [(link, collision, face_centre, face_normal, face_dims, centre)]."""
    pads = []
    for ln in g.finger_links:
        t = to_tcp * poses[ln]
        for c in g.links[ln].collisions:
            if c.kind != "box" or "pad" not in c.name.lower():
                continue
            full = t * c.origin
            centre = full.pos
            best = None
            for axis in range(3):
                for sgn in (-1, 1):
                    n = [full.rot[k][axis] * sgn for k in range(3)]
                    score = -n[1] * math.copysign(1.0, centre[1])  # pointing towards y = 0
                    if best is None or score > best[0]:
                        fc = [centre[k] + n[k] * c.dims[axis] / 2 for k in range(3)]
                        dims = [c.dims[a] for a in range(3) if a != axis]
                        best = (score, fc, n, dims)
            pads.append((ln, c, best[1], best[2], best[3], centre))
    return pads


def convex_features(c, t):
    """Points, face normals and edge directions of a convex collision element, transformed by t."""
    full = t * c.origin
    rot = full.rot
    pts = [t.apply(p) for p in c.local_points()]
    if c.kind == "mesh" and c.tris:
        normals, edges = [], []
        for a, b, cc in c.tris:
            pa, pb, pc = (mat_vec(rot, c.verts[i]) for i in (a, b, cc))
            e1 = [pb[k] - pa[k] for k in range(3)]
            e2 = [pc[k] - pa[k] for k in range(3)]
            n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
            normals.append(n)
            edges += [e1, e2, [pc[k] - pb[k] for k in range(3)]]
    else:
        normals = edges = [[rot[k][a] for k in range(3)] for a in range(3)]
    return pts, _unique_dirs(normals), _unique_dirs(edges)


def _unique_dirs(vs):
    out = []
    for v in vs:
        n = math.sqrt(sum(x * x for x in v))
        if n < 1e-12:
            continue
        u = [x / n for x in v]
        if all(abs(sum(a * b for a, b in zip(u, w))) < 1 - 1e-9 for w in out):
            out.append(u)
    return out


def penetration(fa, fb):
    """Separating-axis test of two convex point sets: penetration depth (<= 0 when separated)."""
    pa, na, ea = fa
    pb, nb, eb = fb
    axes = na + nb
    for u in ea:
        for v in eb:
            axes.append([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])
    depth = float("inf")
    for ax in _unique_dirs(axes):
        a = [sum(p[k] * ax[k] for k in range(3)) for p in pa]
        b = [sum(p[k] * ax[k] for k in range(3)) for p in pb]
        d = min(max(a) - min(b), max(b) - min(a))
        depth = min(depth, d)
        if depth <= 0:
            return depth
    return depth


def self_collisions(g, s):
    """Overlapping collision elements of bodies not joined to each other by a joint, at stroke s."""
    poses = g.fk(s)
    jointed = set()
    for j in g.sub_joints:
        a, b = g.body_of[j.parent], g.body_of[j.child]
        jointed.add((a, b))
        jointed.add((b, a))
    feats = []
    for ln in g.sub_links:
        for c in g.links[ln].collisions:
            if c.kind != "mesh" or c.tris:
                feats.append((g.body_of[ln], ln, c, convex_features(c, poses[ln])))
    hits = []
    for i in range(len(feats)):
        for k in range(i + 1, len(feats)):
            ba, la, ca, fa = feats[i]
            bb, lb, cb, fb = feats[k]
            if ba == bb or (ba, bb) in jointed:
                continue
            d = penetration(fa, fb)
            if d > 1e-4:
                hits.append((d, "%s/%s" % (la, ca.name or ca.kind), "%s/%s" % (lb, cb.name or cb.kind)))
    return hits


def world_points(g, poses, to_tcp, links, skip_pads=False):
    pts = []
    for ln in links:
        t = to_tcp * poses[ln]
        for c in g.links[ln].collisions:
            if skip_pads and c.kind == "box" and "pad" in c.name.lower():
                continue
            pts.append((ln, c, [t.apply(p) for p in c.local_points()]))
    return pts


def opening_at(g, s):
    poses = g.fk(s)
    to_tcp = (poses[g.tcp_link] * g.tcp).inverse()
    pads = find_pads(g, poses, to_tcp)
    pos = [p for p in pads if p[5][1] > 0]
    neg = [p for p in pads if p[5][1] <= 0]
    if len(pos) != 1 or len(neg) != 1:
        return None, pads, poses, to_tcp
    return pos[0][2][1] - neg[0][2][1], pads, poses, to_tcp


def check_design(g, probs):
    out = []
    say = out.append
    say("gripper %s  (urdf %s, base_link %r)" % (os.path.relpath(g.toml_path, ROOT), g.cfg["urdf"], g.base))
    # Masses.
    for body in g.moving:
        members = [ln for ln in g.sub_links if g.body_of[ln] == body]
        m = sum(g.links[ln].mass or 0.0 for ln in members)
        say("  body %-22s mass %.3f kg  (links: %s)" % (body, m, ", ".join(members)))
        if not MOVING_MASS_RANGE[0] <= m <= MOVING_MASS_RANGE[1]:
            probs.warn("mass-range", "moving body %r weighs %.3f kg (expected %g-%g)" % ((body, m) + MOVING_MASS_RANGE))
    base_mass = sum(g.links[ln].mass or 0.0 for ln in g.sub_links if g.body_of[ln] == g.base)
    say("  base body %-17s mass %.3f kg (kinematic)" % (g.base, base_mass))
    for ln in g.sub_links:
        link = g.links[ln]
        if link.inertia is None:
            continue
        ev = sym_eigenvalues(link.inertia)
        vol, _, cov = g.geometry_mass_props([ln], ln)
        ratio = (sum(ev) / sum(sym_eigenvalues(inertia_from_cov([[x * link.mass / vol for x in row] for row in cov])))
                 if vol > 0 and link.mass else float("nan"))
        say("  inertia %-22s principal %s kg m^2, triangle inequality %s, trace / geometry's %.3f" % (
            ln, fmt_list(ev, "%.3e"), "ok" if ev[0] > 0 and ev[2] <= ev[0] + ev[1] else "VIOLATED", ratio))
    seen = set()
    for ln in g.sub_links:
        for c in g.links[ln].collisions:
            if c.kind == "mesh" and getattr(c, "topology", None) and (c.path, tuple(c.scale)) not in seen:
                seen.add((c.path, tuple(c.scale)))
                n, closed, outward, vol = c.topology
                say("  mesh %-40s %3d triangles, closed %s, outward %s, volume %.4g m^3" % (
                    os.path.relpath(c.path, ROOT), n, closed, outward, vol))
    samples = [i / 20 for i in range(21)]
    openings = []
    for s in samples:
        o, pads, poses, to_tcp = opening_at(g, s)
        if o is None:
            probs.error("pads", "expected one pad on each side of the TCP (box collisions named '*pad*' on finger links), found %d"
                        % len(pads))
            say("\n".join(out))
            return out
        openings.append(o)
        for ln, c, fc, n, dims, centre in pads:
            if abs(abs(n[1]) - 1.0) > 1e-3:
                probs.error("pads", "stroke %.2f: pad %r on %r does not face along y (normal %s)" % (s, c.name, ln, fmt_list(n)))
        tips = world_points(g, poses, to_tcp, g.finger_links)
        tip = max(p[2] for _, _, pts in tips for p in pts)
        if tip > MAX_TIP_BEYOND_TCP + 1e-9:
            probs.error("fingertip", "stroke %.2f: fingertip %.4f m beyond the TCP (max %.3f)" % (s, tip, MAX_TIP_BEYOND_TCP))
        palm = [p[2] for ln, c, pts in world_points(g, poses, to_tcp, [l for l in g.sub_links if g.body_of[l] == g.base])
                for p in pts]
        if palm and -max(palm) < MIN_TCP_TO_PALM:
            probs.error("palm", "TCP to palm %.4f m < %.3f" % (-max(palm), MIN_TCP_TO_PALM))
    for label, s in (("open", 0.0), ("closed", 1.0)):
        o, pads, poses, to_tcp = opening_at(g, s)
        q = g.joint_values(s)
        say("  at %-6s q[%s] = %s  opening (pad to pad along y) = %.4f m" % (
            label, ",".join(g.actuated), fmt_list([q[j] for j in g.actuated]), o))
        for ln, c, fc, n, dims, centre in sorted(pads, key=lambda p: -p[5][1]):
            say("      pad %-12s on %-18s centre %s  face centre %s  face %s m" % (
                c.name, ln, fmt_list(centre, "%+.4f"), fmt_list(fc, "%+.4f"), fmt_list(dims, "%.3f")))
    mono = all(b <= a + 1e-9 for a, b in zip(openings, openings[1:]))
    if not mono:
        probs.warn("stroke", "opening is not monotonic along the stroke")
    o_open, o_closed = openings[0], openings[-1]
    if not OPEN_RANGE[0] <= o_open <= OPEN_RANGE[1]:
        probs.error("opening", "opening at open is %.4f m, expected %g-%g" % ((o_open,) + OPEN_RANGE))
    if o_closed > 0.005 or o_closed < -1e-6:
        probs.warn("opening", "opening at closed is %.4f m (expected ~0)" % o_closed)
    # Pad geometry, z travel along the stroke.
    zs = []
    for s in samples:
        _, pads, _, _ = opening_at(g, s)
        zs.append(sum(p[5][2] for p in pads) / len(pads))
        for ln, c, fc, n, dims, centre in pads:
            if min(dims) < MIN_PAD_SIDE - 1e-9:
                probs.error("pads", "pad %r contact face %s is smaller than %.3f x %.3f m" % ((c.name, fmt_list(dims)) + (MIN_PAD_SIDE,) * 2))
    say("  pad centre z relative to TCP along the stroke: min %+.4f, max %+.4f (travel %.4f m)" % (min(zs), max(zs), max(zs) - min(zs)))
    # Palm distance and fingertip overshoot at open.
    _, pads, poses, to_tcp = opening_at(g, 0.0)
    palm_links = [l for l in g.sub_links if g.body_of[l] == g.base]
    palm = max(p[2] for _, _, pts in world_points(g, poses, to_tcp, palm_links) for p in pts)
    tip = max(p[2] for _, _, pts in world_points(g, poses, to_tcp, g.finger_links) for p in pts)
    pad_bottom = max(max(p[2] for p in c_pts) for ln, c, c_pts in world_points(g, poses, to_tcp, g.finger_links)
                     if c.kind == "box" and "pad" in c.name.lower())
    say("  TCP to palm (lowest palm point) %.4f m; fingertip %.4f m beyond TCP; overshoot past pad edge %.4f m"
        % (-palm, tip, tip - pad_bottom))
    if not TIP_OVERSHOOT[0] - 1e-9 <= tip - pad_bottom <= TIP_OVERSHOOT[1] + 1e-9:
        probs.warn("fingertip", "fingertip overshoot past the pad edge is %.4f m (expected %g-%g)" % ((tip - pad_bottom,) + TIP_OVERSHOOT))
    # Grasp clearance: close until the pads are 5 cm apart, then test the rest of the hand against
    # the cube (TCP at its centre) and the cylinder, and everything against the table.
    s_lo, s_hi = 0.0, 1.0
    for _ in range(50):
        mid = (s_lo + s_hi) / 2
        if opening_at(g, mid)[0] > 2 * CUBE_HALF:
            s_lo = mid
        else:
            s_hi = mid
    s5 = (s_lo + s_hi) / 2
    o5, pads, poses, to_tcp = opening_at(g, s5)
    q5 = g.joint_values(s5)
    say("  pads 5 cm apart at stroke %.3f (q[%s] = %s); pad centre z there %+.4f m" % (
        s5, ",".join(g.actuated), fmt_list([q5[j] for j in g.actuated]), sum(p[5][2] for p in pads) / len(pads)))
    for ln, c, pts in world_points(g, poses, to_tcp, g.sub_links, skip_pads=True):
        lo = [min(p[k] for p in pts) for k in range(3)]
        hi = [max(p[k] for p in pts) for k in range(3)]
        eps = 5e-4
        if all(lo[k] < CUBE_HALF - eps and hi[k] > -CUBE_HALF + eps for k in range(3)):
            probs.warn("clearance", "at 5 cm opening the AABB of %r collision %r overlaps the cube" % (ln, c.name or c.kind))
        if any(math.hypot(p[0], p[1]) < CYL_R - eps and abs(p[2]) < CYL_HALF_H for p in pts):
            probs.warn("clearance", "at 5 cm opening %r collision %r has a point inside the cylinder" % (ln, c.name or c.kind))
    lowest = max(p[2] for _, _, pts in world_points(g, poses, to_tcp, g.sub_links) for p in pts)
    say("  lowest gripper point at the 5 cm grasp: %.4f m beyond TCP (table at +%.3f for the cube, +%.3f for the cylinder)"
        % (lowest, CUBE_HALF, CYL_HALF_H))
    if lowest >= CUBE_HALF:
        probs.error("clearance", "the gripper would hit the table when grasping the cube at its centre")
    worst = {}
    for s in samples[::2]:
        for d, a, b in self_collisions(g, s):
            if d > worst.get((a, b), (0.0, 0.0))[0]:
                worst[(a, b)] = (d, s)
    for (a, b), (d, s) in sorted(worst.items()):
        probs.warn("self-collision", "%s and %s (bodies not joined to each other) overlap by %.2f mm at stroke %.1f"
                   % (a, b, d * 1000, s))
    say("  self-collision check (bodies not joined by a joint, 11 stroke samples): %d overlapping pairs" % len(worst))
    say("  max_effort %s (URDF effort %s)" % (g.max_effort, [g.joints[j].effort for j in g.actuated]))
    return out


def suggest_inertia(g):
    for ln in g.sub_links:
        link = g.links[ln]
        vol, com, cov = g.geometry_mass_props([ln], ln)
        if vol <= 0:
            continue
        m = link.mass if link.mass else 0.05
        inertia = inertia_from_cov([[x * m / vol for x in row] for row in cov])
        big = max(inertia[k][k] for k in range(3))
        inertia = [[0.0 if abs(x) < 1e-9 * big else x for x in row] for row in inertia]
        print('  <!-- %s: geometry volume %.4g m^3 -->' % (ln, vol))
        print('    <inertial>\n      <origin xyz="%s" rpy="0 0 0"/>\n      <mass value="%g"/>' % (
            " ".join("%.5g" % (0.0 if abs(c) < 1e-12 else c) for c in com), m))
        print('      <inertia ixx="%.4g" ixy="%.4g" ixz="%.4g" iyy="%.4g" iyz="%.4g" izz="%.4g"/>\n    </inertial>' % (
            inertia[0][0], inertia[0][1], inertia[0][2], inertia[1][1], inertia[1][2], inertia[2][2]))


def check_one(toml_path, design=True, quiet=False):
    probs = Problems()
    lines = []
    try:
        g = Gripper(toml_path, probs)
        check_inertials(g, probs)
        if design and not probs.codes("error"):
            lines = check_design(g, probs)
    except Fatal:
        g = None
    if not quiet:
        for ln in lines:
            print(ln)
        for sev, code, msg in probs.items:
            print("  %s[%s]: %s" % (sev.upper(), code, msg))
    return g, probs


def check_bare_urdf(path, package_roots=None):
    """A URDF without a gripper.toml: parse it, load its meshes, check masses of jointed links."""
    probs = Problems()
    try:
        links, joints, children = parse_urdf(path, package_roots or {}, probs)
        load_collision_meshes(links, list(links), probs)
        for j in joints.values():
            if j.kind == "fixed":
                continue
            link = links[j.child]
            if link.has_inertial and (link.mass is None or link.mass <= 0):
                probs.error("zero-mass", "link %r (moved by %s joint %r) has mass %s" % (link.name, j.kind, j.name, link.mass))
            elif not link.has_inertial:
                probs.warn("no-inertial", "link %r has no <inertial>" % link.name)
            elif link.inertia is None:
                probs.warn("no-inertia", "link %r has <inertial> but no <inertia>" % link.name)
            else:
                ev = sym_eigenvalues(link.inertia)
                if ev[0] <= 0 or ev[2] > ev[0] + ev[1]:
                    probs.warn("inertia-triangle", "link %r: principal moments %s" % (link.name, fmt_list(ev)))
    except Fatal:
        pass
    return probs


# --------------------------------------------------------------------------- fixtures

F = "tests/fixtures/"
# path -> (expected error codes, allowed warning codes). Meshes are checked separately below.
FIXTURES = {
    F + "urdf/arm_with_hand/gripper.toml": (set(), set()),
    F + "urdf/primitives/gripper.toml": (set(), {"no-inertial", "no-inertia", "inertia-triangle", "inertia-magnitude"}),
    F + "urdf/primitives.urdf": (set(), {"no-inertial", "no-inertia", "inertia-triangle"}),
    F + "urdf/inertial_without_inertia.urdf": (set(), {"no-inertia"}),
    F + "urdf/mesh_formats/gripper.toml": (set(), set()),
    F + "urdf/unknown_tags.urdf": (set(), set()),
    F + "urdf/pybullet_layout/gripper.toml": (set(), {"undeclared-prefix"}),
    F + "urdf/light_box_pads/gripper.toml": (set(), set()),
    F + "urdf/linkage_mm/gripper.toml": (set(), {"undeclared-prefix"}),
    F + "bad/malformed.urdf": ({"xml"}, set()),
    F + "bad/missing_mesh/gripper.toml": ({"mesh-missing"}, set()),
    F + "bad/mimic_unknown.urdf": ({"mimic-unknown"}, set()),
    F + "bad/nan_origin.urdf": ({"non-finite"}, set()),
    F + "bad/zero_mass.urdf": ({"zero-mass"}, set()),
    F + "bad/xacro/gripper.toml": ({"xacro"}, set()),
    F + "bad/empty_mesh/gripper.toml": ({"mesh-empty"}, set()),
    F + "bad/empty_mesh/empty_stl.urdf": ({"mesh-empty"}, set()),
    F + "bad/empty_mesh/no_faces_obj.urdf": ({"mesh-empty"}, set()),
    F + "bad/no_toml/gripper.toml": ({"no-toml"}, set()),
    F + "bad/unknown_base/gripper.toml": ({"unknown-link"}, set()),
    F + "bad/toml_typo/gripper.toml": ({"toml-unknown-field", "toml-missing-field"}, set()),
}
# mesh file -> expected (error or None, closed?)
FIXTURE_MESHES = {
    F + "meshes/box_5cm.obj": (None, True, (0.05, 0.05, 0.05)),
    F + "meshes/box_5cm_ascii.stl": (None, True, (0.05, 0.05, 0.05)),
    F + "meshes/box_5cm_binary.STL": (None, True, (0.05, 0.05, 0.05)),
    F + "meshes/cylinder_r25_h80.ply": (None, True, (0.05, 0.05, 0.08)),
    F + "meshes/open_box.obj": (None, False, (0.05, 0.05, 0.05)),
    F + "meshes/box_mm.stl": (None, True, (50.0, 50.0, 50.0)),
    F + "meshes/empty.obj": ("no triangles", None, None),
    F + "meshes/bad_index.obj": ("vertex 99", None, None),
}


def run_fixtures():
    ok = True
    for rel, (want_err, allow_warn) in FIXTURES.items():
        path = os.path.join(ROOT, rel)
        if rel.endswith(".toml"):
            _, probs = check_one(path, design=False, quiet=True)
        else:
            probs = check_bare_urdf(path)
        errs, warns = probs.codes("error"), probs.codes("warning")
        good = errs == want_err and warns <= allow_warn
        ok &= good
        print("%-4s %s" % ("ok" if good else "FAIL", rel))
        for sev, code, msg in probs.items:
            print("       %s[%s]: %s" % (sev, code, msg))
        if not good:
            print("       expected errors %s, allowed warnings %s" % (sorted(want_err), sorted(allow_warn)))
    for rel, (want_err, want_closed, want_size) in FIXTURE_MESHES.items():
        path = os.path.join(ROOT, rel)
        try:
            verts, tris = load_mesh(path)
            closed, oriented, vol = mesh_topology(verts, tris)
            size = [max(v[k] for v in verts) - min(v[k] for v in verts) for k in range(3)]
            good = (want_err is None and closed == want_closed and (not closed or (oriented and vol > 0))
                    and all(abs(a - b) < 1e-6 * max(1, b) for a, b in zip(size, want_size)))
            msg = "%d triangles, closed=%s, outward=%s, volume %.6g, size %s" % (len(tris), closed, oriented and vol > 0, vol, fmt_list(size))
        except MeshError as e:
            good = want_err is not None and want_err in str(e)
            msg = "error: %s" % e
        ok &= good
        print("%-4s %s: %s" % ("ok" if good else "FAIL", rel, msg))
    return ok


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    if "--fixtures" in argv:
        return 0 if run_fixtures() else 1
    if not args:
        args = sorted(os.path.join(ROOT, "robots", d) for d in os.listdir(os.path.join(ROOT, "robots"))
                      if os.path.isfile(os.path.join(ROOT, "robots", d, "gripper.toml")))
    status = 0
    for a in args:
        toml_path = a if a.endswith(".toml") else os.path.join(a, "gripper.toml")
        g, probs = check_one(toml_path)
        if "--suggest-inertia" in argv and g is not None:
            suggest_inertia(g)
        if probs.codes("error"):
            status = 1
        print()
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

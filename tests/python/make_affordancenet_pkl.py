#!/usr/bin/env python3
"""Writes pickles in 3D AffordanceNet's dataset layout with Python's own pickle and NumPy.

graspbed reads these files without Python (`graspbed annotate --from-cloud FILE.pkl`); this
script makes the test inputs that reader is checked on, the way a lab's training code would
write them, so the reader is tested against real NumPy pickles and not only its own writer.

The layout (what the benchmark's `AffordNetDataset` loader reads): a list of dicts, one per
shape, with `shape_id` (str), `semantic class` (str, e.g. "Mug"), `affordance` (the list of
label names) and the cloud under `full_shape` as {"coordinate": float (N, 3),
"label": {name: float (N, 1)}}; a partial-view file has `partial` = {view_id: cloud}; a
rotate file has `rotate` = {"z" | "so3": {index: (3, 3) matrix}} and no points.

Entries come from graspbed NPZ samples (--npz ID=FILE: `points`, `labels` [N, 18] and
`category`) and/or synthetic shapes (--synthetic K: K entries of 4 points with values that
are exact in float32, described in tests/fixtures/pkl/README.md).

Variants: --protocol 2..5; --numpy-module core (as NumPy < 2 writes, `numpy.core...`) or
_core (NumPy >= 2); --coordinate-dtype float32|float64; --label-shape column (N, 1) or
flat (N,); --fortran (coordinates stored in Fortran order); --labels all (every label key,
as the benchmark writes) or nonzero (only labels that score somewhere); --layout
full|partial|rotate; --unsupported-global (the label dict as a collections.OrderedDict, a
class the reader refuses by name); --extra-label NAME (one more label array of zeros under
that key, e.g. a name that is no label). The file is loaded back with pickle after writing and
compared, so every file this script makes is one NumPy itself reads.

Usage: make_affordancenet_pkl.py OUT.pkl [options] (--npz ID=FILE ... | --synthetic K)
"""

import argparse
import collections
import contextlib
import io
import pickle
import sys
import warnings

import numpy as np

# The benchmark's label keys, in its channel order (note `displaY`).
LABEL_KEYS = [
    "grasp", "contain", "lift", "openable", "layable", "sittable", "support", "wrap_grasp",
    "pourable", "move", "displaY", "pushable", "pull", "listen", "wear", "press", "cut", "stab",
]
CLASSES = ["Mug", "TrashCan", "Bottle", "Knife"]


def synthetic(k):
    """Entry k: 4 points, coordinate i = (0.5 i + k, -0.25 i, 0.125 i^2); grasp = i % 2,
    contain = 0.25 i, displaY = 1 at i = 0; other labels 0; class CLASSES[k % 4]."""
    i = np.arange(4, dtype=np.float64)
    points = np.stack([0.5 * i + k, -0.25 * i, 0.125 * i * i], axis=1)
    labels = np.zeros((4, 18))
    labels[:, LABEL_KEYS.index("grasp")] = i % 2
    labels[:, LABEL_KEYS.index("contain")] = 0.25 * i
    labels[0, LABEL_KEYS.index("displaY")] = 1.0
    return f"synthetic_{k}", CLASSES[k % len(CLASSES)], points, labels


def from_npz(spec):
    shape_id, path = spec.split("=", 1)
    with np.load(path) as z:
        return shape_id, str(z["category"]), z["points"], z["labels"]


def cloud(points, labels, args):
    coordinate = points.astype(args.coordinate_dtype)
    if args.fortran:
        coordinate = np.asfortranarray(coordinate)
    label = {}
    for channel, key in enumerate(LABEL_KEYS):
        column = labels[:, channel].astype(np.float32)
        if args.labels == "nonzero" and not (column > 0).any():
            continue
        label[key] = column.reshape(-1, 1) if args.label_shape == "column" else column
    for name in args.extra_label:
        label[name] = np.zeros(len(points), np.float32)
    if args.unsupported_global:
        label = collections.OrderedDict(label)
    return {"coordinate": coordinate, "label": label}


def entry(shape_id, category, points, labels, args):
    record = {"shape_id": shape_id, "semantic class": category, "affordance": list(LABEL_KEYS)}
    if args.layout == "full":
        record["full_shape"] = cloud(points, labels, args)
    elif args.layout == "partial":
        # Two views: the first and the last three points of the shape, ids as strings.
        record["partial"] = {
            "0": cloud(points[:3], labels[:3], args),
            "1": cloud(points[-3:], labels[-3:], args),
        }
    else:
        turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        record["rotate"] = {"z": {0: turn}}
    return record


@contextlib.contextmanager
def numpy_module(spelling):
    """With `core`, NumPy 2's array and buffer constructors pickle under NumPy 1's module
    names, which NumPy 2 still resolves to the same functions (so pickle's identity check
    passes and the file loads under either NumPy)."""
    if spelling == "_core" or not np.__version__.startswith("2"):
        yield
        return
    reconstruct = np._core.multiarray._reconstruct
    frombuffer = np._core.numeric._frombuffer
    saved = (reconstruct.__module__, frombuffer.__module__)
    reconstruct.__module__ = "numpy.core.multiarray"
    frombuffer.__module__ = "numpy.core.numeric"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            yield
    finally:
        reconstruct.__module__, frombuffer.__module__ = saved


def same(a, b):
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("out")
    p.add_argument("--npz", action="append", default=[], metavar="ID=FILE")
    p.add_argument("--synthetic", type=int, default=0, metavar="K")
    p.add_argument("--protocol", type=int, default=4, choices=[2, 3, 4, 5])
    p.add_argument("--numpy-module", default="_core", choices=["core", "_core"])
    p.add_argument("--coordinate-dtype", default="float32", choices=["float32", "float64"])
    p.add_argument("--label-shape", default="column", choices=["column", "flat"])
    p.add_argument("--labels", default="all", choices=["all", "nonzero"])
    p.add_argument("--layout", default="full", choices=["full", "partial", "rotate"])
    p.add_argument("--fortran", action="store_true")
    p.add_argument("--unsupported-global", action="store_true")
    p.add_argument("--extra-label", action="append", default=[], metavar="NAME")
    args = p.parse_args()
    shapes = [from_npz(s) for s in args.npz] + [synthetic(k) for k in range(args.synthetic)]
    if not shapes:
        p.error("give --npz ID=FILE and/or --synthetic K")
    data = [entry(*s, args) for s in shapes]
    buffer = io.BytesIO()
    with numpy_module(args.numpy_module):
        pickle.dump(data, buffer, protocol=args.protocol)
    raw = buffer.getvalue()
    wanted, other = b"numpy.core.", b"numpy._core."
    if args.numpy_module == "_core":
        wanted, other = other, wanted
    if wanted not in raw or other in raw:
        sys.exit(f"the pickle does not name {wanted.decode()} alone, as asked")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        back = pickle.loads(raw)
    if not same(data, back):
        sys.exit("the pickle does not load back to what was written")
    with open(args.out, "wb") as f:
        f.write(raw)


if __name__ == "__main__":
    main()

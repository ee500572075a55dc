"""Reading what `graspbed gen` wrote, for training: `AffordanceDataset`, one labelled cloud per
item, as a dict of numpy arrays.

Use it to train an affordance model on graspbed's synthetic data: it is a
`torch.utils.data.Dataset` when torch is importable (so a `DataLoader` batches it as is), a
plain sequence otherwise. Pure Python over numpy: it never needs the compiled graspbed
extension, so it works wherever the dataset folder is.

The layout it reads (docs/dataset.md)::

    ROOT/samples/<part>/<shape_id>/meta.json              {"shape_id", "category", "part"}
    ROOT/samples/<part>/<shape_id>/full.npz               the full shape ("full")
    ROOT/samples/<part>/<shape_id>/view_<pose>_<view>.npz one partial view each ("partial")

(the pickles and JSONL files beside `samples/` hold the same clouds in 3D AffordanceNet's and
PAVLM's layouts; this reads the NPZ samples, which have everything: normals, camera, poses).
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np

#: The 18 affordance labels, in the channel order of every `labels` array (3D AffordanceNet's).
LABELS = (
    "grasp", "contain", "lift", "openable", "layable", "sittable", "support", "wrap_grasp",
    "pourable", "move", "display", "pushable", "pull", "listen", "wear", "press", "cut", "stab",
)

#: The parts of a split, as `gen` names them.
PARTS = ("train", "val", "test")

#: The kinds of sample: a partial view from a camera, or the full shape.
KINDS = ("partial", "full")

_VIEW_FILE = re.compile(r"view_(\d+)_(\d+)\.npz")

# Arrays an item always has, with their widths ([N, width]); others in an NPZ are passed on.
_REQUIRED = {"points": 3, "labels": len(LABELS)}

# Arrays with a row per point.
_PER_POINT = ("points", "normals", "labels", "world_points")

# Not passed on: `category` becomes a str, `has_labels` is always 1 in a dataset (gen refuses
# unlabelled objects), and a full shape's `intrinsics` / `camera_pose` are placeholders (zeros,
# identity): no camera took it.
_DROPPED = {"partial": {"category", "has_labels"},
            "full": {"category", "has_labels", "intrinsics", "camera_pose"}}

try:  # the torch subclass when torch is there; the same class without it
    from torch.utils.data import Dataset as _TorchDataset
except ImportError:
    _TorchDataset = None

_BASES = (Sequence,) if _TorchDataset is None else (_TorchDataset, Sequence)


class DatasetError(ValueError):
    """A dataset folder that is not laid out as `graspbed gen` writes it; the message names the
    folder or file and what is wrong."""


class _Sample:
    """Where one item comes from."""

    __slots__ = ("path", "shape_id", "category", "pose", "view")

    def __init__(self, path: Path, shape_id: str, category: str, pose=None, view=None):
        self.path, self.shape_id, self.category = path, shape_id, category
        self.pose, self.view = pose, view


class AffordanceDataset(*_BASES):
    """The samples of one part (`"train"`, `"val"` or `"test"`) of a dataset folder written by
    `graspbed gen` (or joined by `gen-merge`), of one kind: `"partial"` views (the default)
    or `"full"` shapes.

    Items are dicts (shapes for N points; arrays float32 unless said):

    ========================  ==================================================================
    ``points``                [N, 3] normalised: centred on the centroid, inside the unit sphere
    ``normals``               [N, 3] unit normals
    ``labels``                [N, 18] ground-truth scores in [0, 1], channels in `LABELS` order
    ``world_points``          [N, 3] the same points in the world frame, m
    ``centroid``, ``scale``   [1, 3] and [1, 1]: world = points * scale + centroid
    ``shape_id``              str, the object instance (``"mug_000"``)
    ``category``              str, its class as 3D AffordanceNet spells it (``"Mug"``)
    partial views only:
    ``view_id``               str ``"<pose>_<view>"``, as the pickles key views
    ``pose``, ``view``        int: which stable pose of the object, which camera of that pose
    ``intrinsics``            [3, 3] pinhole ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels
    ``camera_pose``           [4, 4] camera-to-world (OpenCV frame: x right, y down, z forward)
    ``object_pose``           [4, 4] the object's pose on the table, object-to-world
    ========================  ==================================================================

    Order: instances by shape id, then (full shapes have one sample) views by pose and view
    number. Samples are read when an item is asked for, so a large dataset opens at once.

    ``tensors=True`` gives torch tensors instead of numpy arrays (strings and ints stay as
    they are); it needs torch. ``transform``, if given, is applied to each item dict and its
    result returned instead. Without torch, the class is a plain `collections.abc.Sequence`
    (len, indexing, negative indices, iteration); with torch it is also a
    `torch.utils.data.Dataset`, which the default `DataLoader` collation batches as is.
    """

    def __init__(
        self,
        root: Union[str, Path],
        part: str = "train",
        kind: str = "partial",
        *,
        tensors: bool = False,
        transform: Optional[Callable[[dict], Any]] = None,
    ):
        if part not in PARTS:
            raise ValueError(f"part must be one of {', '.join(PARTS)}, not {part!r}")
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}, not {kind!r}")
        if tensors and _TorchDataset is None:
            raise ImportError("tensors=True needs torch, which is not importable here")
        self.root = Path(root)
        self.part = part
        self.kind = kind
        self.tensors = tensors
        self.transform = transform
        self._samples = _scan(self.root, part, kind)

    def __len__(self) -> int:
        return len(self._samples)

    def __getitem__(self, index: int) -> Any:
        if isinstance(index, (bool, np.bool_)) or not isinstance(index, (int, np.integer)):
            raise TypeError(f"dataset indices are integers, not {type(index).__name__}")
        n = len(self._samples)
        i = int(index) + n if index < 0 else int(index)
        if not 0 <= i < n:
            raise IndexError(f"index {index} is out of range for {n} samples")
        item = _load(self._samples[i], self.kind)
        if self.tensors:
            import torch

            item = {k: torch.from_numpy(v) if isinstance(v, np.ndarray) else v
                    for k, v in item.items()}
        return self.transform(item) if self.transform is not None else item

    @property
    def files(self) -> list:
        """The NPZ file of each item, in order."""
        return [s.path for s in self._samples]

    @property
    def shape_ids(self) -> list:
        """The instances of this part, sorted."""
        return sorted({s.shape_id for s in self._samples})

    def __repr__(self) -> str:
        return (f"AffordanceDataset({str(self.root)!r}, part={self.part!r}, kind={self.kind!r}): "
                f"{len(self)} samples of {len(self.shape_ids)} instances")


def _scan(root: Path, part: str, kind: str) -> list:
    """Every sample of (part, kind) under root, in item order; layout errors name the path."""
    if not root.is_dir():
        raise DatasetError(f"{root}: no such dataset folder")
    samples_dir = root / "samples"
    if not samples_dir.is_dir():
        raise DatasetError(
            f"{root} is not a dataset written by `graspbed gen`: it has no samples/ folder "
            "(expected samples/<part>/<shape_id>/ with meta.json and NPZ files)"
        )
    part_dir = samples_dir / part
    if not part_dir.is_dir():
        return []  # a split may leave a part empty (few instances): gen then writes no folder
    out = []
    for folder in sorted(p for p in part_dir.iterdir() if p.is_dir()):
        meta = _meta(folder / "meta.json", part)
        if meta is None:
            continue  # an instance gen has not started (it writes meta.json first)
        if kind == "full":
            full = folder / "full.npz"
            if full.is_file():
                out.append(_Sample(full, meta["shape_id"], meta["category"]))
            continue
        views = []
        for f in folder.iterdir():
            if f.suffix != ".npz" or f.name == "full.npz":
                continue
            m = _VIEW_FILE.fullmatch(f.name)
            if m is None:
                raise DatasetError(
                    f"{f}: an unexpected sample file (gen writes full.npz and "
                    "view_<pose>_<view>.npz)"
                )
            views.append((int(m.group(1)), int(m.group(2)), f))
        for pose, view, f in sorted(views):
            out.append(_Sample(f, meta["shape_id"], meta["category"], pose, view))
    return out


def _meta(path: Path, part: str) -> Optional[dict]:
    """An instance's meta.json, checked against its place in the layout; None if absent."""
    if not path.is_file():
        return None
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise DatasetError(f"{path}: not readable JSON: {e}") from None
    if not isinstance(meta, dict):
        raise DatasetError(f"{path}: expected a JSON object with shape_id, category and part")
    for key in ("shape_id", "category", "part"):
        if not isinstance(meta.get(key), str):
            raise DatasetError(f"{path}: no string `{key}`")
    if meta["part"] != part:
        raise DatasetError(f"{path}: says part `{meta['part']}` but lies under samples/{part}/")
    if meta["shape_id"] != path.parent.name:
        raise DatasetError(
            f"{path}: says shape_id `{meta['shape_id']}` but lies in folder `{path.parent.name}`"
        )
    return meta


def _load(sample: _Sample, kind: str) -> dict:
    """One sample's item dict, its arrays checked; errors name the file and the array."""
    path = sample.path
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise DatasetError(f"{path}: not a readable NPZ sample: {e}") from None
    for key, width in _REQUIRED.items():
        if key not in arrays:
            raise DatasetError(f"{path}: no array `{key}` (a dataset sample is labelled)")
        a = arrays[key]
        if a.ndim != 2 or a.shape[1] != width:
            raise DatasetError(f"{path}: `{key}` has shape {a.shape}, not [N, {width}]")
    n = len(arrays["points"])
    for key, a in arrays.items():
        if key in _PER_POINT and len(a) != n:
            raise DatasetError(f"{path}: `{key}` has {len(a)} rows for {n} points")
    category = arrays.get("category")
    item = {k: v for k, v in arrays.items() if k not in _DROPPED[kind]}
    item["shape_id"] = sample.shape_id
    # The NPZ's own spelling (3D AffordanceNet's "Mug"); meta.json's ("mug") if it has none.
    item["category"] = str(category) if category is not None else sample.category
    if kind == "partial":
        item["view_id"] = f"{sample.pose}_{sample.view}"
        item["pose"] = sample.pose
        item["view"] = sample.view
    return item

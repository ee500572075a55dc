"""graspbed.datasets.AffordanceDataset over a small dataset the real `graspbed gen` writes:
its items against the 3D AffordanceNet pickles gen writes beside the samples, the parts of the
split, the sequence protocol, the torch Dataset when torch is importable (and the plain
sequence when it is not), and layout errors that name the folder or file."""

import pickle
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from graspbed.datasets import LABELS, AffordanceDataset, DatasetError

OBJECTS = ["mug_000", "mug_001", "bowl_000", "bowl_001", "bottle_000", "bottle_001",
           "knife_000", "knife_001", "bag_000", "hat_000"]
POINTS = 64

PARTIAL_KEYS = {"points", "normals", "labels", "world_points", "centroid", "scale", "shape_id",
                "category", "view_id", "pose", "view", "intrinsics", "camera_pose",
                "object_pose"}
FULL_KEYS = {"points", "normals", "labels", "world_points", "centroid", "scale", "shape_id",
             "category"}


@pytest.fixture(scope="module")
def dataset(graspbed_bin, repo, tmp_path_factory) -> Path:
    """Ten instances (the seen split puts 8:1:1 of them in train/val/test), two poses of two
    small views each, 64 points per cloud."""
    root = tmp_path_factory.mktemp("gen") / "ds"
    done = subprocess.run(
        [graspbed_bin, "gen", "--objects", *[str(repo / "objects" / o) for o in OBJECTS],
         "--out", str(root), "--views", "2", "--poses", "2", "--points", str(POINTS),
         "--width", "64", "--height", "48", "--seed", "5"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return root


def pickled(root: Path, kind: str, part: str) -> list:
    name = "partial" if kind == "partial" else "full_shape"
    with open(root / f"{name}_{part}_data.pkl", "rb") as f:
        return pickle.load(f)


def labels_of(entry: dict, cloud: dict) -> np.ndarray:
    """A pickle cloud's labels as [N, 18], channels in the order the entry lists them."""
    return np.hstack([cloud["label"][name] for name in entry["affordance"]])


def check_cloud(item: dict, entry: dict, cloud: dict):
    assert np.array_equal(item["points"], cloud["coordinate"])
    assert np.array_equal(item["labels"], labels_of(entry, cloud))
    assert item["shape_id"] == entry["shape_id"]
    assert item["category"] == entry["semantic class"]
    for key in ("points", "normals", "labels", "world_points"):
        assert item[key].dtype == np.float32 and item[key].shape[0] == POINTS, key
    assert item["labels"].shape == (POINTS, 18)
    assert ((item["labels"] >= 0) & (item["labels"] <= 1)).all()
    assert np.allclose(np.linalg.norm(item["normals"], axis=1), 1, atol=1e-4)
    assert (np.linalg.norm(item["points"], axis=1) <= 1 + 1e-5).all(), "inside the unit sphere"
    world = item["points"] * item["scale"] + item["centroid"]
    assert np.allclose(world, item["world_points"], atol=1e-5)


def test_label_channels_are_the_benchmarks():
    # The pickles spell "display" as the benchmark does ("displaY"); the channels agree.
    assert len(LABELS) == 18 and LABELS[0] == "grasp" and LABELS[10] == "display"


@pytest.mark.parametrize("part", ["train", "val", "test"])
def test_partial_views_are_the_pickles_clouds(dataset, part):
    entries = pickled(dataset, "partial", part)
    assert entries, f"the split gave {part} some instances"
    views = {(e["shape_id"], v): (e, c) for e in entries for v, c in e["partial"].items()}
    ds = AffordanceDataset(dataset, part=part)
    assert len(ds) == len(views) > 0
    seen = []
    for item in ds:
        assert set(item) == PARTIAL_KEYS
        entry, cloud = views[(item["shape_id"], item["view_id"])]
        check_cloud(item, entry, cloud)
        assert [a if a != "displaY" else "display" for a in entry["affordance"]] == list(LABELS)
        assert item["view_id"] == f"{item['pose']}_{item['view']}"
        assert item["intrinsics"].shape == (3, 3)
        assert np.array_equal(item["intrinsics"][2], [0, 0, 1])
        for pose in ("camera_pose", "object_pose"):
            assert item[pose].shape == (4, 4) and np.array_equal(item[pose][3], [0, 0, 0, 1])
        seen.append((item["shape_id"], item["pose"], item["view"]))
    assert seen == sorted(seen), "by instance, then pose and view"
    assert len(set(seen)) == len(views)


@pytest.mark.parametrize("part", ["train", "val", "test"])
def test_full_shapes_are_the_pickles_clouds(dataset, part):
    entries = {e["shape_id"]: e for e in pickled(dataset, "full", part)}
    ds = AffordanceDataset(dataset, part=part, kind="full")
    assert len(ds) == len(entries) > 0
    for item in ds:
        assert set(item) == FULL_KEYS
        entry = entries[item["shape_id"]]
        check_cloud(item, entry, entry["full_shape"])
    assert ds.shape_ids == sorted(entries)


def test_the_parts_split_the_instances(dataset):
    parts = [set(AffordanceDataset(dataset, part=p, kind="full").shape_ids)
             for p in ("train", "val", "test")]
    assert set.union(*parts) == set(OBJECTS)
    assert sum(map(len, parts)) == len(OBJECTS), "no instance in two parts"
    partial = set(AffordanceDataset(dataset, part="train").shape_ids)
    assert partial <= parts[0]


def test_a_sequence_of_items(dataset):
    ds = AffordanceDataset(dataset)
    n = len(ds)
    assert isinstance(ds, Sequence)
    assert np.array_equal(ds[-1]["points"], ds[n - 1]["points"])
    assert not np.array_equal(ds[0]["points"], ds[1]["points"])
    assert ds[np.int64(1)]["view_id"] == ds[1]["view_id"]
    for bad in (n, -n - 1):
        with pytest.raises(IndexError, match=f"out of range for {n} samples"):
            ds[bad]
    with pytest.raises(TypeError):
        ds["0"]
    assert len(list(ds)) == n
    assert len(ds.files) == n and all(p.is_file() and p.suffix == ".npz" for p in ds.files)
    assert f"{n} samples" in repr(ds)
    # Items are read afresh: changing one does not change the next read.
    first = ds[0]
    first["points"][:] = 7
    assert not (ds[0]["points"] == 7).any()
    # transform replaces each item.
    sizes = AffordanceDataset(dataset, transform=lambda item: item["points"].shape)
    assert list(sizes) == [(POINTS, 3)] * n


def test_a_plain_sequence_without_torch(dataset, package_env):
    # Whether or not torch is installed here, the module must work without it: a child
    # interpreter where `import torch` fails.
    code = f"""
import sys
sys.modules["torch"] = None  # import torch raises ImportError
from collections.abc import Sequence
from graspbed.datasets import AffordanceDataset
ds = AffordanceDataset({str(dataset)!r}, part="val")
assert AffordanceDataset.__mro__[1] is Sequence, AffordanceDataset.__mro__
assert len(ds) > 0 and ds[0]["labels"].shape == ({POINTS}, 18)
try:
    AffordanceDataset({str(dataset)!r}, tensors=True)
except ImportError as e:
    assert "needs torch" in str(e)
else:
    raise AssertionError("tensors=True without torch")
print("plain", len(ds))
"""
    done = subprocess.run([sys.executable, "-c", code], env=package_env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("plain ")


def test_a_torch_dataset_when_torch_is_there(dataset):
    torch = pytest.importorskip("torch")
    from torch.utils.data import DataLoader, Dataset

    ds = AffordanceDataset(dataset)
    assert isinstance(ds, Dataset) and isinstance(ds, Sequence)
    batch = next(iter(DataLoader(ds, batch_size=4)))
    assert batch["points"].shape == (4, POINTS, 3)
    assert batch["labels"].dtype == torch.float32
    assert len(batch["shape_id"]) == 4
    item = AffordanceDataset(dataset, tensors=True)[0]
    assert isinstance(item["points"], torch.Tensor) and isinstance(item["shape_id"], str)
    assert torch.equal(item["points"], torch.from_numpy(ds[0]["points"]))


def copy_of(dataset: Path, tmp_path: Path) -> Path:
    root = tmp_path / "copy"
    shutil.copytree(dataset / "samples", root / "samples")
    return root


def test_bad_layouts_are_named(dataset, tmp_path):
    with pytest.raises(DatasetError, match="no such dataset folder"):
        AffordanceDataset(tmp_path / "nowhere")
    with pytest.raises(DatasetError, match=f"{re.escape(str(tmp_path))}.* no samples/ folder"):
        AffordanceDataset(tmp_path)
    with pytest.raises(ValueError, match="part must be one of train, val, test"):
        AffordanceDataset(dataset, part="training")
    with pytest.raises(ValueError, match="kind must be one of partial, full"):
        AffordanceDataset(dataset, kind="partial_view")

    root = copy_of(dataset, tmp_path)
    shutil.rmtree(root / "samples" / "test")
    assert len(AffordanceDataset(root, part="test")) == 0, "an empty part"

    instance = sorted((root / "samples" / "train").iterdir())[0]
    meta = instance / "meta.json"
    good = meta.read_text()
    meta.write_text("{ not json")
    with pytest.raises(DatasetError, match=f"{re.escape(str(meta))}: not readable JSON"):
        AffordanceDataset(root)
    meta.write_text(good.replace('"train"', '"val"'))
    with pytest.raises(DatasetError, match="says part `val` but lies under samples/train/"):
        AffordanceDataset(root)
    meta.write_text(good)

    stray = instance / "view_0.npz"
    shutil.copy(instance / "full.npz", stray)
    with pytest.raises(DatasetError, match=f"{re.escape(str(stray))}: an unexpected sample file"):
        AffordanceDataset(root)
    stray.unlink()
    assert AffordanceDataset(root, kind="full")[0]["shape_id"] == instance.name

    # Sample files are read when asked for: the error comes then, naming the file.
    ds = AffordanceDataset(root)
    broken = ds.files[0]
    broken.write_bytes(b"not a zip archive")
    with pytest.raises(DatasetError, match=f"{re.escape(str(broken))}: not a readable NPZ sample"):
        ds[0]
    full = instance / "full.npz"
    with np.load(full) as z:
        arrays = {k: z[k] for k in z.files if k != "labels"}
    np.savez(full, **arrays)
    with pytest.raises(DatasetError, match=f"{re.escape(str(full))}: no array `labels`"):
        AffordanceDataset(root, kind="full")[0]

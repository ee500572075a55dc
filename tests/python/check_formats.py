#!/usr/bin/env python3
"""Loads a `graspbed gen --format laso|openad` folder the way that project's loader does.

Usage: check_formats.py laso|openad DIR POINTS

laso: as LASO's `AffordQ` (data_utils/shapenetpart.py): `anno_{split}.pkl` (a list of
{shape_id, class, affordance, mask}), `objects_{split}.pkl` ({shape_id: points}) and
`Affordance-Question.csv`, looked up by (Object, Affordance) with `Question0` for val/test
and `Question1..14` for training. LASO reads the CSV with pandas; this uses the csv module,
which parses the same quoting, so the test needs numpy only.

openad: as OpenAD's `AffordNetDataset` (dataset/AffordanceNet.py) with partial False and
True, its trainer's `label.long()` and its loss's `np.load(weights_dir)`.

Exits 3 when numpy is missing, so the calling test can tell that from a failure.
"""
import csv
import os
import pickle
import random
import sys

try:
    import numpy as np
except ImportError:
    sys.exit(3)

SPLITS = ("train", "val", "test")

# LASO's loader's tables (its classes lower-cased as its cls2idx does, its afford_cl list).
LASO_CLASSES = [c.lower() for c in [
    "Bag", "Bed", "Bowl", "Clock", "Dishwasher", "Display", "Door", "Earphone", "Faucet",
    "Hat", "StorageFurniture", "Keyboard", "Knife", "Laptop", "Microwave", "Mug",
    "Refrigerator", "Chair", "Scissors", "Table", "TrashCan", "Vase", "Bottle"]]
LASO_AFFORDANCES = ["lay", "sit", "support", "grasp", "lift", "contain", "open", "wrap_grasp",
                    "pour", "move", "display", "push", "pull", "listen", "wear", "press",
                    "cut", "stab"]

# OpenAD's configs' class list (train_affordance / data.category).
OPENAD_CLASSES = ["grasp", "contain", "lift", "openable", "layable", "sittable", "support",
                  "wrap_grasp", "pourable", "move", "displaY", "pushable", "pull", "listen",
                  "wear", "press", "cut", "stab", "none"]


def pc_normalize(pc):
    centroid = np.mean(pc, axis=0)
    pc = pc - centroid
    m = np.max(np.sqrt(np.sum(pc ** 2, axis=1)))
    return pc / m


def check_laso(d, n):
    with open(os.path.join(d, "Affordance-Question.csv"), newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames
        rows = list(reader)
    assert header == ["Object", "Affordance"] + [f"Question{i}" for i in range(15)], header
    by_pair = {}
    for r in rows:
        key = (r["Object"], r["Affordance"])
        assert key not in by_pair, f"pair {key} twice"
        by_pair[key] = [r[f"Question{i}"] for i in range(15)]
    for key, qs in by_pair.items():
        assert key[0] in LASO_CLASSES and key[1] in LASO_AFFORDANCES, key
        assert all(q.strip() for q in qs), key
        assert len(set(qs)) >= 5, f"{key}: only {len(set(qs))} distinct questions"
        assert key[0] in qs[0] or key[0] == "trashcan", (key, qs[0])
    total = 0
    for split in SPLITS:
        with open(os.path.join(d, f"anno_{split}.pkl"), "rb") as f:
            anno = pickle.load(f)
        with open(os.path.join(d, f"objects_{split}.pkl"), "rb") as f:
            objects = pickle.load(f)
        assert isinstance(anno, list) and isinstance(objects, dict)
        for item in anno:
            assert set(item) == {"shape_id", "class", "affordance", "mask"}, item.keys()
            # What __getitem__ does.
            point_set = objects[str(item["shape_id"])]
            assert point_set.dtype == np.float32 and point_set.shape == (n, 3), point_set.shape
            point_set = pc_normalize(point_set).transpose()
            assert point_set.shape == (3, n)
            cls = item["class"]
            assert cls in LASO_CLASSES, cls
            assert item["affordance"] in LASO_AFFORDANCES, item["affordance"]
            np.array(LASO_AFFORDANCES.index(item["affordance"])).astype(np.int64)
            mask = item["mask"]
            assert mask.dtype == np.float32 and mask.shape == (n,), (mask.dtype, mask.shape)
            assert mask.min() >= 0 and mask.max() <= 1 and mask.max() > 0
            # find_rephrase: Question0 at val/test, one of Question1..14 in training.
            qid = random.randint(1, 14) if split == "train" else 0
            assert by_pair[(cls, item["affordance"])][qid]
            total += 1
        shapes_with_anno = {item["shape_id"] for item in anno}
        assert shapes_with_anno == set(objects), (shapes_with_anno, set(objects))
    assert total > 0
    print(f"laso ok: {total} annotations, {len(by_pair)} question rows")


def check_openad(d, n):
    seen_classes = set()
    for partial, stem in ((False, "full_shape"), (True, "partial_view")):
        weights = np.load(os.path.join(d, f"{stem}_weights.npy"))
        assert weights.shape == (len(OPENAD_CLASSES),) and weights.dtype == np.float32
        assert (weights > 0).all(), weights
        samples = 0
        for split in SPLITS:
            with open(os.path.join(d, f"{stem}_{split}_data.pkl"), "rb") as f:
                temp_data = pickle.load(f)
            # load_data
            all_data = []
            for info in temp_data:
                assert {"shape_id", "semantic class", "affordance"} <= set(info)
                if partial:
                    for view, data_info in info["partial"].items():
                        assert isinstance(view, str)
                        all_data.append(data_info)
                else:
                    all_data.append(info["full_shape"])
            # __getitem__ and the trainer's squeeze().long()
            for data_info in all_data:
                model_data = data_info["coordinate"].astype(np.float32)
                assert model_data.shape == (n, 3)
                labels = data_info["label"]
                assert labels.dtype == np.int64 and labels.shape == (n,), (labels.dtype, labels.shape)
                temp = labels.astype(np.float32).reshape(-1, 1)
                model_data = np.concatenate((model_data, temp), axis=1)
                targets = model_data[:, 3:]
                pc_normalize(model_data[:, :3])
                long = np.squeeze(targets).astype(np.int64)
                assert long.min() >= 0 and long.max() < len(OPENAD_CLASSES), (long.min(), long.max())
                seen_classes |= set(long.tolist())
                samples += 1
        assert samples > 0, stem
        print(f"openad {stem} ok: {samples} samples")
    assert OPENAD_CLASSES.index("none") in seen_classes, "no point is none"
    assert len(seen_classes) >= 3, seen_classes
    print("openad classes seen:", sorted(OPENAD_CLASSES[c] for c in seen_classes))


if __name__ == "__main__":
    kind, d, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
    {"laso": check_laso, "openad": check_openad}[kind](d, n)

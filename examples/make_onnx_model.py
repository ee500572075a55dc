#!/usr/bin/env python3
"""Writes graspbed's ONNX test models (needs the `onnx` package and numpy only):

  tests/fixtures/models/tiny_affordance.onnx           the good model, dynamic B and N
  tests/fixtures/models/tiny_affordance.expected.json  a fixed input and the network's output
  tests/fixtures/models/tiny_affordance_static.onnx    the same weights, fixed to B=1, N=64
  tests/fixtures/models/bad/*.onnx                     valid ONNX that breaks graspbed's contract

The network is a tiny per-point MLP: each point's xyz is concatenated with the one-hot label
broadcast over the points, then Linear(21, 16), ReLU, Linear(16, 1), sigmoid:

  inputs  points f32 [B, N, 3]   (normalised cloud)
          label  f32 [B, 18]     (one-hot, graspbed's channel order)
  output  scores f32 [B, N]      (in [0, 1])

The weights come from a fixed seed and the expected output is the same network computed in
numpy (float32), so rerunning this script reproduces every file byte for byte. graspbed's
tests read the committed files: running the script is only needed to change them.

    python3 examples/make_onnx_model.py [OUT_DIR]
"""
import json
import sys
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

LABELS = 18
HIDDEN = 16
SEED = 20240611
# ONNX opset 13 and IR version 7: what PyTorch's exporter has written for years, and well
# inside the range tract implements.
OPSET = 13
IR_VERSION = 7


def weights(labels=LABELS):
    rng = np.random.default_rng(SEED)
    w1 = rng.normal(0.0, 1.0, (3 + labels, HIDDEN)).astype(np.float32)
    b1 = rng.normal(0.0, 0.1, HIDDEN).astype(np.float32)
    w2 = rng.normal(0.0, 0.5, (HIDDEN, 1)).astype(np.float32)
    b2 = np.zeros(1, dtype=np.float32)
    return w1, b1, w2, b2


def forward(points, label, w):
    """The network in numpy, float32 throughout: points [B, N, 3], label [B, 18] -> [B, N]."""
    w1, b1, w2, b2 = w
    b, n, _ = points.shape
    x = np.concatenate([points, np.broadcast_to(label[:, None, :], (b, n, label.shape[1]))], axis=2)
    h = np.maximum(x @ w1 + b1, np.float32(0.0))
    z = (h @ w2 + b2)[..., 0]
    return (np.float32(1.0) / (np.float32(1.0) + np.exp(-z))).astype(np.float32)


def build(
    points_name="points",
    label_name="label",
    scores_name="scores",
    labels=LABELS,
    batch="B",
    n="N",
    doc="",
):
    """The ONNX graph; the arguments exist to make the bad fixtures (wrong names, widths) and
    the fixed-shape one. That one is written as a fixed-shape PyTorch export can look: the
    label's share of the first layer is added (the same sum as over the concatenation) and the
    output is a Reshape to the constant shape, so it only types with its own sizes."""
    w1, b1, w2, b2 = weights(labels)
    inits = [
        numpy_helper.from_array(b1, "b1"),
        numpy_helper.from_array(w2, "w2"),
        numpy_helper.from_array(b2, "b2"),
        numpy_helper.from_array(np.array([1], dtype=np.int64), "axis1"),
    ]
    fixed = isinstance(batch, int) and isinstance(n, int)
    if fixed:
        inits += [
            numpy_helper.from_array(w1[:3], "w1_points"),
            numpy_helper.from_array(w1[3:], "w1_label"),
            numpy_helper.from_array(np.array([batch, n], dtype=np.int64), "bn"),
        ]
        nodes = [
            helper.make_node("MatMul", [points_name, "w1_points"], ["hp"]),
            helper.make_node("MatMul", [label_name, "w1_label"], ["hl"]),
            helper.make_node("Unsqueeze", ["hl", "axis1"], ["hl3"]),
            helper.make_node("Add", ["hp", "hl3"], ["h0"]),
        ]
    else:
        inits += [
            numpy_helper.from_array(w1, "w1"),
            numpy_helper.from_array(np.array([0], dtype=np.int64), "zero"),
            numpy_helper.from_array(np.array([2], dtype=np.int64), "two"),
            numpy_helper.from_array(np.array([labels], dtype=np.int64), "width"),
        ]
        # Broadcasting the label over the points the way PyTorch exports `label[:, None]
        # .expand(-1, N, -1)`: Shape, Slice, Concat and Expand, so the test exercises dynamic
        # shapes.
        nodes = [
            helper.make_node("Shape", [points_name], ["pshape"]),
            helper.make_node("Slice", ["pshape", "zero", "two"], ["bn"]),
            helper.make_node("Concat", ["bn", "width"], ["bnl"], axis=0),
            helper.make_node("Unsqueeze", [label_name, "axis1"], ["label3"]),
            helper.make_node("Expand", ["label3", "bnl"], ["labels"]),
            helper.make_node("Concat", [points_name, "labels"], ["x"], axis=2),
            helper.make_node("MatMul", ["x", "w1"], ["h0"]),
        ]
    nodes += [
        helper.make_node("Add", ["h0", "b1"], ["h1"]),
        helper.make_node("Relu", ["h1"], ["h"]),
        helper.make_node("MatMul", ["h", "w2"], ["z0"]),
        helper.make_node("Add", ["z0", "b2"], ["z1"]),
        helper.make_node("Sigmoid", ["z1"], ["s"]),
        helper.make_node("Reshape", ["s", "bn"], [scores_name])
        if fixed
        else helper.make_node("Squeeze", ["s", "two"], [scores_name]),
    ]
    graph = helper.make_graph(
        nodes,
        "tiny_affordance",
        [
            helper.make_tensor_value_info(points_name, TensorProto.FLOAT, [batch, n, 3]),
            helper.make_tensor_value_info(label_name, TensorProto.FLOAT, [batch, labels]),
        ],
        [helper.make_tensor_value_info(scores_name, TensorProto.FLOAT, [batch, n])],
        initializer=inits,
    )
    model = helper.make_model(
        graph,
        opset_imports=[helper.make_opsetid("", OPSET)],
        ir_version=IR_VERSION,
        producer_name="graspbed examples/make_onnx_model.py",
        doc_string=doc,
    )
    onnx.checker.check_model(model)
    return model


def save(model, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(model.SerializeToString())
    print(f"{path}: {path.stat().st_size} bytes")


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent.parent / "tests/fixtures/models"
    save(build(doc="tiny-affordance-mlp"), out / "tiny_affordance.onnx")
    save(build(batch=1, n=64), out / "tiny_affordance_static.onnx")
    save(build(points_name="xyz"), out / "bad/wrong_input_name.onnx")
    save(build(labels=17), out / "bad/wrong_label_width.onnx")
    save(build(scores_name="logits"), out / "bad/wrong_output_name.onnx")

    # A fixed input inside the unit sphere, as graspbed normalises clouds, and two labels
    # (channels 0 = grasp and 16 = cut) with instructions that resolve to them.
    rng = np.random.default_rng(SEED + 1)
    points = rng.normal(0.0, 1.0, (64, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    points *= rng.uniform(0.0, 1.0, (64, 1)) ** (1.0 / 3.0)
    points = points.astype(np.float32)
    cases = [
        ("grasp", 0, "What part of the mug should we interact with in order to grasp it?"),
        ("cut", 16, "What part of the knife should we interact with in order to cut it?"),
    ]
    label = np.zeros((len(cases), LABELS), dtype=np.float32)
    for i, (_, channel, _) in enumerate(cases):
        label[i, channel] = 1.0
    batch = np.stack([points] * len(cases))
    scores = forward(batch, label, weights())
    # The graph must compute what `forward` does: check it with onnx's own reference runtime.
    from onnx.reference import ReferenceEvaluator

    graph_scores = ReferenceEvaluator(str(out / "tiny_affordance.onnx")).run(
        None, {"points": batch, "label": label}
    )[0]
    assert np.abs(graph_scores - scores).max() < 1e-6, "the ONNX graph and numpy disagree"
    static = ReferenceEvaluator(str(out / "tiny_affordance_static.onnx"))
    for i in range(len(cases)):
        got = static.run(None, {"points": batch[i : i + 1], "label": label[i : i + 1]})[0]
        assert np.abs(got - scores[i : i + 1]).max() < 1e-6, "the fixed-shape graph disagrees"
    expected = {
        "model": "tiny_affordance.onnx",
        "points": [[float(c) for c in p] for p in points],
        "cases": [
            {"label": name, "channel": channel, "instruction": text, "scores": [float(s) for s in row]}
            for (name, channel, text), row in zip(cases, scores)
        ],
    }
    path = out / "tiny_affordance.expected.json"
    path.write_text(json.dumps(expected, indent=1) + "\n")
    print(f"{path}: {len(points)} points, {len(cases)} labels")


if __name__ == "__main__":
    main()

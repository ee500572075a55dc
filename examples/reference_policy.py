#!/usr/bin/env python3
"""graspbed's reference grasp planner (numpy only), over JSON lines on stdin/stdout or over
HTTP (`--http PORT`): a working planner for the protocol of docs/policy-protocol.md served by
graspbed.serve.serve_policy's server, and the misbehaving planner of graspbed's tests
(tests/external_policies.rs).

    graspbed run scenarios/mug_handle.toml --policy "external:python3 examples/reference_policy.py"

The planner: top-down pinches at the best-scored points (the model's scores when the request
has them, else the highest points). For each candidate, the closing axis is the horizontal
direction across which the points within 3 cm are narrowest, the width that extent plus 2 cm
(within the gripper's opening), and the TCP sits half a finger depth below the local top.

How it answers (to test graspbed's readers of each convention):
  --convention NAME  graspbed (default), graspnet (a `grasp_group` of 17-column rows) or
                     contact_graspnet (`pred_grasps_cam` + `scores` + `gripper_openings`)
  --frame NAME       world (default) or a camera's name (cam0, ...): poses in that camera's
                     OpenCV frame, from the request's camera poses
  --quat             graspbed convention only: `xyz` + `quat_wxyz` instead of `matrix`
  --binary           announce "binary": true (arrays arrive as base64 little-endian f32)
  --depth            announce "depth": true (each camera's depth image arrives; checked)
  --batch            announce "batch": true (several trials' observations per request)
  --batch-log FILE   append each request's number of observations to FILE
Misbehaviour, for the tests:
  --crash-after N    exit, as a crash, on the request after the first N
  --hang-on N        never answer request number N (1-based)
  --nan              a NaN in the first grasp's pose
  --skew             a first grasp whose rotation is not orthonormal
  --too-wide         a first grasp wider than the gripper opens
  --unknown-convention  answer in a convention graspbed does not know
  --empty            answer no grasps
  --refuse           answer {"error": ...}
"""
import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np


# graspbed.serve from the checkout, as the reference model server loads it (pure Python, so
# this works before the compiled package is built).
sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference_server import serve  # noqa: E402

CONTACT_GRASPNET_DEPTH = 0.1034  # Contact-GraspNet's base-to-fingertips distance
GRASPNET_DEPTH = 0.02  # the depth our GraspNet rows declare


def plan(request):
    """Ranked top-down grasps as (4 x 4 TCP pose in the world, width, score), best first."""
    points = request["points"].astype(np.float64)
    scores = request.get("scores")
    lo, hi = request["gripper"]["opening_range"]
    finger_depth = request["gripper"]["finger_depth"]
    table_z = request["table"]["z"]
    if len(points) == 0:
        return []
    if scores is not None and (scores >= 0.5).any():
        order = [i for i in np.argsort(-scores, kind="stable") if scores[i] >= 0.5]
        rank = scores
    else:
        order = list(np.argsort(-points[:, 2], kind="stable"))
        rank = points[:, 2] - points[:, 2].min()
    grasps = []
    for i in order[:40]:
        c = points[i]
        near = points[np.hypot(points[:, 0] - c[0], points[:, 1] - c[1]) < 0.03]
        xy = near[:, :2] - near[:, :2].mean(axis=0)
        # The closing axis: the horizontal direction of least spread.
        _, vecs = np.linalg.eigh(xy.T @ xy + 1e-12 * np.eye(2))
        closing = np.array([vecs[0, 0], vecs[1, 0], 0.0])
        extent = np.ptp(xy @ vecs[:, 0]) if len(near) > 1 else 0.0
        width = min(max(extent + 0.02, lo), hi)
        if extent > hi:
            continue
        top = near[:, 2].max()
        z = max(top - 0.5 * finger_depth, table_z + 0.5 * finger_depth + 0.005)
        approach = np.array([0.0, 0.0, -1.0])
        x = np.cross(closing, approach)
        pose = np.eye(4)
        pose[:3, 0], pose[:3, 1], pose[:3, 2] = x, closing, approach
        pose[:3, 3] = [c[0], c[1], z]
        grasps.append((pose, width, float(rank[i])))
        if len(grasps) == 10:
            break
    return grasps


def in_convention(pose, convention):
    """The 4 x 4 of graspbed TCP `pose` written in `convention` (docs/policy-protocol.md)."""
    x, y, z, p = pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3]
    out = np.eye(4)
    if convention == "graspbed":
        return pose.copy()
    if convention == "graspnet":  # x approach, y closing; origin depth/2 before the TCP
        out[:3, 0], out[:3, 1], out[:3, 2] = z, y, np.cross(z, y)
        out[:3, 3] = p - 0.5 * GRASPNET_DEPTH * z
    elif convention == "contact_graspnet":  # z approach, x closing; origin at the hand's base
        out[:3, 0], out[:3, 1], out[:3, 2] = y, np.cross(z, y), z
        out[:3, 3] = p - CONTACT_GRASPNET_DEPTH * z
    else:
        raise ValueError(convention)
    return out


def quat_wxyz(r):
    """The unit quaternion (w, x, y, z) of rotation matrix r (Shepperd's method)."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        return [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    k = int(np.argmax(np.diag(r)))
    i, j, l = k, (k + 1) % 3, (k + 2) % 3
    s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[l, l])
    q = [0.0] * 4
    q[0] = (r[l, j] - r[j, l]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (r[j, i] + r[i, j]) / s
    q[1 + l] = (r[l, i] + r[i, l]) / s
    return q


def planner(args):
    """plan() for serve_policy: the grasps in the convention, frame and form the flags ask
    for, with the misbehaviour they ask for."""

    def answer(request):
        a = args
        if a.refuse:
            raise RuntimeError("refusing to plan")
        if a.depth:
            for cam in request["cameras"]:
                d = cam["depth"]
                assert d.shape == (cam["height"], cam["width"]), f"depth shape {d.shape}"
                assert (d > 0).any(), "an empty depth image"
        planned = [] if a.empty else plan(request)
        world_to_frame = np.eye(4)
        if a.frame != "world":
            cam = next(c for c in request["cameras"] if c["name"] == a.frame)
            world_to_frame = np.linalg.inv(cam["pose"])
        poses = [world_to_frame @ in_convention(p, a.convention) for p, _, _ in planned]
        widths = [w for _, w, _ in planned]
        scores = [s for _, _, s in planned]
        if poses:
            if a.nan:
                poses[0][0, 3] = float("nan")
            if a.skew:
                poses[0][:3, :3] *= 1.2
            if a.too_wide:
                widths[0] = request["gripper"]["opening_range"][1] + 0.05
        if a.unknown_convention:
            return {"convention": "dexnet", "grasps": [{"matrix": p} for p in poses]}
        if a.convention == "graspnet":
            rows = [[s, w, 0.02, GRASPNET_DEPTH, *p[:3, :3].ravel(), *p[:3, 3], -1]
                    for p, w, s in zip(poses, widths, scores)]
            return {"frame": a.frame, "grasp_group": rows}
        if a.convention == "contact_graspnet":
            return {"frame": a.frame, "pred_grasps_cam": poses, "scores": scores,
                    "gripper_openings": widths}
        grasps = []
        for p, w, s in zip(poses, widths, scores):
            g = {"width": w, "score": s}
            if a.quat:
                g["xyz"], g["quat_wxyz"] = p[:3, 3], quat_wxyz(p[:3, :3])
            else:
                g["matrix"] = p
            grasps.append(g)
        return {"frame": a.frame, "grasps": grasps}

    return answer


class Misbehaving(serve.PlannerServer):
    """graspbed.serve's planner server, crashing, hanging or writing NaN as the flags say."""

    def __init__(self, args):
        one = planner(args)
        plan = (lambda requests: [one(r) for r in requests]) if args.batch else one
        super().__init__(plan, binary=args.binary, depth=args.depth, batch=args.batch,
                         name="reference_policy", version="1.0")
        self.args = args
        self.served = 0

    def answer(self, request):
        self.served += 1
        if self.args.crash_after is not None and self.served > self.args.crash_after:
            os._exit(3)  # at once, as a crash: no answer
        if self.args.hang_on is not None and self.served == self.args.hang_on:
            time.sleep(3600)
        if self.args.batch_log is not None:
            with open(self.args.batch_log, "a") as log:
                log.write(f"{len(request.get('batch', [request]))}\n")
        return super().answer(request)

    def encode_answer(self, answer):
        if self.args.nan:
            # As a naive server writes it: Python's json writes NaN, which is not JSON.
            return json.dumps(answer, default=serve._plain)
        return super().encode_answer(answer)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--convention", default="graspbed",
                    choices=["graspbed", "graspnet", "contact_graspnet"])
    ap.add_argument("--frame", default="world")
    ap.add_argument("--quat", action="store_true")
    ap.add_argument("--binary", action="store_true")
    ap.add_argument("--depth", action="store_true")
    ap.add_argument("--batch", action="store_true")
    ap.add_argument("--batch-log", default=None)
    ap.add_argument("--crash-after", type=int, default=None)
    ap.add_argument("--hang-on", type=int, default=None)
    ap.add_argument("--nan", action="store_true")
    ap.add_argument("--skew", action="store_true")
    ap.add_argument("--too-wide", action="store_true")
    ap.add_argument("--unknown-convention", action="store_true")
    ap.add_argument("--empty", action="store_true")
    ap.add_argument("--refuse", action="store_true")
    ap.add_argument("--http", type=int, default=None, help="serve HTTP on 127.0.0.1:PORT")
    args = ap.parse_args()
    server = Misbehaving(args)
    if args.http is None:
        serve.serve_stdio(server)
    else:
        serve.make_http_server(server, ("127.0.0.1", args.http)).serve_forever()


if __name__ == "__main__":
    main()

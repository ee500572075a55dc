#!/usr/bin/env python3
"""graspbed's reference affordance-model server (numpy only), over JSON lines on stdin/stdout
or over HTTP (`--http PORT`: GET returns the handshake, POST answers one request): a toy model
served by graspbed.serve (python/graspbed/serve.py), with flags that make it misbehave for
graspbed's tests (tests/external.rs).

The protocol is docs/model-protocol.md; graspbed.serve speaks it. Options:
  --binary           announce "binary": true; clouds must then come as "points_b64" /
                     "normals_b64" (base64 of little-endian f32, N x 3) with "n", and scores
                     go back as "scores_b64"
  --batch            announce "batch": true; a request may then be {"id", "batch": [cloud,
                     ...]}, answered {"id", "batch": [{"scores"|"scores_b64"|"error"}, ...]}

The model itself is a toy: the score of a point falls with its distance from the cloud's
highest point for "open"/"pour" instructions, and rises with the distance from the vertical
axis otherwise (handles stick out). Flags make it misbehave, for graspbed's tests:
  --crash-after N    exit, as a crash, on the request after the first N (over HTTP too)
  --hang-on N        never answer request number N (1-based)
  --wrong-length     return one score too few
  --nan              return NaN scores
  --garbage          answer with a line that is not JSON
  --bad-base64       answer "scores_b64" that is not base64
  --fail-on WORD     answer an error for clouds whose instruction contains WORD
"""
import argparse
import importlib.util
import os
import time
from pathlib import Path

import numpy as np


def load_serve():
    """The checkout's graspbed.serve, loaded from its file: it is pure Python, and this works
    before the compiled package is built (importing the package `graspbed` would load its
    extension). With graspbed installed, `from graspbed.serve import ...` is the same."""
    path = Path(__file__).resolve().parent.parent / "python" / "graspbed" / "serve.py"
    spec = importlib.util.spec_from_file_location("graspbed_serve", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


serve = load_serve()


def scores_for(instruction, points):
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return np.zeros(0)
    words = instruction.lower()
    if "open" in words or "pour" in words:
        top = p[np.argmax(p[:, 2])]
        d = np.linalg.norm(p - top, axis=1)
        s = 1.0 - d / max(d.max(), 1e-9)
    else:
        c = p.mean(axis=0)
        r = np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])
        s = r / max(r.max(), 1e-9)
    return np.clip(s, 0.0, 1.0)


def model(args):
    """predict for serve(): one cloud, or lists of clouds with --batch. Requests are counted
    as predict is called once per request either way."""
    served = 0

    def one(points, instruction):
        """One cloud's scores, or the exception refusing it (returned, so that in a batch it
        fails only its own cloud)."""
        if args.fail_on is not None and args.fail_on in instruction:
            return ValueError(f"refusing `{instruction}`")
        s = scores_for(instruction, points)
        if args.wrong_length:
            s = s[:-1]
        if args.nan:
            s = np.full(len(s), np.nan)
        return s

    def predict(points, instruction):
        nonlocal served
        served += 1
        if args.crash_after is not None and served > args.crash_after:
            os._exit(3)  # at once, as a crash: no answer, no orderly shutdown
        if args.hang_on is not None and served == args.hang_on:
            time.sleep(3600)
        if args.batch:
            return [one(p, i) for p, i in zip(points, instruction)]
        s = one(points, instruction)
        if isinstance(s, Exception):
            raise s
        return s

    return predict


class Misbehaving(serve.ModelServer):
    """The protocol with the answers that --garbage and --bad-base64 ask for."""

    def __init__(self, predict, args):
        super().__init__(predict, batch=args.batch, binary=args.binary, name="reference",
                         version="1.0")
        self.args = args

    def scores_entry(self, scores):
        if self.args.bad_base64:
            return {"scores_b64": "this is *not* base64!"}
        return super().scores_entry(scores)

    def encode_answer(self, answer):
        if self.args.garbage:
            return "this is not json"
        return super().encode_answer(answer)


def parser():
    """The command line; other servers (tests/python/fastapi_server.py) take the same flags."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--crash-after", type=int, default=None)
    ap.add_argument("--hang-on", type=int, default=None)
    ap.add_argument("--wrong-length", action="store_true")
    ap.add_argument("--nan", action="store_true")
    ap.add_argument("--garbage", action="store_true")
    ap.add_argument("--bad-base64", action="store_true")
    ap.add_argument("--fail-on", default=None)
    ap.add_argument("--binary", action="store_true", help="announce and use base64 arrays")
    ap.add_argument("--batch", action="store_true", help="announce and answer batch requests")
    ap.add_argument("--http", type=int, default=None, help="serve HTTP on 127.0.0.1:PORT")
    return ap


def server(args):
    """The model server the flags describe; other front ends (FastAPI) answer through it."""
    return Misbehaving(model(args), args)


def main():
    args = parser().parse_args()
    if args.http is None:
        serve.serve_stdio(server(args))
    else:
        serve.make_http_server(server(args), ("127.0.0.1", args.http)).serve_forever()


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""graspbed's reference affordance-model server (numpy only), over JSON lines on stdin/stdout
or over HTTP (`--http PORT`: GET / returns the handshake, POST / answers one request).

Protocol (docs/model-protocol.md): on start, one line {"name", "version", "protocol": 1};
then, per request line {"id", "instruction", "points": [[x, y, z], ...], "normals"?}, one
response line {"id", "scores": [...]} or {"id", "error": "..."}. Optional forms:
  --binary           announce "binary": true; clouds must then come as "points_b64" /
                     "normals_b64" (base64 of little-endian f32, N x 3) with "n", and scores
                     go back as "scores_b64"
  --batch            announce "batch": true; a request may then be {"id", "batch": [cloud,
                     ...]}, answered {"id", "batch": [{"scores"|"scores_b64"|"error"}, ...]}

The model itself is a toy: the score of a point falls with its distance from the cloud's
highest point for "open"/"pour" instructions, and rises with the distance from the vertical
axis otherwise (handles stick out). Flags make it misbehave, for graspbed's tests:
  --crash-after N    exit after answering N requests (over HTTP too)
  --hang-on N        never answer request number N (1-based)
  --wrong-length     return one score too few
  --nan              return NaN scores
  --garbage          answer with a line that is not JSON
  --bad-base64       answer "scores_b64" that is not base64
  --fail-on WORD     answer an error for clouds whose instruction contains WORD
"""
import argparse
import base64
import json
import os
import sys
import time

import numpy as np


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


def array_b64(cloud, key):
    raw = np.frombuffer(base64.b64decode(cloud[key], validate=True), dtype="<f4")
    if raw.size != 3 * cloud["n"]:
        raise ValueError(f"{key} holds {raw.size} floats, not 3 x n = {3 * cloud['n']}")
    return raw.reshape(-1, 3)


def points_of(cloud, args):
    """The cloud's points: base64 little-endian f32 when the handshake announced binary, JSON
    arrays otherwise. The other form is refused, so a client that ignores the handshake is
    caught."""
    if args.binary:
        if "points" in cloud or "normals" in cloud:
            raise ValueError("binary was announced: expected points_b64 / normals_b64")
        if "normals_b64" in cloud:
            array_b64(cloud, "normals_b64")
        return array_b64(cloud, "points_b64")
    if "points_b64" in cloud:
        raise ValueError("binary was not announced: expected points")
    return cloud["points"]


def answer_cloud(cloud, args):
    """One cloud's answer: {"scores"} / {"scores_b64"}, or {"error"} (never an exception)."""
    try:
        if args.fail_on is not None and args.fail_on in cloud["instruction"]:
            raise ValueError(f"refusing `{cloud['instruction']}`")
        s = scores_for(cloud["instruction"], points_of(cloud, args))
    except Exception as e:  # an error response, not a crash
        return {"error": str(e)}
    if args.wrong_length:
        s = s[:-1]
    if args.nan:
        s = np.full(len(s), np.nan)
    if args.bad_base64:
        return {"scores_b64": "this is *not* base64!"}
    if args.binary:
        return {"scores_b64": base64.b64encode(s.astype("<f4").tobytes()).decode("ascii")}
    return {"scores": s.tolist()}


def answer(req, args):
    """The answer to one request line (one cloud, or a batch when announced)."""
    if args.batch and "batch" in req:
        return {"id": req.get("id"), "batch": [answer_cloud(c, args) for c in req["batch"]]}
    return {"id": req.get("id"), **answer_cloud(req, args)}


def handshake(args):
    hello = {"name": "reference", "version": "1.0", "protocol": 1}
    if args.binary:
        hello["binary"] = True
    if args.batch:
        hello["batch"] = True
    return hello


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


def main():
    args = parser().parse_args()
    if args.http is not None:
        return serve_http(args)
    out = sys.stdout
    out.write(json.dumps(handshake(args)) + "\n")
    out.flush()
    served = 0
    for line in sys.stdin:
        if not line.strip():
            continue
        served += 1
        req = json.loads(line)
        if args.hang_on is not None and served == args.hang_on:
            time.sleep(3600)
        if args.garbage:
            out.write("this is not json\n")
        else:
            out.write(json.dumps(answer(req, args), allow_nan=True) + "\n")
        out.flush()
        if args.crash_after is not None and served >= args.crash_after:
            sys.exit(3)


def serve_http(args):
    from http.server import BaseHTTPRequestHandler, HTTPServer

    served = 0

    class Handler(BaseHTTPRequestHandler):
        def reply(self, code, body):
            data = body.encode()
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self):
            self.reply(200, json.dumps(handshake(args)))

        def do_POST(self):
            body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
            if args.garbage:
                return self.reply(200, "this is not json")
            try:
                req = json.loads(body)
            except ValueError:
                return self.reply(400, json.dumps({"error": "bad request"}))
            self.reply(200, json.dumps(answer(req, args), allow_nan=True))
            nonlocal served
            served += 1
            if args.crash_after is not None and served >= args.crash_after:
                os._exit(3)  # at once, as a crash: no orderly shutdown of the server

        def log_message(self, *a):
            pass

    HTTPServer(("127.0.0.1", args.http), Handler).serve_forever()


if __name__ == "__main__":
    main()

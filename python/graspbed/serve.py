"""Serve a Python affordance model or grasp planner to graspbed: the external-model protocol
(docs/model-protocol.md) or the planner protocol (docs/policy-protocol.md) around a function,
over JSON lines on stdin/stdout or over HTTP.

Use it when the model lives in another Python environment than graspbed (another machine, a
GPU box, a conda environment with its own torch): a five-line file is the whole server::

    import numpy as np
    from graspbed.serve import serve

    def predict(points, instruction):          # points: float32 [N, 3], normalised
        return np.clip(points[:, 2] + 0.5, 0, 1)  # one score in [0, 1] per point

    serve(predict)

and graspbed runs it with ``--model "external:python3 model.py"`` (stdio), or, after
``serve(predict, http=8000)``, with ``--model http://127.0.0.1:8000/predict``.

A grasp planner is served the same way with :func:`serve_policy`: ``plan(request) -> answer``
takes the request as a dict with numpy arrays and returns ``{"grasps": [...]}`` (or GraspNet's
``grasp_group``, or Contact-GraspNet's ``pred_grasps_cam``); graspbed runs it with
``--policy "external:python3 planner.py"``.

This module is the one Python implementation of the server side; it needs only numpy and the
standard library (no web framework), and never the compiled graspbed extension, so it works in
an environment where graspbed itself is not installed (copy the file). `ModelServer` is the
protocol without a transport, for putting it on another transport or for testing a client.
"""

from __future__ import annotations

import base64
import binascii
import json
import os
import sys
import threading
import traceback
from typing import Any, Callable, Optional, Union

import numpy as np

#: The protocol version this server speaks (graspbed refuses any other).
PROTOCOL_VERSION = 1


class RequestError(ValueError):
    """A request that does not follow the protocol (answered as an error, never raised out of
    the server)."""


class _Server:
    """What the model and the planner servers share: the handshake from the options they
    announce, and one request's text to one answer's text (``answer`` and
    ``encode_answer`` are each server's own)."""

    def _hello(self, **options: bool) -> dict:
        hello = {"name": self.name, "version": self.version, "protocol": PROTOCOL_VERSION}
        hello.update({k: True for k, on in options.items() if on})
        return hello

    def handshake_text(self) -> str:
        """The handshake as JSON text."""
        return json.dumps(self.handshake())

    def answer_text(self, text: str) -> str:
        """`answer` from request text to answer text (one JSON line without its newline)."""
        try:
            request = json.loads(text)
        except ValueError as e:
            return self.encode_answer({"id": None, "error": f"bad request: not JSON ({e})"})
        return self.encode_answer(self.answer(request))


class ModelServer(_Server):
    """The protocol around a predict function, without a transport: the handshake and the
    answer to one request.

    `serve` runs one over stdio or HTTP; use this class directly to speak the protocol over
    another transport. Its methods `scores_entry` and `encode_answer` are where an answer
    takes its form; a subclass may override them (graspbed's reference server does, to
    misbehave on purpose for graspbed's own tests).

    `predict` is called one call at a time (a lock guards it, as HTTP requests are read and
    answered on several threads), so it needs no locking of its own.
    """

    def __init__(
        self,
        predict: Callable[..., Any],
        batch: bool = False,
        binary: bool = True,
        name: Optional[str] = None,
        version: str = "1",
    ):
        if not callable(predict):
            raise TypeError(f"predict must be callable, not {type(predict).__name__}")
        self.predict = predict
        self.batch = bool(batch)
        self.binary = bool(binary)
        self.name = name or getattr(predict, "__name__", type(predict).__name__)
        self.version = str(version)
        self._lock = threading.Lock()
        self._tracebacks_shown = 0

    def handshake(self) -> dict:
        """The first thing the server says: name, version, protocol and its options."""
        return self._hello(binary=self.binary, batch=self.batch)

    def answer(self, request: Any) -> dict:
        """The answer to one parsed request (a dict): ``{"id", "scores" | "scores_b64" |
        "error"}``, or ``{"id", "batch": [...]}`` for a batch. Never raises: a bad request or
        an exception in predict is an ``error`` answer."""
        if not isinstance(request, dict):
            what = _json_type(request)
            return {"id": None, "error": f"bad request: not a JSON object but {what}"}
        rid = request.get("id")
        if "batch" not in request:
            try:
                cloud = self._cloud(request, "the request")
            except RequestError as e:
                return {"id": rid, "error": f"bad request: {e}"}
            if self.batch:
                result = self._call_batch([cloud])
                result = result if isinstance(result, BaseException) else result[0]
            else:
                result = self._call(*cloud)
            return {"id": rid, **self._entry(result)}
        if not self.batch:
            return {"id": rid, "error": "bad request: a batch, but batch was not announced"}
        clouds = request["batch"]
        if not isinstance(clouds, list):
            what = _json_type(clouds)
            return {"id": rid, "error": f"bad request: `batch` must be a list, not {what}"}
        # A malformed cloud fails only its own entry; predict gets the others, in order.
        entries: list = [None] * len(clouds)
        good = []
        for i, c in enumerate(clouds):
            try:
                good.append((i, self._cloud(c, f"batch[{i}]")))
            except RequestError as e:
                entries[i] = {"error": f"bad request: {e}"}
        if good:
            results = self._call_batch([c for _, c in good])
            if isinstance(results, BaseException):
                # The whole request fails: over the protocol, one top-level `error`.
                return {"id": rid, "error": _describe(results)}
            for (i, _), r in zip(good, results):
                entries[i] = self._entry(r)
        return {"id": rid, "batch": entries}

    def scores_entry(self, scores: np.ndarray) -> dict:
        """One cloud's scores in the announced form: ``scores_b64`` (base64 of little-endian
        f32) when binary, else ``scores`` (a JSON list; non-finite values as null, which
        graspbed reads as NaN and rejects as non-finite: JSON has no NaN)."""
        if self.binary:
            return {"scores_b64": base64.b64encode(scores.astype("<f4").tobytes()).decode("ascii")}
        values = scores.tolist()
        if not np.isfinite(scores).all():
            values = [v if np.isfinite(v) else None for v in values]
        return {"scores": values}

    def encode_answer(self, answer: dict) -> str:
        """The JSON text of an answer."""
        return json.dumps(answer, allow_nan=False)

    # The parts below are the protocol's details.

    def _cloud(self, cloud: Any, where: str):
        """(points float32 [N, 3], instruction) of one cloud of a request, in the form the
        handshake announced: the other form is refused, so a client that ignores the
        handshake is caught rather than silently slow."""
        if not isinstance(cloud, dict):
            raise RequestError(f"{where} must be a JSON object, not {_json_type(cloud)}")
        instruction = cloud.get("instruction")
        if not isinstance(instruction, str):
            raise RequestError(f"{where} has no string `instruction`")
        if self.binary:
            if "points" in cloud or "normals" in cloud:
                raise RequestError(
                    f"{where}: binary was announced: expected points_b64 / normals_b64"
                )
            n = cloud.get("n")
            if not isinstance(n, int) or isinstance(n, bool) or n < 0:
                raise RequestError(f"{where}: binary clouds need a count `n`, got {n!r}")
            if "normals_b64" in cloud:
                _array_b64(cloud, "normals_b64", n, where)  # checked, not passed on
            return _array_b64(cloud, "points_b64", n, where), instruction
        if "points_b64" in cloud:
            raise RequestError(f"{where}: binary was not announced: expected points")
        if "points" not in cloud:
            raise RequestError(f"{where} has no `points`")
        return _array_json(cloud["points"], f"{where}: points"), instruction

    def _call(self, *args):
        """predict(*args), or the exception it raised (logged to stderr; the first one with
        its traceback, the later ones in one line each, so a run of failures stays readable)."""
        with self._lock:
            try:
                return self.predict(*args)
            except Exception as e:  # any exception of the model is that request's error answer
                if self._tracebacks_shown == 0:
                    traceback.print_exc(file=sys.stderr)
                else:
                    print(f"graspbed.serve: predict raised {_describe(e)}", file=sys.stderr)
                self._tracebacks_shown += 1
                return e

    def _call_batch(self, clouds: list):
        """A batch predict's list of results for `clouds`, or the exception failing them all."""
        results = self._call([p for p, _ in clouds], [s for _, s in clouds])
        if isinstance(results, BaseException):
            return results
        return _batch_results(results, len(clouds))

    def _entry(self, result: Any) -> dict:
        """One cloud's answer entry from what predict gave for it."""
        if isinstance(result, BaseException):
            return {"error": _describe(result)}
        try:
            scores = _scores_array(result)
        except (TypeError, ValueError) as e:
            return {"error": f"predict returned {e}"}
        return self.scores_entry(scores)


def _describe(e: BaseException) -> str:
    """An exception as the protocol's error text: its type and message."""
    message = str(e)
    return f"{type(e).__name__}: {message}" if message else type(e).__name__


def _json_type(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", type(None): "null"}.get(
        type(value), type(value).__name__
    )


def _f32_b64(text: Any, key: str, where: str) -> np.ndarray:
    """A flat float32 array from standard padded base64 of little-endian f32."""
    if not isinstance(text, str):
        raise RequestError(f"{where} has no string `{key}`")
    try:
        raw = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError) as e:
        raise RequestError(f"{where}: `{key}` is not base64: {e}") from None
    if len(raw) % 4:
        raise RequestError(f"{where}: `{key}` holds {len(raw)} bytes, not a whole number of f32")
    # frombuffer views the read-only bytes: copy, so that the caller gets an array it may change.
    return np.frombuffer(raw, dtype="<f4").astype(np.float32)


def _array_b64(cloud: dict, key: str, n: int, where: str) -> np.ndarray:
    """An N x 3 float32 array from standard padded base64 of little-endian f32."""
    flat = _f32_b64(cloud.get(key), key, where)
    if len(flat) != 3 * n:
        raise RequestError(
            f"{where}: `{key}` holds {4 * len(flat)} bytes, not 3 x n x 4 = {12 * n}")
    return flat.reshape(n, 3)


def _array_json(value: Any, where: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise RequestError(f"{where} is not a list of [x, y, z]: {e}") from None
    if arr.size == 0:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise RequestError(f"{where} has shape {arr.shape}, not [N, 3]")
    return arr


def _scores_array(result: Any) -> np.ndarray:
    """predict's answer for one cloud as a 1-D float array. Its length and range are checked
    by graspbed, which names the error precisely (wrong length, non-finite, out of range)."""
    if hasattr(result, "detach") and hasattr(result, "cpu"):
        result = result.detach().cpu()  # a torch tensor, maybe on a GPU or needing grad
    try:
        scores = np.asarray(result, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{type(result).__name__}, not scores: {e}") from None
    if scores.ndim != 1:
        raise ValueError(f"an array of shape {scores.shape}, not one score per point [N]")
    return scores


def _batch_results(results: Any, count: int):
    """A batch predict's list of results, or the exception failing the whole batch."""
    if hasattr(results, "detach") and hasattr(results, "cpu"):
        results = results.detach().cpu()
    if isinstance(results, np.ndarray) and results.ndim == 2:
        results = list(results)  # one [B, N] array: a row per cloud
    try:
        results = list(results)
    except TypeError:
        return TypeError(f"a batch predict must return a list, not {type(results).__name__}")
    if len(results) != count:
        return ValueError(f"a batch predict returned {len(results)} results for {count} clouds")
    return results


def _protocol_stdout():
    """A text stream on the process's standard output for the protocol alone.

    The protocol owns stdout: a stray print() in predict, or a library's C code writing to
    file descriptor 1, would corrupt it. So the real stdout is duplicated for the protocol and
    descriptor 1 is pointed at stderr, where such output is harmless. Returns (stream,
    restore) with restore() undoing it; without real descriptors (an embedded interpreter), the
    stream is sys.stdout as it is.
    """
    try:
        fd = sys.stdout.fileno()
        err = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        return sys.stdout, lambda: None
    sys.stdout.flush()
    protocol_fd = os.dup(fd)
    os.dup2(err, fd)
    stream = os.fdopen(protocol_fd, "w", encoding="utf-8", newline="\n")

    def restore():
        stream.flush()
        sys.stdout.flush()
        os.dup2(protocol_fd, fd)
        stream.close()

    return stream, restore


def serve_stdio(server: ModelServer, stdin=None, stdout=None) -> None:
    """Speaks the protocol as JSON lines: the handshake, then one answer line per request line,
    until stdin closes. Without streams, on the process's stdin/stdout (guarded, as
    `_protocol_stdout` says)."""
    restore = lambda: None  # noqa: E731
    if stdout is None:
        stdout, restore = _protocol_stdout()
    stdin = sys.stdin if stdin is None else stdin
    try:
        stdout.write(server.handshake_text() + "\n")
        stdout.flush()
        for line in stdin:
            if not line.strip():
                continue
            stdout.write(server.answer_text(line) + "\n")
            stdout.flush()
    finally:
        restore()


def parse_address(http: Union[int, str]) -> tuple:
    """(host, port) from ``PORT`` (loopback) or ``"HOST:PORT"``."""
    if isinstance(http, bool):
        raise TypeError("http must be a port or \"host:port\", not a bool")
    if isinstance(http, int):
        host, port = "127.0.0.1", http
    elif isinstance(http, str):
        host, _, port_text = http.rpartition(":")
        host = host or "127.0.0.1"
        try:
            port = int(port_text)
        except ValueError:
            raise ValueError(f"http={http!r}: expected PORT or \"HOST:PORT\"") from None
    else:
        raise TypeError(f"http must be a port or \"host:port\", not {type(http).__name__}")
    if not 0 <= port <= 65535:
        raise ValueError(f"http={http!r}: port {port} is not in 0..65535")
    return host, port


def make_http_server(server: ModelServer, address: tuple):
    """A `ThreadingHTTPServer` on (host, port) speaking the protocol at any path: GET returns
    the handshake, POST answers one request. Port 0 picks a free port (see `server_address`)."""
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    class Handler(BaseHTTPRequestHandler):
        # HTTP/1.1, so that clients may keep a connection open between requests.
        protocol_version = "HTTP/1.1"

        def reply(self, code: int, text: str):
            data = text.encode("utf-8")
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self):
            self.reply(200, server.handshake_text())

        def do_POST(self):
            length = self.headers.get("Content-Length")
            if length is None or not length.isdigit():
                self.close_connection = True
                return self.reply(411, json.dumps({"error": "a POST needs a Content-Length"}))
            body = self.rfile.read(int(length))
            try:
                request = json.loads(body)
            except ValueError as e:
                return self.reply(400, json.dumps({"error": f"bad request: not JSON ({e})"}))
            self.reply(200, server.encode_answer(server.answer(request)))

        def log_request(self, code="-", size="-"):
            pass  # one line per request would drown the model's own output

    httpd = ThreadingHTTPServer(address, Handler)
    httpd.daemon_threads = True
    return httpd


#: The request's arrays of points, as (N, 3) float32 arrays for a planner.
_POINT_ARRAYS = ("points", "normals", "obstacles")


def decode_policy_request(request: dict) -> dict:
    """A planner's request (docs/policy-protocol.md) with its arrays as numpy arrays, whether
    they came as JSON lists or as base64 (``*_b64``): ``points``, ``normals`` and
    ``obstacles`` (N, 3) float32, ``scores`` (N,) float32, ``instance_ids`` (N,) int64, and
    for each camera ``K`` (3, 3) and ``pose`` (4, 4) float64 and ``depth`` (H, W) float32."""
    out = dict(request)
    for key in _POINT_ARRAYS + ("scores",):
        shape = (-1,) if key == "scores" else (-1, 3)
        if key + "_b64" in out:
            out[key] = _f32_b64(out.pop(key + "_b64"), key + "_b64", "the request").reshape(shape)
        elif key in out:
            out[key] = np.asarray(out[key], dtype=np.float32).reshape(shape)
    if "instance_ids" in out:
        out["instance_ids"] = np.asarray(out["instance_ids"], dtype=np.int64)
    cameras = []
    for camera in out.get("cameras", []):
        c = dict(camera)
        c["K"] = np.asarray(c["K"], dtype=np.float64)
        c["pose"] = np.asarray(c["pose"], dtype=np.float64)
        if "depth_b64" in c:
            flat = _f32_b64(c.pop("depth_b64"), "depth_b64", f"camera `{c.get('name')}`")
            c["depth"] = flat.reshape(c["height"], c["width"])
        elif "depth" in c:
            c["depth"] = np.asarray(c["depth"], dtype=np.float32)
        cameras.append(c)
    out["cameras"] = cameras
    return out


def _plain(value):
    """numpy arrays and scalars (and torch tensors) as JSON values."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "detach") and hasattr(value, "cpu"):
        return value.detach().cpu().numpy().tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def encode_policy_answer(answer: dict) -> str:
    """A planner's answer as JSON text: numpy arrays and scalars become lists and numbers; a
    NaN is refused here (JSON has none) rather than written as invalid JSON."""
    return json.dumps(answer, default=_plain, allow_nan=False)


class PlannerServer(_Server):
    """The planner protocol (docs/policy-protocol.md) around ``plan(request) -> answer``,
    without a transport; :func:`serve_policy` runs one over stdio or HTTP. ``plan`` gets the
    request decoded by :func:`decode_policy_request` and returns the answer without its
    ``id`` (``{"grasps": [...]}``, ``{"grasp_group": ...}``, ``{"pred_grasps_cam": ...}``);
    an exception is that request's ``error``, which graspbed records as ``PlannerError``.
    Calls are one at a time (HTTP requests arrive on several threads)."""

    def __init__(self, plan: Callable[[Any], Any], binary: bool = True, depth: bool = False,
                 name: Optional[str] = None, version: str = "1", batch: bool = False):
        if not callable(plan):
            raise TypeError(f"plan must be callable, not {type(plan).__name__}")
        self.plan = plan
        self.binary = bool(binary)
        self.depth = bool(depth)
        self.batch = bool(batch)
        self.name = name or getattr(plan, "__name__", type(plan).__name__)
        self.version = str(version)
        self._lock = threading.Lock()

    def handshake(self) -> dict:
        """The first thing the server says: name, version, protocol and its options."""
        return self._hello(binary=self.binary, depth=self.depth, batch=self.batch)

    def answer(self, request: Any) -> dict:
        """The answer to one parsed request; never raises."""
        if not isinstance(request, dict):
            return {"id": None, "error": f"bad request: not a JSON object but {_json_type(request)}"}
        rid = request.get("id")
        if "batch" in request:
            return {"id": rid, **self._answer_batch(request["batch"])}
        try:
            decoded = decode_policy_request(request)
            with self._lock:
                answer = self.plan([decoded])[0] if self.batch else self.plan(decoded)
            if not isinstance(answer, dict):
                raise TypeError(f"plan returned {type(answer).__name__}, not a dict")
        except Exception as e:  # noqa: BLE001 - any failure is this request's error
            return {"id": rid, "error": _describe(e)}
        return {**answer, "id": rid}

    def _answer_batch(self, requests: Any) -> dict:
        """``{"batch": [answer, ...]}`` for a batch of requests: ``plan`` gets the list and
        returns one answer per request (an exception *returned* in place of one fails only
        that request; one raised fails them all)."""
        if not self.batch:
            return {"error": "bad request: a batch, but batch was not announced"}
        if not isinstance(requests, list):
            return {"error": f"bad request: `batch` must be a list, not {_json_type(requests)}"}
        try:
            decoded = [decode_policy_request(r) for r in requests]
            with self._lock:
                answers = list(self.plan(decoded))
            if len(answers) != len(decoded):
                raise ValueError(f"plan returned {len(answers)} answers for {len(decoded)} requests")
        except Exception as e:  # noqa: BLE001 - the whole batch fails
            return {"error": _describe(e)}
        out = []
        for a in answers:
            if isinstance(a, BaseException):
                out.append({"error": _describe(a)})
            elif isinstance(a, dict):
                out.append(a)
            else:
                out.append({"error": f"plan returned {type(a).__name__}, not a dict"})
        return {"batch": out}

    def encode_answer(self, answer: dict) -> str:
        """The JSON text of an answer; one that is not JSON (a NaN, an object json cannot
        write) becomes that request's error."""
        try:
            return encode_policy_answer(answer)
        except (TypeError, ValueError) as e:
            return json.dumps({"id": answer.get("id"), "error": f"the answer is not JSON: {e}"})


def serve_policy(
    plan: Callable[[dict], dict],
    http: Union[int, str, None] = None,
    *,
    binary: bool = True,
    depth: bool = False,
    batch: bool = False,
    name: Optional[str] = None,
    version: str = "1",
) -> None:
    """Serves a grasp planner to graspbed until stdin closes (stdio) or Ctrl-C (HTTP):
    ``--policy "external:python3 planner.py"`` or, with ``http=PORT``,
    ``--policy http://127.0.0.1:PORT/plan``. ``depth=True`` asks for each camera's depth
    image; ``batch=True`` has graspbed send the observations of trials running at the same
    time together, and ``plan`` then takes a list of requests and returns a list of answers.
    See :class:`PlannerServer` for what ``plan`` gets and returns."""
    server = PlannerServer(plan, binary=binary, depth=depth, name=name, version=version,
                           batch=batch)
    _run(server, http, "plan")


def serve(
    predict: Callable[..., Any],
    batch: bool = False,
    binary: bool = True,
    http: Union[int, str, None] = None,
    *,
    name: Optional[str] = None,
    version: str = "1",
) -> None:
    """Serves `predict` to graspbed until stdin closes (stdio) or Ctrl-C (HTTP).

    - ``predict(points, instruction)``: points a float32 [N, 3] array (the cloud normalised as
      the benchmark does), instruction a str; returns N scores in [0, 1] (a list, a numpy
      array or a torch tensor). An exception becomes that request's error answer,
      ``"TypeName: message"``, which graspbed records as the trial's ModelError; the server
      keeps serving.
    - ``batch=True``: graspbed may send several clouds in one request, and predict takes
      lists, ``predict(list_of_points, list_of_instructions) -> list`` of one result per
      cloud (or a [B, N] array). An exception raised fails the whole request; an exception
      *returned* in place of a cloud's scores fails only that cloud.
    - ``binary=True`` (the default) announces base64 arrays, much faster than JSON lists.
    - ``http=None`` speaks JSON lines on stdin/stdout (``--model "external:python3
      model.py"``); ``http=PORT`` serves HTTP on 127.0.0.1:PORT, ``http="HOST:PORT"`` on that
      address (``--model http://HOST:PORT/predict``; any path works). Port 0 picks a free
      port. The URL is printed on stderr.
    - ``name`` and ``version`` are what graspbed's reports call the model (name defaults to
      predict's ``__name__``).

    On stdio the protocol owns stdout, so anything else written there (print() in predict)
    goes to stderr instead.
    """
    _run(ModelServer(predict, batch=batch, binary=binary, name=name, version=version), http,
         "predict")


def _run(server, http, path: str) -> None:
    """Runs a model or planner server over stdio, or over HTTP with its URL on stderr."""
    try:
        if http is None:
            serve_stdio(server)
            return
        httpd = make_http_server(server, parse_address(http))
        host, port = httpd.server_address[:2]
        print(
            f"graspbed.serve: `{server.name}` on http://{host}:{port}/{path} "
            "(GET: the handshake, POST: requests)",
            file=sys.stderr,
            flush=True,
        )
        try:
            httpd.serve_forever()
        finally:
            httpd.server_close()
    except KeyboardInterrupt:
        pass  # Ctrl-C is how a server is stopped, not an error


class _CallableModule(type(sys)):
    """``graspbed.serve(predict, ...)`` calls :func:`serve`, while ``graspbed.serve.ModelServer``
    and ``from graspbed.serve import serve`` keep working: the module itself is callable."""

    def __call__(self, *args, **kwargs):
        return serve(*args, **kwargs)


# Loaded from its file without being registered (examples/reference_server.py does that), the
# module is not in sys.modules and stays a plain module.
_module = sys.modules.get(__name__)
if _module is not None and type(_module) is type(sys):
    _module.__class__ = _CallableModule

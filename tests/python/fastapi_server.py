#!/usr/bin/env python3
"""graspbed's reference model served as people serve models: FastAPI on uvicorn, for
tests/http_models.rs. The answers are examples/reference_server.py's (imported, with its
flags: --binary, --batch, --fail-on, --wrong-length, ...); this file adds the web side:

  --token TOKEN   answer 401 unless the request carries `Authorization: Bearer TOKEN`
  --chunked       stream every answer (FastAPI StreamingResponse: `Transfer-Encoding: chunked`,
                  in pieces of 64 bytes)
  --tls DIR       serve https with a certificate for 127.0.0.1 issued by a fresh private CA
                  (trustme); DIR/ca.pem is that CA, for GRASPBED_CA_FILE

It listens on a free loopback port and prints the port number as its first line of stdout
once the socket listens (requests made from then on wait in the backlog until uvicorn has
started), so the test needs no port guessing and no polling.
"""
import json
import os
import socket
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
import reference_server  # noqa: E402  (the protocol and the toy model)

import uvicorn  # noqa: E402
from fastapi import FastAPI, Request  # noqa: E402
from fastapi.responses import JSONResponse, Response, StreamingResponse  # noqa: E402

ap = reference_server.parser()
ap.add_argument("--token", default=None)
ap.add_argument("--chunked", action="store_true")
ap.add_argument("--tls", default=None, metavar="DIR")
args = ap.parse_args()
model = reference_server.server(args)

app = FastAPI()


def reply(obj):
    text = json.dumps(obj, allow_nan=True)
    if not args.chunked:
        return Response(text, media_type="application/json")
    pieces = (text[i : i + 64] for i in range(0, len(text), 64))
    return StreamingResponse(pieces, media_type="application/json")


def refused(request):
    """A 401 answer when a token is wanted and the request lacks it, else None."""
    if args.token is None or request.headers.get("authorization") == f"Bearer {args.token}":
        return None
    return JSONResponse(
        {"detail": "missing or wrong bearer token"},
        status_code=401,
        headers={"WWW-Authenticate": "Bearer"},
    )


@app.get("/{path:path}")
async def handshake(request: Request):
    return refused(request) or reply(model.handshake())


@app.post("/{path:path}")
async def predict(request: Request):
    return refused(request) or reply(model.answer(await request.json()))


def main():
    tls = {}
    if args.tls is not None:
        import trustme

        ca = trustme.CA()
        ca.cert_pem.write_to_path(os.path.join(args.tls, "ca.pem"))
        server_pem = os.path.join(args.tls, "server.pem")
        ca.issue_cert("127.0.0.1", "localhost").private_key_and_cert_chain_pem.write_to_path(
            server_pem
        )
        tls = {"ssl_certfile": server_pem}
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    sock.listen(64)
    print(sock.getsockname()[1], flush=True)
    config = uvicorn.Config(app, log_level="warning", access_log=False, **tls)
    uvicorn.Server(config).run(sockets=[sock])


if __name__ == "__main__":
    main()

"""The Python side of a callable planner (``policy=f``): the request of
docs/policy-protocol.md decoded as a planner served by :func:`graspbed.serve.serve_policy`
gets it, and the answer back as JSON text for graspbed to read as it reads an external
planner's."""
import json

from .serve import decode_policy_request, encode_policy_answer


def call(f, request_text):
    answer = f(decode_policy_request(json.loads(request_text)))
    if not isinstance(answer, dict):
        raise TypeError(
            f"a planner returns a dict (docs/policy-protocol.md), not {type(answer).__name__}")
    return encode_policy_answer(answer)

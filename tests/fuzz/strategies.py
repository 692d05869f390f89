"""Hypothesis strategies for hostile client payloads: valid messages with one or more fields mutated
(wrong types, NaN/inf, huge numbers, long strings, unknown keys, path-like ids, deep nesting, a field
dropped), and raw bytes. Payloads are ``bytes`` ready to send: JSON is written with ``allow_nan`` so
``NaN``/``Infinity`` tokens reach the peer as a hostile client would send them."""

from __future__ import annotations

import json
from typing import Any

from hypothesis import strategies as st

DEEP_NESTING = (33, 40, 200, 5000)  # just over MAX_JSON_DEPTH, and far beyond

PATH_LIKE = st.sampled_from([".", "..", "../x", "../../etc/passwd", "/etc/passwd", "a/b", "~", "-", "---",
                             "x\x00y", "con", ".hidden", "a..b", " ", "", "*", "**", "$", "#"])


class Nested:
    """A value nested ``depth`` deep, spliced into the payload by :func:`encode` (json.dumps would recurse)."""

    def __init__(self, depth: int):
        self.depth = depth

    def __repr__(self) -> str:
        return f"Nested({self.depth})"

    def json(self) -> str:
        return '{"k": [' * (self.depth // 2) + "0" + "]}" * (self.depth // 2)


HOSTILE_SCALARS = st.one_of(
    st.none(), st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([2**63, -(2**63) - 1, 2**64, 10**400 // 10**300]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 5e-324, -0.0]),
    st.text(max_size=20), st.text(min_size=1000, max_size=3000), st.just(300_000).map(lambda n: "x" * n),
    PATH_LIKE, st.sampled_from(["0.15", "1", "true", "null", "NaN", "1e999"]),
)

HOSTILE_VALUES = st.one_of(
    HOSTILE_SCALARS,
    st.lists(HOSTILE_SCALARS, max_size=4),
    st.dictionaries(st.text(max_size=8), HOSTILE_SCALARS, max_size=3),
    st.sampled_from(DEEP_NESTING).map(Nested),
    st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=2, max_size=2), min_size=0,
             max_size=50),
)


def _paths(obj: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (dict keys, list indices) into ``obj``, the root excluded."""
    out: list[tuple] = []
    children = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for key, child in children:
        out.append((*prefix, key))
        out.extend(_paths(child, (*prefix, key)))
    return out


def _apply(obj: Any, path: tuple, action: str, value: Any, unknown_key: str) -> Any:
    """A copy of ``obj`` with the node at ``path`` replaced, dropped or given an unknown key."""
    if not path:
        if action == "unknown" and isinstance(obj, dict):
            return {**obj, unknown_key: value}
        return value
    head, rest = path[0], path[1:]
    if isinstance(obj, dict):
        copy = dict(obj)
        if not rest and action == "drop":
            copy.pop(head, None)
        else:
            copy[head] = _apply(obj[head], rest, action, value, unknown_key)
        return copy
    copy = list(obj)
    if not rest and action == "drop":
        copy.pop(head)
    else:
        copy[head] = _apply(obj[head], rest, action, value, unknown_key)
    return copy


@st.composite
def mutated(draw, base: dict, max_mutations: int = 3) -> dict:
    """``base`` (a valid message) with 1..``max_mutations`` mutations (mostly one, so the rest of the
    message stays valid and the peer's deeper checks run): a field replaced by a hostile value, dropped,
    or an unknown key added at any level (whole-payload replacements are :data:`RAW_BYTES`' job)."""
    obj: Any = base
    count = draw(st.sampled_from([1, 1, 1, 2, max_mutations]))
    for _ in range(count):
        paths = _paths(obj) if isinstance(obj, dict | list) else []
        action = draw(st.sampled_from(["replace", "replace", "drop", "unknown"]))
        if not paths:
            action = "unknown"
        path = () if action == "unknown" and draw(st.booleans()) or not paths else draw(st.sampled_from(paths))
        value = draw(HOSTILE_VALUES)
        unknown_key = draw(st.sampled_from(["extra", "__proto__", "schema ", "Schema", "x" * 200, ""]))
        obj = _apply(obj, path, action, value, unknown_key)
    return obj


def encode(obj: Any) -> bytes:
    deep: list[Nested] = []

    def placeholder(value: Any) -> str:
        if not isinstance(value, Nested):
            raise TypeError(type(value).__name__)
        deep.append(value)
        return f"@@nested{len(deep) - 1}@@"

    text = json.dumps(obj, allow_nan=True, default=placeholder)
    for i, value in enumerate(deep):
        text = text.replace(f'"@@nested{i}@@"', value.json(), 1)
    return text.encode()


RAW_BYTES = st.one_of(
    st.binary(max_size=64),
    st.sampled_from([b"", b"{", b"}", b"[]", b"null", b"1", b'"x"', b"{}", b'{"schema": 1', b"\xff\xfe",
                     b'{"schema": 1, "schema": 2}', b'{"schema": NaN}', b'{"schema": 1e999}']),
    st.sampled_from([(b"[", 100_000), (b'{"a":', 50_000), (b"\x00", 300_000), (b"\\", 5000)]).map(
        lambda run: run[0] * run[1]),
    st.text(max_size=64).map(str.encode),
)


def payloads(base: dict) -> st.SearchStrategy[bytes]:
    """Mostly structured mutations of ``base``, some raw bytes."""
    return st.one_of(mutated(base).map(encode), mutated(base).map(encode), mutated(base).map(encode), RAW_BYTES)

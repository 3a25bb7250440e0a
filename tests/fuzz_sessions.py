"""The session fuzzer of test_fuzz_sessions.py; also a script: ``python tests/fuzz_sessions.py N M SEED``.

Two kinds of hostile sessions, each loaded (``decode_session``), folded
(``Session.from_doc``) and, when it has strands, exported to OBJ in memory:

* **byte mutations** of a small valid session: flips, random bytes, cuts,
  duplicated and deleted slices, inserted junk (the hashes catch almost
  all; the rest must still end well);
* **semantic mutations with recomputed hashes**: a value somewhere in the
  params or outputs replaced by another type, a huge or negative number,
  NaN, an empty or wrong-shape array, a missing key; saved with
  ``encode_session`` so the hashes are right and only the meaning is hostile.

Every outcome must be success, a :class:`SessionFileError` or an
:class:`OperationError`, with a one-line message that names the file (for
session errors) and holds no empty parentheses. Prints one JSON line of
counts: ``{"bytes": {...}, "semantic": {...}, "bad": [...]}``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NAME = "fuzz.hairsession"


def base_document() -> dict:
    sketch = json.loads((ROOT / "samples" / "sketches" / "front_long_wavy.json").read_text())
    sketch["strokes"] = [s[:6] for s in sketch["strokes"][:3]]
    sketch["mask"] = [m[:8] for m in sketch["mask"][:1]]
    rng = np.random.default_rng(0)
    n, k = 6, 5
    pts = (np.array([0.0, 1.75, 0.05]) + rng.normal(0, 0.03, (n * k, 3))).astype(np.float32)
    outputs = {
        "orientation": rng.uniform(-1, 1, (2, 4, 4)).astype(np.float32),
        "field": rng.uniform(-1, 1, (3, 2, 2, 2)).astype(np.float32),
        "field_view": {"yaw": 0.0, "pitch": 0.0, "roll": 0.0},
        "points": pts,
        "offsets": np.arange(0, n * k + 1, k, dtype=np.int64),
        "colors": rng.uniform(0, 1, (n, 3)).astype(np.float32),
        "widths": np.full(n, 1e-4, np.float32),
        "timings": {"s2o": 0.1},
    }
    ops = [
        {"kind": "view", "params": {"yaw": 30.0, "pitch": 0.0, "roll": 0.0}, "outputs": {}},
        {"kind": "sketch", "params": {"sketch": sketch}, "outputs": {}},
        {"kind": "build", "params": {"roots": 30, "seed": 1}, "outputs": outputs},
        {"kind": "clear", "params": {}, "outputs": {}},
    ]
    return {"meta": {"app": "fuzz", "note": "x" * 20}, "cursor": 3, "operations": ops}


def _mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 4))):
        how = int(rng.integers(6))
        i = int(rng.integers(len(b))) if b else 0
        if how == 0 and b:
            b[i] ^= 1 << int(rng.integers(8))
        elif how == 1 and b:
            b[i] = int(rng.integers(256))
        elif how == 2:
            b = b[:i]
        elif how == 3:
            j = min(len(b), i + int(rng.integers(1, 64)))
            b[i:i] = b[i:j]
        elif how == 4:
            del b[i : i + int(rng.integers(1, 64))]
        else:
            b[i:i] = bytes(rng.integers(0, 256, int(rng.integers(1, 16)), dtype=np.uint8))
    return bytes(b)


_WEIRD = (
    None,
    True,
    -1,
    0,
    2**62,
    -(2**62),
    1e308,
    float("nan"),
    float("inf"),
    "",
    "x" * 50,
    [],
    [1, 2],
    {},
    {"a": 1},
    b"\x00\x01",
    np.zeros(0, np.float32),
    np.zeros((2, 2), np.float64),
    np.full((3, 3), np.nan, np.float32),
    np.arange(5, dtype=np.int32),
    np.zeros((1, 1, 1, 1, 1), np.uint8),
    np.array([True, False]),
)


def _paths(x, prefix=()):
    """Every (path) to a value inside dicts and lists of ``x``."""
    yield prefix
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(x, list):
        for i, v in enumerate(x[:4]):
            yield from _paths(v, (*prefix, i))


def _mutate_doc(doc: dict, rng: np.random.Generator) -> dict:
    import copy

    d = copy.deepcopy(doc)
    ops = d["operations"]
    for _ in range(int(rng.integers(1, 3))):
        op = ops[int(rng.integers(len(ops)))]
        how = int(rng.integers(10))
        if how == 0:
            op["kind"] = str(rng.choice(["view", "sketch", "build", "edit", "clear", "nope", "__init__"]))
            continue
        paths = [p for p in _paths(op) if p and p[0] in ("params", "outputs")]
        path = paths[int(rng.integers(len(paths)))]
        parent = op
        for key in path[:-1]:
            parent = parent[key]
        if how == 1 and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = _WEIRD[int(rng.integers(len(_WEIRD)))]
    if rng.integers(4) == 0:
        d["cursor"] = int(rng.integers(len(ops) + 1))
    return d


def _attempt(data: bytes) -> str:
    """'ok' or the documented error's class name; raises anything else."""
    from hairsketch.session.fileformat import SessionFileError, decode_session
    from hairsketch.session.operations import OperationError
    from hairsketch.session.session import Session
    from hairsketch.strands.formats.obj import encode_obj

    try:
        doc = decode_session(data, NAME)
        s = Session.from_doc(doc)
        strands = s.state.strands
        if strands is not None:
            encode_obj(strands)
        return "ok"
    except (SessionFileError, OperationError) as e:
        msg = str(e)
        if "\n" in msg or "()" in msg:
            raise AssertionError(f"unclear message: {msg!r}") from None
        if isinstance(e, SessionFileError) and not msg.startswith(NAME):
            raise AssertionError(f"message does not name the file: {msg!r}") from None
        return type(e).__name__


def run(n_bytes: int, n_semantic: int, seed: int = 0) -> dict:
    from hairsketch.session.fileformat import SessionFileError, encode_session

    doc = base_document()
    base = encode_session(doc, source=NAME)
    rng = np.random.default_rng(seed)
    counts: dict = {"bytes": {}, "semantic": {}, "bad": []}
    assert _attempt(base) == "ok"
    for i in range(n_bytes):
        data = _mutate_bytes(base, rng)
        try:
            out = _attempt(data)
        except Exception as e:  # noqa: BLE001 - every other outcome is a finding
            out = "BAD"
            counts["bad"].append(f"bytes #{i}: {type(e).__name__}: {e}"[:300])
        counts["bytes"][out] = counts["bytes"].get(out, 0) + 1
    for i in range(n_semantic):
        mutated = _mutate_doc(doc, rng)
        try:
            data = encode_session(mutated, source=NAME)
        except SessionFileError:
            counts["semantic"]["unwritable"] = counts["semantic"].get("unwritable", 0) + 1
            continue
        try:
            out = _attempt(data)
        except Exception as e:  # noqa: BLE001
            out = "BAD"
            counts["bad"].append(f"semantic #{i}: {type(e).__name__}: {e}"[:300])
        counts["semantic"][out] = counts["semantic"].get(out, 0) + 1
    return counts


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    n, m, seed = (int(a) for a in (sys.argv[1:4] + ["300", "100", "0"][len(sys.argv) - 1 :]))
    print("FUZZ" + json.dumps(run(n, m, seed)))

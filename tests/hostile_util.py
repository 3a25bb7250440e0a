"""Helpers of the hostile-input tests: a child Python under an address-space limit, crafted files."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import msgpack
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GIB = 2**30

_PRELUDE = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
"""


def run_limited(code: str, *, limit: int = GIB, timeout: float = 120, env: dict | None = None, cwd=None):
    """Run ``code`` in a fresh Python whose address space is limited to ``limit`` bytes."""
    full = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        **(env or {}),
    }
    full.pop("HAIRSKETCH_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-c", _PRELUDE.format(limit=limit) + code],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=full,
        cwd=cwd,
    )


def run_cli(*args, limit: int = GIB, timeout: float = 120, env: dict | None = None, cwd=None):
    """``hairsketch ARGS`` in a child under the address-space limit."""
    code = f"from hairsketch.cli import main; sys.exit(main({[str(a) for a in args]!r}))"
    return run_limited(code, limit=limit, timeout=timeout, env=env, cwd=cwd)


_MANY = """
import contextlib, io, json
from hairsketch.cli import main
out = []
for args in {calls!r}:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(args)
        except BaseException as e:  # a traceback would have escaped main
            code = -1
            err.write("Traceback: " + repr(e))
    out.append((code, err.getvalue()))
print("RESULTS" + json.dumps(out))
"""


def run_cli_many(calls, *, limit: int = GIB, timeout: float = 300, env: dict | None = None):
    """Several ``hairsketch`` calls in one child under the limit: [CompletedProcess-like] per call."""
    import json
    import types

    calls = [[str(a) for a in c] for c in calls]
    res = run_limited(_MANY.format(calls=calls), limit=limit, timeout=timeout, env=env)
    assert "RESULTS" in res.stdout, (res.returncode, res.stderr[-4000:])
    results = json.loads(res.stdout.split("RESULTS", 1)[1])
    return [types.SimpleNamespace(returncode=c, stderr=e, stdout="") for c, e in results]


def assert_one_line_error(res, *words, code: int = 2) -> str:
    """The child exited with ``code`` and printed one error line holding every word; no traceback."""
    err = res.stderr.strip()
    assert res.returncode == code, (res.returncode, res.stdout[-2000:], err[-4000:])
    assert "Traceback" not in err, err[-4000:]
    lines = [ln for ln in err.splitlines() if ": error: " in ln]
    assert len(lines) == 1, err[-4000:]
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# -- crafted sessions (bytes by hand: hashes need not match, a size check must come first) ----------
def ext_array(shape, dtype: str, data: bytes, codec: int = 1) -> msgpack.ExtType:
    """An EXT_NDARRAY value declaring ``shape`` and ``dtype`` with ``data`` (codec 1: zlib)."""
    codes = {"|b1": 1, "|u1": 2, "<i4": 3, "<i8": 4, "<f2": 5, "<f4": 6, "<f8": 7}
    head = struct.pack(f"<BBB5x{len(shape)}Q", codec, codes[dtype], len(shape), *shape)
    return msgpack.ExtType(1, head + data)


def zlib_zeros(n: int, chunk: int = 1 << 24) -> bytes:
    """A zlib stream of ``n`` zero bytes, made without holding them."""
    z = zlib.compressobj(1)
    out, block = [], bytes(min(n, chunk))
    left = n
    while left:
        k = min(left, chunk)
        out.append(z.compress(block[:k]))
        left -= k
    out.append(z.flush())
    return b"".join(out)


def raw_session(body: dict, body_bytes: bytes | None = None) -> bytes:
    """MAGIC, the v1 header, then ``body`` packed (or ``body_bytes`` as they are)."""
    header = msgpack.packb({"format": "hairsketch.session", "version": 1})
    return b"HAIRSESS" + header + (body_bytes if body_bytes is not None else msgpack.packb(body))


def build_op(points, offsets, colors=None, widths=None, **extra) -> dict:
    """A ``build`` operation whose outputs hold these strands (small field and maps)."""
    s = len(offsets) - 1
    colors = np.full((s, 3), 0.1, np.float32) if colors is None else colors
    widths = np.full(s, 1e-4, np.float32) if widths is None else widths
    outputs = {
        "orientation": np.zeros((2, 4, 4), np.float32),
        "field": np.zeros((3, 2, 2, 2), np.float32),
        "field_view": {"yaw": 0.0, "pitch": 0.0, "roll": 0.0},
        "points": np.asarray(points, np.float32),
        "offsets": np.asarray(offsets, np.int64),
        "colors": np.asarray(colors, np.float32),
        "widths": np.asarray(widths, np.float32),
        "timings": {},
    }
    outputs.update(extra)
    return {"kind": "build", "params": {"roots": 10, "seed": 0}, "outputs": outputs}


def doc_of(*ops, cursor=None) -> dict:
    return {"meta": {}, "cursor": len(ops) if cursor is None else cursor, "operations": list(ops)}


def small_strands(n: int = 3, k: int = 4, seed: int = 0):
    """(points, offsets) of ``n`` strands of ``k`` vertices hanging from the scalp top."""
    rng = np.random.default_rng(seed)
    roots = np.array([0.0, 1.75, 0.0]) + rng.normal(0, 0.02, (n, 3))
    t = np.linspace(0, 0.1, k)
    pts = roots[:, None, :] + t[None, :, None] * np.array([0.0, -1.0, 0.2])
    return pts.reshape(-1, 3).astype(np.float32), np.arange(0, n * k + 1, k)


def mat5_compressed(name: str, shape: tuple[int, ...], chunk: int = 1 << 24) -> bytes:
    """A MATLAB 5 file with one compressed double array of zeros of ``shape``, made in chunks."""

    def pad8(b: bytes) -> bytes:
        return b + bytes(-len(b) % 8)

    n = int(np.prod(shape)) * 8
    dims = pad8(struct.pack(f"<{len(shape)}i", *shape))
    nm = pad8(name.encode())
    sub = (
        struct.pack("<II", 6, 8) + struct.pack("<II", 6, 0)  # array flags: mxDOUBLE_CLASS
        + struct.pack("<II", 5, 4 * len(shape)) + dims
        + struct.pack("<II", 1, len(name)) + nm
        + struct.pack("<II", 9, n)
    )  # fmt: skip
    z = zlib.compressobj(1)
    parts = [z.compress(struct.pack("<II", 14, len(sub) + n) + sub)]
    block, left = bytes(chunk), n
    while left:
        k = min(left, chunk)
        parts.append(z.compress(block[:k]))
        left -= k
    parts.append(z.flush())
    body = b"".join(parts)
    header = (
        b"MATLAB 5.0 MAT-file, hostile test".ljust(116, b" ") + bytes(8) + struct.pack("<H", 0x0100) + b"IM"
    )
    return header + struct.pack("<II", 15, len(body)) + body


def cli(capsys, *args):
    """``hairsketch ARGS`` in this process (where memory is not the point): exit code and stderr."""
    import types

    from hairsketch.cli import main

    capsys.readouterr()
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return types.SimpleNamespace(returncode=code, stderr=out.err, stdout=out.out)

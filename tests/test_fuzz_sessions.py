"""Fuzzed sessions under a 1 GiB address-space limit: every outcome is success or the documented error.

The default run fuzzes a sample (300 byte mutations, 100 semantic ones with
recomputed hashes, a few seconds); the opt-in group ``hostile_full`` runs
3,000 and 600 (docs/SECURITY.md has the figures)::

    python -m pytest -m hostile_full tests/test_fuzz_sessions.py
"""

from __future__ import annotations

import json

import pytest
from hostile_util import ROOT, run_limited


def _fuzz(n_bytes: int, n_semantic: int, seed: int) -> dict:
    code = (
        "import runpy\n"
        f"mod = runpy.run_path({str(ROOT / 'tests' / 'fuzz_sessions.py')!r})\n"
        f"print('FUZZ' + __import__('json').dumps(mod['run']({n_bytes}, {n_semantic}, {seed})))\n"
    )
    res = run_limited(code, timeout=900)
    assert res.returncode == 0 and "FUZZ" in res.stdout, res.stderr[-4000:]
    return json.loads(res.stdout.split("FUZZ", 1)[1])


def _check(counts: dict, n_bytes: int, n_semantic: int) -> None:
    assert counts["bad"] == [], counts["bad"][:5]
    assert sum(counts["bytes"].values()) == n_bytes
    assert sum(counts["semantic"].values()) == n_semantic
    assert set(counts["bytes"]) <= {"ok", "SessionFileError", "OperationError"}
    assert set(counts["semantic"]) <= {"ok", "SessionFileError", "OperationError", "unwritable"}
    assert counts["semantic"].get("ok", 0) > 0 and counts["semantic"].get("OperationError", 0) > 0


def test_fuzzed_sessions_sample():
    _check(_fuzz(300, 100, 1), 300, 100)


@pytest.mark.hostile_full
def test_fuzzed_sessions_full():
    counts = _fuzz(3000, 600, 0)
    print(json.dumps(counts))
    _check(counts, 3000, 600)

"""Random sequences of tools leave no NaN, no strand under 2 vertices, no vertex inside the bust,
and the roots where they were (hypothesis, on a small hair; undo returns to the start)."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.session.operations import make_op, strands_outputs
from hairsketch.session.session import Session
from hairsketch.strands.io import load_strands
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import project_points

WAVY = Path(__file__).resolve().parents[1] / "samples" / "hair" / "wavy.data"
SIZE = [256, 256]
VIEWS = [View(), View(90), View(-120, 10)]


@pytest.fixture(scope="module")
def small():
    h = load_strands(WAVY).subset(np.arange(0, 4000, 20))  # 200 strands
    return h.resampled(24)


coord = st.floats(0, 256, allow_nan=False)
point = st.tuples(coord, coord)
view_i = st.integers(0, len(VIEWS) - 1)

cut = st.fixed_dictionaries(
    {"stroke": st.lists(point, min_size=2, max_size=4), "v": view_i, "front_only": st.booleans()}
)
trim = st.fixed_dictionaries({"box": st.tuples(coord, coord, coord, coord), "v": view_i})
select = st.fixed_dictionaries(
    {
        "box": st.tuples(coord, coord, coord, coord),
        "v": view_i,
        "mode": st.sampled_from(["replace", "add", "subtract", "invert"]),
    }
)
deform = st.fixed_dictionaries(
    {"dx": st.floats(-40, 40), "dy": st.floats(-40, 40), "v": view_i, "radius": st.floats(5, 60)}
)
lengthen = st.fixed_dictionaries({"factor": st.floats(0.3, 2.0)})
rgb = st.tuples(*[st.floats(0, 1)] * 3)
color = st.fixed_dictionaries({"root": rgb, "tip": rgb})
step = st.one_of(
    *[
        s.map(lambda d, k=k: (k, d))
        for k, s in [
            ("cut", cut),
            ("trim", trim),
            ("select", select),
            ("deform", deform),
            ("lengthen", lengthen),
            ("color", color),
        ]
    ]
)


def _box(b):
    x0, x1, y0, y1 = min(b[0], b[1]), max(b[0], b[1]) + 2, min(b[2], b[3]), max(b[2], b[3]) + 2
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def _params(kind, d, state):
    frame = {"image_size": SIZE, "view": VIEWS[d.get("v", 0)].to_dict()}
    if kind == "cut":
        return {**frame, "stroke": [list(p) for p in d["stroke"]], "front_only": d["front_only"]}
    if kind == "trim":
        return {**frame, "lasso": _box(d["box"])}
    if kind == "select":
        return {**frame, "how": "scalp", "lasso": _box(d["box"]), "mode": d["mode"]}
    if kind == "deform":
        if state.selection is None:
            return {**frame, "handle": [0, 0], "target": [1, 1], "radius": 5}
        i = int(np.flatnonzero(state.selection)[0])
        mid = state.strands.offsets[i] + state.strands.counts[i] // 2
        h = project_points(state.strands.points[mid][None], VIEWS[d["v"]], SIZE)[0][0]
        target = [h[0] + d["dx"], h[1] + d["dy"]]
        return {**frame, "handle": h.tolist(), "target": target, "radius": d["radius"]}
    if kind == "lengthen":
        return {"factor": d["factor"]}
    return {"root": list(d["root"]), "tip": list(d["tip"])}


def _check(strands, roots0, floor):
    assert np.isfinite(strands.points).all() and np.isfinite(strands.colors).all()
    assert strands.counts.min(initial=2) >= 2
    # roots never move: every root is one of the original roots, bit for bit
    known = {tuple(r) for r in roots0}
    assert all(tuple(r) in known for r in strands.roots)
    not_root = np.ones(strands.n_points, dtype=bool)
    not_root[strands.offsets[:-1]] = False
    if not_root.any():
        assert Bust.default().sdf(strands.points[not_root]).min() >= floor


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(select_first=st.booleans(), steps=st.lists(step, min_size=1, max_size=5))
@example(  # a shorten cut on a chord that dips into the bust (found by this test)
    select_first=True,
    steps=[
        ("cut", {"stroke": [(0.0, 0.0), (0.0, 0.0)], "v": 0, "front_only": False}),
        ("deform", {"dx": 0.0, "dy": 6.0, "v": 0, "radius": 5.0}),
        ("lengthen", {"factor": 0.75}),
    ],
)
@example(  # a trim end on a chord that dips into the bust (found by this test)
    select_first=True,
    steps=[
        ("deform", {"dx": 0.0, "dy": 4.0, "v": 0, "radius": 7.0}),
        ("trim", {"box": (0.0, 117.0, 0.0, 34.0), "v": 2}),
    ],
)
def test_random_tool_sequences_keep_the_hair_valid(small, select_first, steps):
    s = Session()
    s.record(
        make_op(
            "build",
            {},
            {
                "orientation": np.zeros((2, 4, 4), np.float32),
                "field": np.zeros((3, 2, 2, 2), np.float32),
                "field_view": View().to_dict(),
                **strands_outputs(small),
            },
        )
    )
    start = s.state
    roots0 = [tuple(r) for r in small.roots]
    not_root = np.ones(small.n_points, dtype=bool)
    not_root[small.offsets[:-1]] = False
    floor = min(-1e-4, float(Bust.default().sdf(small.points[not_root]).min()))
    done = 0
    if select_first:  # most deforms need a selection: start with the front of the scalp selected
        steps = [("select", {"box": (0, 256, 0, 256), "v": 0, "mode": "replace"}), *steps]
    for kind, d in steps:
        if s.state.strands is None or len(s.state.strands) == 0:
            break
        try:
            s.do(kind, _params(kind, d, s.state))
            done += 1
            event(f"{kind} applied")
        except ToolError:
            event(f"{kind} refused")
            continue  # a clear refusal; the session is unchanged
        _check(s.state.strands, roots0, floor)
        sel = s.state.selection
        assert sel is None or (sel.dtype == bool and sel.shape == (len(s.state.strands),) and sel.any())
    for _ in range(done):
        s.undo()
    assert s.state is start and s.state.strands.equals(small)

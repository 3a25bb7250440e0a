"""End to end with the shipped weights: build from the front, lengthen the hair from the side."""

from pathlib import Path

import pytest

from hairsketch.core.sketch import Sketch
from hairsketch.eval_multiview import longer_from_the_side

SKETCH = Path(__file__).resolve().parents[1] / "samples" / "sketches" / "front_bob.json"


@pytest.fixture(scope="module")
def scenario():
    return longer_from_the_side(Sketch.load(SKETCH), extra=20, roots=4000)


def test_side_sketch_really_lengthens_the_hair_there(scenario):
    r = scenario
    assert r["session"].operations[-1]["kind"] == "edit"
    assert r["side_coverage_before"] < 0.2  # the added region was empty before
    assert r["side_coverage_after"] >= 0.5  # the update fills at least half of it
    assert r["side_bottom_after"] >= r["side_bottom_before"] + 8  # pixels: longer behind the head


def test_front_view_changes_little(scenario):
    # what the front showed is still there, growing the same way; the added length
    # behind the head shows below the old hairline (front_iou, reported, not bounded)
    assert scenario["front_kept"] >= 0.9
    assert scenario["front_angle"] <= 15.0

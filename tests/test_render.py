import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, View
from hairsketch.core.render import RenderConfig, render
from hairsketch.core.strands import Strands

CFG = RenderConfig(size=96, supersample=2, shadow=0.0, scalp_tint=0.0)


def _vertical_strand(x, z, y0=1.95, y1=1.30, n=30):
    y = np.linspace(y0, y1, n)
    return np.column_stack([np.full(n, x), y, np.full(n, z)])


def _changed(img, background):
    return np.abs(img.astype(int) - background.astype(int)).sum(axis=2) > 12


def test_strands_alone_draw_where_they_project():
    empty = render(None, None, View(), CFG)
    s = Strands.from_list([_vertical_strand(0.2, 0.2)], colors=[[0.9, 0.2, 0.1]])
    img = render(s, None, View(), CFG)
    changed = _changed(img, empty)
    col = int(FULL.world_to_pixel([0.2, 1.5, 0.2], CFG.size)[0])
    cols = np.nonzero(changed.any(axis=0))[0]
    assert cols.size and abs(cols.mean() - col) <= 1.0
    assert changed[:, col - 1 : col + 2].any(axis=1).sum() > 40  # a long vertical line
    assert img[changed][:, 0].mean() > img[changed][:, 2].mean()  # reddish hair


def test_bust_hides_hair_behind_it_and_shows_hair_in_front():
    bust = Bust.default()
    plain = render(None, bust, View(), CFG)
    behind = Strands.from_list([_vertical_strand(0.0, -0.2, 1.85, 1.6)], colors=[[0.0, 0.9, 0.0]])
    front = Strands.from_list([_vertical_strand(0.0, 0.2, 1.85, 1.6)], colors=[[0.0, 0.9, 0.0]])
    assert not _changed(render(behind, bust, View(), CFG), plain)[20:50].any()
    assert _changed(render(front, bust, View(), CFG), plain)[20:50].any()
    # turned 180 degrees the hair behind the head is in front
    turned = render(None, bust, View(180), CFG)
    assert _changed(render(behind, bust, View(180), CFG), turned).any()


def test_render_is_deterministic_and_sized():
    s = Strands.from_list([_vertical_strand(0.05 * i, 0.15) for i in range(-3, 4)])
    a = render(s, None, View(20, 5, 0), CFG)
    b = render(s, None, View(20, 5, 0), CFG)
    assert a.shape == (96, 96, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, b)

"""The app's deform drag preview: updates per second on the shipped sample sessions.

    .venv/bin/python benchmarks/bench_app_tools.py [--updates 20] [--size 604x604]

For each samples/sessions/*.hairsession, a wisp is selected on the scalp
(a brush of ``--brush`` sketch pixels around the front-most root, as the
Select tool does) and dragged by a handle of ``--radius`` pixels, as
EditTools' deform does: one ``WispDeform`` factorization on press, then per
drag update ``WispDeform.solve`` and the strand view's upload of the moved
strands (``StrandRenderer.update_points``: the selected strands' vertices
recomputed, the texture rows holding them uploaded). The table gives
medians over ``--updates`` drag positions, and the preview rate counted as
solve + upload (what the drag itself costs; the issue's target is >= 15 a
second), with the process's CPU time per update beside it (on a busy
machine much of the wall time is waiting). The frame the strand view then
draws is timed apart (render + read back, MSAA off as while dragging): on
software GL (llvmpipe) that, not the preview, bounds the frame rate.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from hairsketch.app.camera import OrbitCamera
from hairsketch.app.edit_tools import IMAGE_SIZE
from hairsketch.app.strand_gl import StrandRenderer, bust_occlusion, create_context
from hairsketch.core.bust import Bust
from hairsketch.session.session import Session
from hairsketch.tools.deform import WispDeform
from hairsketch.tools.project import project_points
from hairsketch.tools.select import paint_mask, select_on_scalp

SAMPLES = Path(__file__).resolve().parents[1] / "samples" / "sessions"


def pick_wisp(strands, view, brush: float) -> tuple[np.ndarray, np.ndarray]:
    """(S,) bool strands rooted under a brush disk at the front-most root, and the handle (2,) px:
    the projection of the selected strands' middle vertices, averaged."""
    xy, depth = project_points(strands.roots, view, IMAGE_SIZE)
    spot = xy[int(np.argmax(depth))]
    sel = select_on_scalp(strands, paint_mask([spot[None]], brush, IMAGE_SIZE), view)
    mids = strands.offsets[:-1][sel] + strands.counts[sel] // 2
    handle, _ = project_points(strands.points[mids], view, IMAGE_SIZE)
    return sel, handle.mean(axis=0)


def bench(path: Path, ctx, size, args) -> dict:
    st = Session.load(path).state
    strands, view = st.strands, st.view
    sel, handle = pick_wisp(strands, view, args.brush)
    bust = Bust.default()
    r = StrandRenderer(ctx, size, samples=0)
    r.set_bust(bust.vertices, bust.faces, bust.vertex_normals)
    r.set_strands(strands, bust_occlusion(strands.points, bust), sel)
    camera = OrbitCamera(yaw=-view.yaw)
    t = time.perf_counter()
    wisp = WispDeform(strands, sel, view, IMAGE_SIZE, handle, args.radius)
    factor = time.perf_counter() - t
    solves, uploads, frames, cpus = [], [], [], []
    for i in range(args.updates):
        a = 2 * np.pi * i / args.updates
        target = handle + np.array([30.0 * np.sin(a), -25.0 * (1 - np.cos(a))])
        t, c = time.perf_counter(), time.process_time()
        moved = wisp.solve(target)
        t1 = time.perf_counter()
        r.update_points(moved, sel)
        ctx.finish()
        t2 = time.perf_counter()
        cpus.append(time.process_time() - c)
        r.render(camera, antialias=False)
        r.read()
        t3 = time.perf_counter()
        solves.append(t1 - t)
        uploads.append(t2 - t1)
        frames.append(t3 - t2)
    r.release()
    solve, upload, frame, cpu = (statistics.median(x) for x in (solves, uploads, frames, cpus))
    return {
        "session": path.name,
        "strands": len(strands),
        "vertices": strands.n_points,
        "selected": int(sel.sum()),
        "factor": factor,
        "solve": solve,
        "upload": upload,
        "rate": 1.0 / (solve + upload),
        "cpu": cpu,
        "frame": frame,
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=20, help="timed drag updates per session (default 20)")
    ap.add_argument("--size", default="604x604", help="strand view size WxH (the app's at 1280x800)")
    ap.add_argument("--brush", type=float, default=40.0, help="scalp brush radius, sketch px")
    ap.add_argument("--radius", type=float, default=80.0, help="deform handle radius, sketch px")
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    ctx = create_context()
    print(f"GL: {ctx.info['GL_RENDERER']} ({ctx.info['GL_VERSION']}); strand view {size[0]}x{size[1]}")
    rows = [bench(p, ctx, size, args) for p in sorted(SAMPLES.glob("*.hairsession"))]
    print()
    print(
        "| session | strands | vertices | selected | factorize ms | solve ms | upload ms "
        "| preview updates/s (solve + upload) | CPU ms per update | frame ms (render + read, MSAA off) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['session']} | {r['strands']:,} | {r['vertices']:,} | {r['selected']:,} "
            f"| {r['factor'] * 1e3:.0f} | {r['solve'] * 1e3:.1f} | {r['upload'] * 1e3:.1f} "
            f"| {r['rate']:.0f} | {r['cpu'] * 1e3:.1f} | {r['frame'] * 1e3:.0f} |"
        )


if __name__ == "__main__":
    main()

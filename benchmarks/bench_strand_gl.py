"""Frame rate of the GPU strand view: 10,000 strands x 100 vertices on the default bust.

    /work/main/.venv/bin/python benchmarks/bench_strand_gl.py [--frames 10]

Prints the GL renderer, the upload time and a markdown table of median frame
times (render + glFinish, then separately the read-back) after one warm-up
frame. On a headless machine this runs on Mesa llvmpipe through EGL.
"""

from __future__ import annotations

import argparse
import statistics
import time

from hairsketch.app.camera import OrbitCamera
from hairsketch.app.strand_gl import StrandRenderer, bust_occlusion, create_context
from hairsketch.core.bust import Bust
from hairsketch.strands.styles import generate_style

CASES = [((1280, 800), 4), ((640, 400), 4), ((1280, 800), 0)]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10, help="timed frames per case (default 10)")
    ap.add_argument("--strands", type=int, default=10000)
    ap.add_argument("--vertices", type=int, default=100)
    ap.add_argument("--png", help="also save the 1280x800 frame here")
    args = ap.parse_args(argv)

    t = time.perf_counter()
    strands, _ = generate_style("long_wavy", 1, args.strands, args.vertices)
    print(f"generated {len(strands)} strands, {strands.n_points} vertices in {time.perf_counter() - t:.1f} s")
    ctx = create_context()
    print(f"GL: {ctx.info['GL_RENDERER']} ({ctx.info['GL_VERSION']})")
    bust = Bust.default()
    t = time.perf_counter()
    occlusion = bust_occlusion(strands.points, bust)
    print(f"bust occlusion (CPU, once per hairstyle): {time.perf_counter() - t:.2f} s")
    camera = OrbitCamera(yaw=25, pitch=8)
    rows = []
    for size, samples in CASES:
        r = StrandRenderer(ctx, size, samples=samples)
        t = time.perf_counter()
        r.set_bust(bust.vertices, bust.faces, bust.vertex_normals)
        r.set_strands(strands, occlusion)
        ctx.finish()
        upload = time.perf_counter() - t
        r.render(camera)
        ctx.finish()
        frames, reads = [], []
        for i in range(args.frames):
            t = time.perf_counter()
            r.render(camera.orbit(i * 0.5, 0))
            ctx.finish()
            frames.append(time.perf_counter() - t)
            t = time.perf_counter()
            img = r.read()
            reads.append(time.perf_counter() - t)
        if args.png and size == (1280, 800) and samples:
            from hairsketch.core.images import save_png

            save_png(args.png, img)
        med = statistics.median(frames)
        rows.append((size, r.samples, upload, med, statistics.median(reads)))
        r.release()
    print()
    print("| size | MSAA | upload (s) | frame median (ms) | FPS | read-back (ms) |")
    print("|---|---|---|---|---|---|")
    for (w, h), s, up, med, rd in rows:
        print(f"| {w}x{h} | {s or 'off'} | {up:.2f} | {med * 1000:.0f} | {1 / med:.2f} | {rd * 1000:.1f} |")


if __name__ == "__main__":
    main()

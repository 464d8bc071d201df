"""Two pipeline settings scored on the very same rendered scenes: `vision-eval`'s stream, paired.

Each scene of ``robomaze vision-eval --camera eye --conditions real --seed S``
(scene K onwards, as ``--start K``) is rendered once and scored by
`robomaze.bench.vision_score.score_scene` under each setting, with
``--reread tilt``; a re-read view is rendered once and shared by the settings
that ask for it (rendering is deterministic: the re-read draws its own noise
from the scene's draw). One rows file per setting, readable by
``scripts/vision_rows_summary.py`` as a ``vision-eval --rows`` file:

    python scripts/vision_paired.py --start 200 --scenes 400 --out DIR
    python scripts/vision_rows_summary.py DIR/rows_new.jsonl --by-size
    python scripts/vision_rows_summary.py DIR/rows_session3.jsonl --by-size

Settings: ``session3`` is the pipeline as session 3 left it (the midpoint rule
for wall faces, cell-by-cell votes, any ball region of 3 pixels or more by
redness alone, no re-read for a hidden ball); ``new`` is the current default
(`robomaze.vision.colour.FACE_BAND`, block snapping,
`robomaze.vision.pipeline.MIN_BALL_SHARE`, a ball above the empty board's
redness, a hidden ball re-read after a tilt).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

from robomaze.bench.vision_score import score_scene  # noqa: E402
from robomaze.maze import KINDS, generate  # noqa: E402

SETTINGS = {
    "session3": dict(reread_ball=False, pipeline_options=dict(face_band=None, snap_blocks=False, min_ball_share=None,
                                                          ball_background=False)),
    "new": dict(reread_ball=True, pipeline_options={}),
}


def shared_rereads(scene):
    """``scene`` with its re-read views rendered once, whoever asks first."""
    render, cache = scene.reread, {}

    def reread(tilt_deg=10.0, turn_deg=0.0):
        key = (float(tilt_deg), float(turn_deg))
        if key not in cache:
            cache[key] = render(tilt_deg=tilt_deg, turn_deg=turn_deg) if turn_deg else render(tilt_deg=tilt_deg)
        return cache[key]

    scene.reread = reread
    return scene, cache


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--scenes", type=int, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, metavar="DIR")
    ap.add_argument("--settings", default=",".join(SETTINGS), help=f"comma-separated, of {', '.join(SETTINGS)}")
    args = ap.parse_args(argv)
    names = [s for s in args.settings.split(",") if s]
    bad = [s for s in names if s not in SETTINGS]
    if bad or args.scenes < 1 or args.start < 0:
        print(f"error: unknown setting(s) {bad}" if bad else "error: --scenes must be >= 1 and --start >= 0",
              file=sys.stderr)
        return 2
    from robomaze.maze.camera_scenes import MujocoScenes

    os.makedirs(args.out, exist_ok=True)
    source = MujocoScenes(camera="eye", conditions="real")
    # The stream of `vision_score.evaluate` (sizes 16, 32 cycled, every kind, no hidden marker).
    rng = np.random.default_rng(np.random.SeedSequence([int(args.seed), 4]))
    sizes = (16, 32)

    def maze_at(i):
        return generate(sizes[i % len(sizes)], kind=KINDS[i % len(KINDS)], seed=args.seed * 100_003 + i)

    for i in range(args.start):
        hide = bool(rng.random() < 0.0)
        source.skip(maze_at(i), rng, jitter_deg=None, hide_marker=hide)
    files = {s: open(os.path.join(args.out, f"rows_{s}.jsonl"), "w") for s in names}
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    rendered = 0
    try:
        for i in range(args.start, args.start + args.scenes):
            hide = bool(rng.random() < 0.0)
            scene, cache = shared_rereads(source.render(maze_at(i), rng, jitter_deg=None, hide_marker=hide))
            for s in names:
                row = score_scene(scene, 32, repeats=1, reread="tilt", **SETTINGS[s])
                row["index"] = i
                files[s].write(json.dumps(row) + "\n")
                files[s].flush()
            rendered += 1 + len(cache)
            print(f"scene {i}: {1 + len(cache)} views", flush=True)
    finally:
        for f in files.values():
            f.close()
    print(json.dumps({"start": args.start, "scenes": args.scenes, "seed": args.seed, "views_rendered": rendered,
                      "wall_s": round(time.perf_counter() - t0, 1),
                      "load": [round(load0, 2), round(os.getloadavg()[0], 2)]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

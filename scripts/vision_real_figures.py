"""Figures of the vision pipeline under real conditions (for envs/maze/vision.md).

1. ``--rows FILE.jsonl`` (the rows of ``robomaze vision-eval --rows``): accuracy
   against each condition's strength, binned over the values the evaluation drew
   (sensor noise σ, the board's turn rate during the exposure = motion blur,
   camera pose jitter, light intensity), the other conditions varying as drawn.
   Exact grids, ball cells and reads, each as a share of the readable scenes in
   the bin (a refused scene counts as wrong) -> ``accuracy_vs_conditions.png``.
2. ``--examples K``: K eye frames drawn under the real conditions with what the
   pipeline read laid over them (markers, every grid cell's reading, wrong cells
   crossed in red, pads, the ball read and true) -> ``real_examples.jpg``.

    MUJOCO_GL=egl python scripts/vision_real_figures.py --rows rows.jsonl --examples 6 [--out envs/maze/vision]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import cv2
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from robomaze.bench.vision_score import truth_cell  # noqa: E402
from robomaze.maze import KINDS, generate  # noqa: E402
from robomaze.vision import VisionError, VisionPipeline  # noqa: E402

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "envs", "maze", "vision")


def _strengths(row: dict) -> dict:
    c = row["conditions"]
    return {"sensor noise σ (grey levels)": c["noise_sigma"],
            "board turn rate (°/s; motion blur)": float(np.hypot(*c["tilt_rate_deg_s"])),
            "camera pose jitter (max |angle|, °)": max(abs(c["yaw_deg"]), abs(c["pitch_deg"]), abs(c["roll_deg"])),
            "light intensity (× nominal)": c["light_gain"]}


def accuracy_figure(rows_path: str, out: str, bins: int = 4) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [json.loads(line) for line in open(rows_path)]
    rows = [r for r in rows if r["hidden_marker"] is None and r.get("markers_in_view", True) and "yaw_deg" in
            r["conditions"]]
    if not rows:
        raise SystemExit(f"{rows_path}: no readable rows with real conditions")
    strengths = [_strengths(r) for r in rows]
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6), sharey=True)
    for ax, name in zip(axes, strengths[0]):
        x = np.array([s[name] for s in strengths])
        edges = np.quantile(x, np.linspace(0, 1, bins + 1))
        idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
        mids = [(edges[i] + edges[i + 1]) / 2 for i in range(bins)]
        for key, label, style in (("exact_grid", "exact grid", "o-"), ("ball_cell_ok", "ball cell", "s-"),
                                  (None, "read", "^--")):
            ys = []
            for b in range(bins):
                sel = [r for r, i in zip(rows, idx) if i == b]
                if key is None:
                    ys.append(np.mean([r["failure"] is None for r in sel]) if sel else np.nan)
                else:
                    ys.append(np.mean([bool(r.get(key)) if r["failure"] is None else False for r in sel])
                              if sel else np.nan)
            ax.plot(mids, ys, style, label=label)
        ax.set_xlabel(name)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of readable scenes")
    axes[0].legend(loc="lower left")
    fig.suptitle(f"eye camera, real conditions: {len(rows)} readable scenes of {os.path.basename(rows_path)}, "
                 f"{bins} quantile bins per condition (the others as drawn)")
    fig.tight_layout()
    path = os.path.join(out, "accuracy_vs_conditions.png")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _overlay(scene, n: int = 32) -> np.ndarray:
    img = scene.online.copy()
    pipe = VisionPipeline(n, layout=scene.layout, camera=scene.camera)
    truth = scene.maze.rasterize(n)
    font = cv2.FONT_HERSHEY_SIMPLEX
    try:
        res = pipe.analyse_offline(scene.offline)
        now = pipe.analyse_online(scene.online)
    except VisionError as exc:
        cv2.putText(img, f"refused: {exc.reason}", (8, 22), font, 0.6, (255, 255, 255), 3, cv2.LINE_AA)
        cv2.putText(img, f"refused: {exc.reason}", (8, 22), font, 0.6, (220, 0, 0), 1, cv2.LINE_AA)
        return img
    inv = np.linalg.inv(now.homography)
    rc = np.stack(np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5), axis=-1).reshape(-1, 1, 2)  # (col, row)
    px = cv2.perspectiveTransform(rc.astype(np.float64), inv).reshape(n, n, 2)
    wrong = res.grid != truth
    for r in range(n):
        for c in range(n):
            x, y = (int(round(v)) for v in px[r, c])
            if wrong[r, c]:
                cv2.drawMarker(img, (x, y), (255, 0, 0), cv2.MARKER_TILTED_CROSS, 7, 2)
            else:
                cv2.circle(img, (x, y), 1, (0, 90, 0) if res.grid[r, c] else (255, 255, 255), -1)
    for cell, label in ((res.start, "S"), (res.goal, "G")):
        x, y = (int(round(v)) for v in px[cell])
        cv2.putText(img, label, (x - 5, y + 5), font, 0.5, (255, 255, 255), 2, cv2.LINE_AA)
        cv2.putText(img, label, (x - 5, y + 5), font, 0.5, (0, 0, 160), 1, cv2.LINE_AA)
    for x, y in now.corners:
        cv2.drawMarker(img, (int(round(x)), int(round(y))), (0, 255, 255), cv2.MARKER_CROSS, 16, 1)
    f = n / scene.maze.shape[0]
    tb = cv2.perspectiveTransform(np.array([[[scene.ball_grid[1] * f, scene.ball_grid[0] * f]]]), inv).reshape(2)
    rb = cv2.perspectiveTransform(np.array([[[now.ball_position[1], now.ball_position[0]]]]), inv).reshape(2)
    cv2.circle(img, (int(round(rb[0])), int(round(rb[1]))), 8, (0, 255, 255), 1, cv2.LINE_AA)
    cv2.drawMarker(img, (int(round(tb[0])), int(round(tb[1]))), (255, 255, 255), cv2.MARKER_CROSS, 6, 1)
    ok_ball = now.ball_cell == truth_cell(scene.ball_grid, scene.maze.shape, n)
    text = (f"{int(wrong.sum())} of {n * n} cells wrong" if wrong.any() else "grid exact") + \
        f", ball cell {'right' if ok_ball else 'WRONG'}"
    cv2.putText(img, text, (8, 22), font, 0.55, (255, 255, 255), 3, cv2.LINE_AA)
    cv2.putText(img, text, (8, 22), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def examples_figure(k: int, seed: int, out: str) -> str:
    from robomaze.maze.camera_scenes import MujocoScenes

    src = MujocoScenes(camera="eye", conditions="real")
    rng = np.random.default_rng(seed)
    tiles = []
    for i in range(k):
        maze = generate((16, 32)[i % 2], kind=KINDS[i % len(KINDS)], seed=seed * 1000 + i)
        sc = src.render(maze, rng, hide_marker=False)
        img = _overlay(sc)
        c = sc.conditions
        cap = (f"{maze.shape[0]}x{maze.shape[1]}  noise {c['noise_sigma']:.1f}  jpeg {c['jpeg_quality']}  light "
               f"{c['light_gain']:.2f}x {c['colour_temp_k']:.0f}K  turn {np.hypot(*c['tilt_rate_deg_s']):.0f} deg/s")
        cv2.putText(img, cap, (8, 470), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 2, cv2.LINE_AA)
        cv2.putText(img, cap, (8, 470), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        tiles.append(img)
    while len(tiles) % 3:
        tiles.append(np.zeros_like(tiles[0]))
    grid = np.vstack([np.hstack(tiles[i:i + 3]) for i in range(0, len(tiles), 3)])
    grid = cv2.resize(grid, (grid.shape[1] * 2 // 3, grid.shape[0] * 2 // 3), interpolation=cv2.INTER_AREA)
    path = os.path.join(out, "real_examples.jpg")  # JPEG: a photo-like mosaic, 5x smaller than PNG
    cv2.imwrite(path, cv2.cvtColor(grid, cv2.COLOR_RGB2BGR), [int(cv2.IMWRITE_JPEG_QUALITY), 88])
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", help="rows of `robomaze vision-eval --conditions real --rows FILE`")
    ap.add_argument("--examples", type=int, default=0, metavar="K", help="K example eye frames (default 0)")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--bins", type=int, default=4)
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    if args.examples < 0 or args.bins < 1:
        print("error: --examples must be >= 0 and --bins >= 1", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    if args.rows:
        print("wrote", os.path.relpath(accuracy_figure(args.rows, args.out, args.bins)))
    if args.examples:
        print("wrote", os.path.relpath(examples_figure(args.examples, args.seed, args.out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

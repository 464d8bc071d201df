"""Summarise the rows of a `robomaze vision-eval --rows FILE.jsonl` run (also a partial one).

The summary is `robomaze.bench.vision_score.summarize` of the rows, the same
figures `vision-eval --json` prints at the end; on a run still going (rows are
written as each scene is scored) it summarises the scenes done so far, which
are the first K scenes of that seed's sequence. ``--by-size`` adds one summary
per maze size.

    python scripts/vision_rows_summary.py FILE.jsonl [--by-size] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from robomaze.bench.vision_score import summarize  # noqa: E402

KEYS = ("n", "n_readable", "read_rate", "cell_accuracy", "exact_grid_rate", "ball_cell_accuracy",
        "start_goal_accuracy", "connectivity_preserved", "ball_error_cells_mean", "online_ms_median",
        "online_cpu_ms", "offline_ms", "readable_failures", "read_wrong_grid", "n_hidden_marker", "hidden_reported_rate",
        "hidden_wrong_grid", "n_out_of_view", "out_of_view_reported_rate", "out_of_view_wrong_grid")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rows")
    ap.add_argument("--by-size", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not os.path.isfile(args.rows):
        print(f"error: no such rows file: {args.rows}", file=sys.stderr)
        return 2
    rows = [json.loads(line) for line in open(args.rows) if line.strip()]
    if not rows:
        print(f"error: {args.rows} holds no rows", file=sys.stderr)
        return 2
    groups = {"all": rows}
    if args.by_size:
        for size in sorted({r.get("size") for r in rows}):
            groups[f"size {size}"] = [r for r in rows if r.get("size") == size]
    out = {name: {k: summarize(rs)[k] for k in KEYS} for name, rs in groups.items()}
    if args.json:
        print(json.dumps(out))
    else:
        for name, s in out.items():
            print(f"== {name}")
            for k, v in s.items():
                print(f"{k:>28}: {round(v, 4) if isinstance(v, float) else v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

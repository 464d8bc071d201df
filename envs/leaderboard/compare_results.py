"""Are two leaderboard results files the same rows, apart from timing fields?

    python envs/leaderboard/compare_results.py A/results.jsonl B/results.jsonl

Rows are matched by key (env, agent, seed, preset, configuration). Timing
fields (wall and training times, throughput, start time) are left out of the
comparison; everything else — metrics, learning curves, evaluation set-up,
truncated counts, env options, code fingerprint — must be equal. Exit 0 when
identical, 1 when not (each difference printed).
"""

import json
import sys

TIMING_ROW = {"wall_time_s", "started_at", "train_wall_s"}
TIMING_METRIC = {"wall_time_s", "train_s", "train_steps_per_s", "plan_s", "sim_steps_per_s"}


def load(path):
    rows = {}
    with open(path) as fh:
        for line in fh:
            if line.strip():
                r = json.loads(line)
                r = {k: v for k, v in r.items() if k not in TIMING_ROW}
                r["metrics"] = {k: v for k, v in r["metrics"].items() if k not in TIMING_METRIC}
                rows[r["key"]] = r
    return rows


def main(a_path, b_path):
    a, b = load(a_path), load(b_path)
    diffs = [f"only in {a_path}: {k}" for k in sorted(set(a) - set(b))]
    diffs += [f"only in {b_path}: {k}" for k in sorted(set(b) - set(a))]
    for k in sorted(set(a) & set(b)):
        for field in sorted(set(a[k]) | set(b[k])):
            if field == "metrics":
                for m in sorted(set(a[k]["metrics"]) | set(b[k]["metrics"])):
                    if a[k]["metrics"].get(m) != b[k]["metrics"].get(m):
                        diffs.append(f"{k}: metrics.{m}: {a[k]['metrics'].get(m)!r} != {b[k]['metrics'].get(m)!r}")
            elif a[k].get(field) != b[k].get(field):
                diffs.append(f"{k}: {field}: {a[k].get(field)!r} != {b[k].get(field)!r}")
    for d in diffs:
        print(d)
    print(f"{len(set(a) & set(b))} rows in both; {'identical apart from timing fields' if not diffs else f'{len(diffs)} differences'}")
    return 0 if not diffs else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))

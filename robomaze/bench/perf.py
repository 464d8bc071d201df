"""`robomaze perf`: every family's throughput benchmark, side by side with its peers.

Each benchmark is a script in the repository's scripts/ folder (``bench_*.py``)
that prints one JSON object with ``--json``; a peer that is not installed is
reported by the script as missing (never as 0). This command runs them one
after another and prints their figures and peer ratios.
"""

from __future__ import annotations

import fnmatch
import json
import os
import subprocess
import sys
import time


def scripts_dir() -> str:
    here = os.path.dirname(os.path.abspath(__file__))
    for cand in (os.path.join(os.getcwd(), "scripts"), os.path.join(here, "..", "..", "scripts")):
        if os.path.isdir(cand) and any(f.startswith("bench_") for f in os.listdir(cand)):
            return os.path.abspath(cand)
    raise FileNotFoundError("no scripts/bench_*.py found: run `robomaze perf` from a robomaze source checkout")


def perf(args) -> int:
    d = scripts_dir()
    names = sorted(f for f in os.listdir(d) if f.startswith("bench_") and f.endswith(".py"))
    names = [n for n in names if fnmatch.fnmatchcase(n[len("bench_"):-3], args.only)]
    if not names:
        raise ValueError(f"no benchmark matches --only {args.only!r}")
    report, failed = {}, []
    for name in names:
        key = name[len("bench_"):-3]
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, os.path.join(d, name), "--json"], capture_output=True, text=True,
                              env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")))
        elapsed = round(time.perf_counter() - t0, 1)
        lines = [ln for ln in proc.stdout.splitlines() if ln.strip().startswith("{")]
        if proc.returncode != 0 or not lines:
            failed.append(key)
            report[key] = {"error": (proc.stderr.strip().splitlines() or ["no JSON output"])[-1],
                           "elapsed_s": elapsed}
        else:
            report[key] = dict(json.loads(lines[-1]), elapsed_s=elapsed)
        if not args.json:
            print(f"== {key} ({elapsed} s)")
            print(json.dumps(report[key], indent=1)[:4000])
    if args.json:
        print(json.dumps(report))
    return 1 if failed else 0

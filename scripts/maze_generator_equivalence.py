"""Check that the current maze generator makes the same mazes as an earlier one, from its cached sets.

    python scripts/maze_generator_equivalence.py --old 7150a8935a --chunks 1073741824-100,1073741924-100,0-100

`robomaze.maze.split` caches generated sets per generator fingerprint (a hash of
the generator's source files), so a change that only speeds the generator up
still starts a new fingerprint, and the results pages would set aside rows that
ran on identical mazes. This regenerates the cached chunks of the old
fingerprint with the current code and compares wall grid, start and goal maze
by maze. The verdict goes to envs/maze/generator_equivalence.json, which
`scripts/maze_generalise.py page` reads: rows of an old fingerprint count as
current only where every compared maze was identical.

    python scripts/maze_generator_equivalence.py --old 7150a8935a --adopt

``--adopt`` (after an identical verdict on record): copy the old fingerprint's
cached chunks that the current one lacks, so a run on the current code does not
spend ~1 s a maze regenerating identical sets, and the VIN checkpoints fitted on
them (`scripts/maze_generalise.py` names them by fingerprint).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from robomaze.maze.generate import generate  # noqa: E402
from robomaze.maze.split import DEFAULT_GEN_KWARGS, _cache_dir, _generator_fingerprint  # noqa: E402

OUT = os.path.join(os.path.dirname(HERE), "envs", "maze", "generator_equivalence.json")


def _set_dir(size: int, kwargs: dict, fingerprint: str):
    key = json.dumps({"size": size, **kwargs}, sort_keys=True)
    return _cache_dir() / f"s{size}-{hashlib.sha1((key + fingerprint).encode()).hexdigest()[:12]}"


def adopt(args, kwargs: dict, root, new: str) -> None:
    rows = json.load(open(OUT)) if os.path.exists(OUT) else []
    if not any(r["old"] == args.old and r["new"] == new and r["size"] == args.size and r["gen_kwargs"] == kwargs
               and r["identical"] for r in rows):
        raise SystemExit(f"no identical verdict {args.old} -> {new} on record in {OUT}: compare first (--chunks)")
    dest = _set_dir(args.size, kwargs, new)
    dest.mkdir(parents=True, exist_ok=True)
    copied = 0
    for path in sorted(root.glob("*.npz")):
        if not (dest / path.name).exists():
            shutil.copyfile(path, dest / path.name)
            copied += 1
    print(f"{copied} chunks of {args.old} adopted as {new} in {dest}")
    # The VIN checkpoints of scripts/maze_generalise.py carry the fingerprint in their
    # names: a fit on identical mazes is the same fit.
    ckpt = Path(os.path.expanduser(os.environ.get("ROBOMAZE_VIN_CKPT", "~/.cache/robomaze/vin")))
    for path in sorted(ckpt.glob(f"vin-*-{args.old}*.pt")):
        target = path.with_name(path.name.replace(args.old, new))
        if not target.exists():
            shutil.copyfile(path, target)
            print(f"adopted {path.name} as {target.name}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="the earlier generator fingerprint (a row's split.generator)")
    ap.add_argument("--size", type=int, default=16)
    ap.add_argument("--chunks", help="cached chunk names (START-LEN) of the old fingerprint")
    ap.add_argument("--adopt", action="store_true",
                    help="copy the old fingerprint's cached chunks under the current one (needs an identical verdict)")
    args = ap.parse_args()
    kwargs = dict(DEFAULT_GEN_KWARGS)
    root, new = _set_dir(args.size, kwargs, args.old), _generator_fingerprint()
    if args.adopt:
        return adopt(args, kwargs, root, new)
    if not args.chunks:
        raise SystemExit("--chunks is needed to compare (or --adopt to copy a verified set)")
    compared, differ, t0 = 0, [], time.perf_counter()
    for name in args.chunks.split(","):
        path = root / f"{name}.npz"
        if not path.exists():
            raise SystemExit(f"no cached chunk {path} for generator {args.old}")
        with np.load(path) as z:
            seeds, walls, cells = z["seeds"], np.unpackbits(z["walls"], axis=1), z["cells"]
        walls = walls[:, : args.size * args.size].reshape(-1, args.size, args.size).astype(bool)
        for s, w, c in zip(seeds, walls, cells):
            m = generate(args.size, seed=int(s), **kwargs)
            compared += 1
            if not (np.array_equal(m.walls, w) and tuple(m.start) == tuple(c[:2]) and tuple(m.goal) == tuple(c[2:])):
                differ.append(int(s))
        print(f"{name}: {compared} compared, {len(differ)} differ, {time.perf_counter() - t0:.0f} s", flush=True)
    rows = json.load(open(OUT)) if os.path.exists(OUT) else []
    rows = [r for r in rows if (r["old"], r["new"]) != (args.old, new)]
    rows.append({"old": args.old, "new": new, "size": args.size, "gen_kwargs": kwargs, "chunks": args.chunks,
                 "compared": compared, "differ": differ, "identical": not differ,
                 "command": "python scripts/maze_generator_equivalence.py " + " ".join(sys.argv[1:])})
    with open(OUT, "w") as fh:
        json.dump(rows, fh, indent=1)
    print(f"{args.old} -> {new}: {'identical' if not differ else f'{len(differ)} differ'} on {compared} mazes")


if __name__ == "__main__":
    main()

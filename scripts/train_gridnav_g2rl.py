"""Train the g2rl (or g2rl-naive) policy in the background and keep its curve.

    python scripts/train_gridnav_g2rl.py --steps 200000 --minutes 40 --out /tmp/gridnav-g2rl.pt

Saves the checkpoint (``--out``) and the learning curve next to it as JSON at
every log point, so a run cut short still leaves its curve; the page
(scripts/gridnav_results.py) reads both. The budget actually trained is
``steps_done`` in the JSON.
"""

from __future__ import annotations

import argparse
import json
import time

from robomaze.agents.gridnav_g2rl import PAPER, save, train_g2rl


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=PAPER["eps_steps"])
    ap.add_argument("--minutes", type=float, default=None, help="wall-clock cap")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--naive", action="store_true")
    ap.add_argument("--lr", type=float, default=PAPER["lr"])
    ap.add_argument("--eps-steps", type=int, default=PAPER["eps_steps"])
    ap.add_argument("--learn-start", type=int, default=1000)
    ap.add_argument("--log-every", type=int, default=1000)
    ap.add_argument("--out", default="/tmp/gridnav-g2rl.pt")
    args = ap.parse_args()
    meta = {"lr": args.lr, "eps_steps": args.eps_steps, "seed": args.seed, "naive": args.naive,
            "budget_steps": args.steps, "minutes": args.minutes, "started": time.strftime("%Y-%m-%d %H:%M:%S")}

    def on_log(net, curve):
        m = dict(meta, curve=curve, steps_done=curve[-1][0] if curve else 0)
        save(net, args.out, m)
        with open(args.out.rsplit(".", 1)[0] + ".json", "w") as fh:
            json.dump(m, fh, indent=1)

    res = train_g2rl(steps=args.steps, seed=args.seed, naive=args.naive, lr=args.lr, eps_steps=args.eps_steps,
                     learn_start=args.learn_start, log_every=args.log_every, log=lambda s: print(s, flush=True),
                     time_limit_s=None if args.minutes is None else 60 * args.minutes, on_log=on_log)
    m = dict(meta, curve=res["curve"], steps_done=res["steps_done"], episodes=res["episodes"],
             train_seconds=res["train_seconds"], train_seeds=res["train_seeds"])
    save(res["net"], args.out, m)
    with open(args.out.rsplit(".", 1)[0] + ".json", "w") as fh:
        json.dump(m, fh, indent=1)
    print("done", res["steps_done"], "steps", res["episodes"], "episodes", flush=True)


if __name__ == "__main__":
    main()

"""Train the g2rl (or g2rl-naive) policy in resumable chunks and keep its learning curve.

    # one chunk of at most 14 minutes; rerun the same line to go on where it stopped
    /work/wt/tools/heavy python scripts/train_gridnav_g2rl.py --steps 200000 --minutes 14 \\
        --state /tmp/gridnav-g2rl-state.pt --out /tmp/gridnav-g2rl.pt

``--sanity`` runs the distance-1 check (`robomaze.agents.gridnav_g2rl.sanity_check`)
instead: does the TD loss fall and max Q approach its optimal 0.09 on a trivial map.

``--state`` holds everything needed to go on exactly (nets, optimiser, replay
buffer, RNG states, counters, curve); when it exists the run resumes from it and
the hyperparameters stored there win over the command line's (a warning names
any that differ). ``--out`` is the policy alone, for evaluation and video; the
curve goes to ``--curve`` (default: next to ``--out``, as JSON) at every log point,
so a chunk cut short still leaves its curve. scripts/gridnav_results.py reads both.
torch runs on one thread (the machine's heavy-slot rule).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from robomaze.agents.gridnav_g2rl import PAPER, G2RLTrainer, save


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=PAPER["eps_steps"], help="env steps in all, over every chunk")
    ap.add_argument("--minutes", type=float, default=None, help="wall-clock cap of this chunk")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--naive", action="store_true")
    ap.add_argument("--lr", type=float, default=PAPER["lr"])
    ap.add_argument("--eps-steps", type=int, default=PAPER["eps_steps"])
    ap.add_argument("--learn-start", type=int, default=1000)
    ap.add_argument("--train-every", type=int, default=4)
    ap.add_argument("--target-every", type=int, default=2000)
    ap.add_argument("--hidden", type=int, default=512, help="LSTM and FC width (the paper's 512)")
    ap.add_argument("--width", type=int, default=32, help="first conv block's kernels (the paper's 32)")
    ap.add_argument("--kinds", nargs="+", default=["random", "regular", "free"])
    ap.add_argument("--log-every", type=int, default=1000)
    ap.add_argument("--val-every", type=int, default=5000, help="greedy validation every N steps (0: never)")
    ap.add_argument("--val-pairs", type=int, default=10)
    ap.add_argument("--state", default="/tmp/gridnav-g2rl-state.pt")
    ap.add_argument("--out", default="/tmp/gridnav-g2rl.pt")
    ap.add_argument("--curve", default=None)
    ap.add_argument("--change", nargs="+", default=[], metavar="KEY=VALUE",
                    help="on resume, change these settings from now on (gamma, lr, target_every, eps_end); "
                         "recorded with the step in the curve's 'changes'")
    ap.add_argument("--sanity", action="store_true", help="run the distance-1 sanity check only and print it")
    args = ap.parse_args(argv)
    if args.sanity:
        import torch

        from robomaze.agents.gridnav_g2rl import sanity_check

        torch.set_num_threads(1)
        print(json.dumps(sanity_check(seed=args.seed)))
        return 0
    if args.val_every and args.val_every % args.log_every:
        print("train_gridnav_g2rl: error: --val-every must be a multiple of --log-every", file=sys.stderr)
        return 2
    curve_path = args.curve or args.out.rsplit(".", 1)[0] + ".json"
    import torch

    torch.set_num_threads(1)
    hp = {"seed": args.seed, "naive": args.naive, "lr": args.lr, "eps_steps": args.eps_steps,
          "learn_start": args.learn_start, "train_every": args.train_every, "target_every": args.target_every,
          "hidden": args.hidden, "width": args.width, "train_kinds": list(args.kinds), "log_every": args.log_every,
          "val_every": args.val_every, "val_pairs": args.val_pairs, "threads": 1}
    if os.path.exists(args.state):
        tr = G2RLTrainer.load_state(args.state)
        differ = {k: (v, tr.hp.get(k)) for k, v in hp.items() if tr.hp.get(k) != v}
        if differ:
            print(f"warning: resuming {args.state}: its settings win over {differ}", file=sys.stderr)
        print(f"resumed at step {tr.t}, episode {tr.episode}", flush=True)
        if getattr(tr, "relabelled_lost", None) is not None:
            print(f"relabelled {tr.relabelled_lost} lost-robot stops as terminal", flush=True)
        bad = [kv for kv in args.change if "=" not in kv]
        if bad:
            print(f"train_gridnav_g2rl: error: --change takes KEY=VALUE, got {bad[0]!r}", file=sys.stderr)
            return 2
        try:
            tr.change(**dict(kv.split("=", 1) for kv in args.change))
        except ValueError as e:
            print(f"train_gridnav_g2rl: error: {e}", file=sys.stderr)
            return 2
        if tr.changes:
            print(f"changes so far: {tr.changes}", flush=True)
    else:
        if args.change:
            print("train_gridnav_g2rl: error: --change applies to a resumed run (--state must exist)",
                  file=sys.stderr)
            return 2
        tr = G2RLTrainer(**hp)
    started = time.strftime("%Y-%m-%d %H:%M:%S")

    def write(tr):
        m = dict(tr.meta(), budget_steps=args.steps, chunk_minutes=args.minutes, last_chunk_started=started)
        save(tr.net, args.out, {k: v for k, v in m.items() if k != "curve"})
        with open(curve_path, "w") as fh:
            json.dump(m, fh, indent=1)

    last_save = [time.time()]

    def on_log(tr):
        write(tr)
        if time.time() - last_save[0] > 300:  # the full state every 5 min, so a killed chunk loses little
            tr.save_state(args.state)
            last_save[0] = time.time()

    tr.run(args.steps, time_limit_s=None if args.minutes is None else 60 * args.minutes,
           log=lambda s: print(s, flush=True), on_log=on_log)
    tr.save_state(args.state)
    write(tr)
    print(f"chunk done: {tr.t} of {args.steps} steps, {tr.episode} episodes, {tr.train_seconds:.0f} s trained in all",
          flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""The episodic memory's effect on a soak, measured in one run.

Runs `spoac soak` twice with the same seed, duration, fault plan and world
faults, each arm with its own fresh episode file: once with the planner's step
costs from the episodes (`--step-costs episodes`), once with them switched off
(`--step-costs off`, the episodes are still recorded). Then writes one markdown
report with, per arm: tasks, achieved, failed, the mean time of an achieved task
and of every task, over all tasks and over the tasks both arms ran (the same
variants, in the same order: the soak draws them from the seed and the task's
index), and how the grasps of cups went per hand, read from the episode file
with Python's own sqlite3 module.

    scripts/episodes-ab.py --spoac target/release/spoac --duration 4h --seed 1 \
        --world-faults weak-grip:left:cup:0.8@0s --out docs/episodes-ab
"""

import argparse
import json
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

ARMS = ("episodes", "off")


def run_arm(args, arm):
    out = Path(args.out) / arm
    out.mkdir(parents=True, exist_ok=True)
    db = out / "episodes.sqlite"
    for stale in out.glob("episodes.sqlite*"):
        stale.unlink()
    command = [
        args.spoac, "soak", "--duration", args.duration, "--seed", str(args.seed), "--clock", "virtual",
        "--faults", args.faults, "--world-faults", args.world_faults, "--episodes", str(db),
        "--step-costs", arm, "--out", str(out), "--format", "json",
    ]
    started = time.monotonic()
    done = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    wall = time.monotonic() - started
    if done.returncode not in (0, 1):
        sys.exit(f"{' '.join(command)} exited {done.returncode}")
    records = json.loads((out / "records.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    return {"command": command, "wall_s": wall, "tasks": records["tasks"], "summary": summary, "db": db}


def task_figures(tasks):
    achieved = [t for t in tasks if t["outcome"] == "achieved"]
    mean = lambda ts: sum(t["ended_s"] - t["started_s"] for t in ts) / len(ts) if ts else float("nan")
    return len(tasks), len(achieved), mean(achieved), mean(tasks)


def cup_grasps(db):
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
        rows = connection.execute(
            "select hand, outcome, count(*) from episodes where oac in ('grasp', 'grasp-from') "
            "and object_class = 'cup' group by hand, outcome"
        ).fetchall()
    by_hand = {}
    for hand, outcome, count in rows:
        by_hand.setdefault(hand, {})[outcome] = count
    return by_hand


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spoac", default="target/release/spoac")
    parser.add_argument("--duration", default="4h")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--faults", default="none")
    parser.add_argument("--world-faults", default="weak-grip:left:cup:0.8@0s")
    parser.add_argument("--out", default="episodes-ab")
    args = parser.parse_args()

    results = {arm: run_arm(args, arm) for arm in ARMS}
    common = min(len(r["tasks"]) for r in results.values())
    lines = [
        "# Episodic memory: the same soak with and without step costs",
        "",
        f"`{' '.join(sys.argv)}` — both arms in one run, on virtual time: seed {args.seed}, "
        f"{args.duration} of robot time each, process faults `{args.faults}`, world faults `{args.world_faults}` "
        "in every task. Each arm starts from an empty episode file.",
        "",
        "| arm | tasks | achieved | failed | achieved % | mean achieved task (s) | mean task (s) "
        f"| first {common} tasks: achieved | mean achieved (s) | wall (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for arm, r in results.items():
        n, ok, mean_ok, mean_all = task_figures(r["tasks"])
        _, ok_c, mean_ok_c, _ = task_figures(r["tasks"][:common])
        lines.append(
            f"| `--step-costs {arm}` | {n} | {ok} | {n - ok} | {100 * ok / n:.1f} | {mean_ok:.1f} | {mean_all:.1f} "
            f"| {ok_c} | {mean_ok_c:.1f} | {r['wall_s']:.0f} |"
        )
    lines += ["", "Grasps of cups (grasp, grasp-from) by hand, from each arm's episode file:", "",
              "| arm | hand | finished | failed | stopped |", "|---|---|---|---|---|"]
    for arm, r in results.items():
        for hand, counts in sorted(cup_grasps(r["db"]).items(), key=lambda kv: str(kv[0])):
            lines.append(f"| `{arm}` | {hand} | {counts.get('finished', 0)} | {counts.get('failed', 0)} "
                         f"| {counts.get('stopped', 0)} |")
    lines += ["", "Verdicts of each arm's soak (its own report.md has the rest):", ""]
    for arm, r in results.items():
        failed = [i for i in r["summary"]["invariants"] if i["verdict"] == "fail"]
        if not failed:
            lines.append(f"* `{arm}`: every invariant passes")
        for invariant in failed:
            lines.append(f"* `{arm}`: **{invariant['name']}** fails: {invariant['detail']}")
    report = Path(args.out) / "report.md"
    report.write_text("\n".join(lines) + "\n")
    print(report.read_text())


if __name__ == "__main__":
    main()

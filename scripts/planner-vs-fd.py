#!/usr/bin/env python3
"""Opt-in comparison of `spoac plan` with Fast Downward on the IPC benchmark set.

Installs PyPI `up-fast-downward` and `unified-planning` into a venv under
target/ (never committed), builds `spoac` in release mode, runs on every
instance (default 10 s each):

  * ours, satisficing   vs  Fast Downward `--alias lama-first`
  * ours, --optimal     vs  Fast Downward `astar(lmcut())`   (--optimal-subset N per domain)

validates every plan of ours twice, with our own validator (`spoac plan
--validate`, whose rejection counts as not answered) and with
unified-planning's sequential plan validator where it reads the domain, and
prints coverage, plan length and wall time side by side with the median ratio
ours/FD. Times are end-to-end wall clock of each process (FD includes its
Python translator, ours includes parsing and grounding).

    python3 scripts/planner-vs-fd.py [--time-limit 10] [--domains gripper,blocks] [--jobs 2]
"""

import argparse
import concurrent.futures as cf
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / "target" / "planner-vs-fd-venv"
PACKAGES = ["up-fast-downward", "unified-planning"]


def ensure_venv():
    py = VENV / "bin" / "python"
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    if not py.exists():
        print(f"creating venv {VENV}", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "-q", *PACKAGES], check=True)
    os.execv(str(py), [str(py), *sys.argv])


def fd_script():
    import up_fast_downward

    return Path(up_fast_downward.__file__).parent / "downward" / "fast-downward.py"


def run_ours(binary, domain, problem, limit, optimal, anytime=False):
    # --validate: our own validator replays every plan (exit 5 if it rejects it).
    cmd = [str(binary), "plan", str(domain), str(problem), "--time-limit", str(limit), "--validate"]
    if optimal:
        cmd.append("--optimal")
    if anytime:
        cmd.append("--anytime")
    t0 = time.monotonic()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=limit + 10)
    except subprocess.TimeoutExpired:
        return {"status": "timeout", "time": time.monotonic() - t0}
    dt = time.monotonic() - t0
    status = {0: "solved", 3: "unsolvable", 4: "timeout", 5: "rejected"}.get(p.returncode, f"error({p.returncode})")
    plan = [l for l in p.stdout.splitlines() if l.startswith("(")]
    cost = None
    m = re.search(r"^; cost = (-?\d+)", p.stdout, re.M)
    if m:
        cost = int(m.group(1))
    v = re.search(r"^; validation: (\S+)", p.stdout, re.M)
    own = v.group(1).rstrip(",") if v else None
    return {"status": status, "time": dt, "plan": plan, "cost": cost, "own": own, "stderr": p.stderr[-300:]}


def run_fd(domain, problem, limit, search):
    with tempfile.TemporaryDirectory() as tmp:
        plan_file = Path(tmp) / "plan"
        cmd = [sys.executable, str(fd_script()), "--plan-file", str(plan_file), "--overall-time-limit", f"{max(1, round(limit))}s"]
        if search == "lama-first":
            cmd += ["--alias", "lama-first", str(domain), str(problem)]
        else:
            cmd += [str(domain), str(problem), "--search", search]
        t0 = time.monotonic()
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=limit + 20, cwd=tmp)
        except subprocess.TimeoutExpired:
            return {"status": "timeout", "time": time.monotonic() - t0}
        dt = time.monotonic() - t0
        plans = sorted(Path(tmp).glob("plan*"))
        if p.returncode == 0 and plans:
            lines = plans[-1].read_text().splitlines()
            plan = [l for l in lines if l.startswith("(")]
            m = re.search(r"cost = (\d+)", plans[-1].read_text())
            return {"status": "solved", "time": dt, "plan": plan, "cost": int(m.group(1)) if m else len(plan)}
        status = {10: "unsolvable", 11: "unsolvable", 12: "unsolvable", 23: "timeout", 22: "memout"}.get(
            p.returncode, f"error({p.returncode})"
        )
        return {"status": status, "time": dt}


# unified-planning keeps global state (its environment, expression managers)
# that is not safe across threads: two validations at once (--jobs 2) gave
# spurious INAPPLICABLE_ACTION verdicts and KeyErrors on plans it accepts when
# run one at a time. One validation at a time, then.
_UP_LOCK = threading.Lock()


def validate_up(domain, problem, plan_lines):
    """Independent check with unified-planning; returns 'valid', 'INVALID …' or 'n/a …'."""
    with _UP_LOCK:
        return _validate_up(domain, problem, plan_lines)


def _validate_up(domain, problem, plan_lines):
    try:
        from unified_planning.engines import SequentialPlanValidator
        from unified_planning.engines.results import ValidationResultStatus
        from unified_planning.io import PDDLReader
        import unified_planning.shortcuts as ups

        ups.get_environment().credits_stream = None
        reader = PDDLReader()
        prob = reader.parse_problem(str(domain), str(problem))
        with tempfile.NamedTemporaryFile("w", suffix=".plan", delete=False) as f:
            f.write("\n".join(plan_lines) + "\n")
            name = f.name
        plan = reader.parse_plan(prob, name)
        os.unlink(name)
        res = SequentialPlanValidator().validate(prob, plan)
        return "valid" if res.status == ValidationResultStatus.VALID else f"INVALID {res.reason}"
    except Exception as e:  # the validator does not read every IPC domain
        return f"n/a ({type(e).__name__})"


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench-dir", default="/work/shared/benchmarks/pddl")
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--domains", default="", help="comma-separated subset of domain folders")
    ap.add_argument("--jobs", type=int, default=1, help="instances run in parallel (timing gets noisier)")
    ap.add_argument("--optimal-subset", type=int, default=3, help="smallest N instances per domain for the optimal comparison (0: skip)")
    ap.add_argument("--anytime", action="store_true",
                    help="also run ours with --anytime (same time limit) and compare its plan lengths with lama-first's")
    ap.add_argument("--no-validate", action="store_true", help="skip unified-planning's validation (ours always runs)")
    ap.add_argument("--skip-build", action="store_true")
    args = ap.parse_args()
    ensure_venv()

    if not args.skip_build:
        subprocess.run(["cargo", "build", "--release", "-p", "spoac"], cwd=ROOT, check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    binary = target / "release" / "spoac"
    bench = Path(args.bench_dir)
    wanted = set(filter(None, args.domains.split(",")))
    domains = sorted(d for d in bench.iterdir() if d.is_dir() and (not wanted or d.name in wanted))

    jobs = []
    for d in domains:
        probs = sorted(p for p in d.glob("*.pddl") if p.name != "domain.pddl")
        by_size = sorted(probs, key=lambda p: p.stat().st_size)
        opt = set(by_size[: args.optimal_subset])
        for p in probs:
            jobs.append((d, p, p in opt))

    def one(job):
        d, p, do_opt = job
        dom = d / "domain.pddl"
        r = {"domain": d.name, "problem": p.name}
        r["ours"] = run_ours(binary, dom, p, args.time_limit, False)
        r["lama"] = run_fd(dom, p, args.time_limit, "lama-first")
        if args.anytime:
            r["ours_any"] = run_ours(binary, dom, p, args.time_limit, False, anytime=True)
        if do_opt:
            r["ours_opt"] = run_ours(binary, dom, p, args.time_limit, True)
            r["lmcut"] = run_fd(dom, p, args.time_limit, "astar(lmcut())")
        if not args.no_validate and r["ours"]["status"] == "solved":
            r["valid"] = validate_up(dom, p, r["ours"]["plan"])
        if not args.no_validate and r.get("ours_any", {}).get("status") == "solved":
            r["valid_any"] = validate_up(dom, p, r["ours_any"]["plan"])
        if not args.no_validate and r.get("ours_opt", {}).get("status") == "solved":
            r["valid_opt"] = validate_up(dom, p, r["ours_opt"]["plan"])
        return r

    results = []
    with cf.ThreadPoolExecutor(max_workers=args.jobs) as ex:
        for r in ex.map(one, jobs):
            o, l = r["ours"], r["lama"]
            line = (
                f"{r['domain']:<26} {r['problem']:<28} ours {o['status']:<10} {o['time']:6.2f}s "
                f"len {len(o.get('plan', [])) if o['status'] == 'solved' else '-':>4} | lama {l['status']:<10} {l['time']:6.2f}s "
                f"len {len(l.get('plan', [])) if l['status'] == 'solved' else '-':>4}"
            )
            if "ours_any" in r:
                a = r["ours_any"]
                line += f" | anytime {a['status']:<10} len {len(a.get('plan', [])) if a['status'] == 'solved' else '-':>4}"
            if "ours_opt" in r:
                oo, lm = r["ours_opt"], r["lmcut"]
                line += f" | opt {oo['status']:<10} {oo['time']:6.2f}s c {oo.get('cost')} | lmcut {lm['status']:<10} {lm['time']:6.2f}s c {lm.get('cost')}"
            if "valid" in r:
                line += f" | {r['valid']}"
            if "valid_opt" in r:
                line += f" / {r['valid_opt']}"
            if "valid_any" in r:
                line += f" / anytime {r['valid_any']}"
            print(line, flush=True)
            results.append(r)

    def answered(x):
        return x["status"] in ("solved", "unsolvable")

    print()
    print(f"{'domain':<26} {'n':>3} {'ours':>5} {'lama':>5} {'len ratio':>9} {'time ratio':>10}   (median ours/lama over instances both solved)")
    all_t, all_l = [], []
    tot = [0, 0, 0]
    for d in sorted({r["domain"] for r in results}):
        rs = [r for r in results if r["domain"] == d]
        co = sum(answered(r["ours"]) for r in rs)
        cl = sum(answered(r["lama"]) for r in rs)
        both = [r for r in rs if r["ours"]["status"] == "solved" and r["lama"]["status"] == "solved"]
        tr = [r["ours"]["time"] / max(r["lama"]["time"], 1e-3) for r in both]
        lr = [len(r["ours"]["plan"]) / max(len(r["lama"]["plan"]), 1) for r in both if r["lama"]["plan"]]
        all_t += tr
        all_l += lr
        tot = [tot[0] + len(rs), tot[1] + co, tot[2] + cl]
        print(f"{d:<26} {len(rs):>3} {co:>5} {cl:>5} {median(lr):>9.2f} {median(tr):>10.2f}")
    print(f"{'TOTAL':<26} {tot[0]:>3} {tot[1]:>5} {tot[2]:>5} {median(all_l):>9.2f} {median(all_t):>10.2f}")
    anytime = [r for r in results if "ours_any" in r]
    if anytime:
        both = [r for r in anytime if r["ours_any"]["status"] == "solved" and r["lama"]["status"] == "solved"]
        lr = [len(r["ours_any"]["plan"]) / max(len(r["lama"]["plan"]), 1) for r in both if r["lama"]["plan"]]
        co = sum(answered(r["ours_any"]) for r in anytime)
        print(f"anytime: {len(anytime)} instances, ours --anytime answered {co}, median plan-length ratio ours --anytime / lama-first {median(lr):.2f} over {len(lr)} both solved")
    invalid = [r for r in results if any(r.get(k, "").startswith("INVALID") for k in ("valid", "valid_opt", "valid_any"))]
    checked = [r for r in results if r.get("valid") == "valid" or r.get("valid_opt") == "valid"]
    na = [r for r in results if r.get("valid", "").startswith("n/a")]
    print(f"validation (unified-planning): {len(checked)} valid, {len(invalid)} invalid, {len(na)} not checkable")
    # Our validator ran on every plan of ours (--validate); a rejected plan
    # exits 5 and counts as not answered above.
    runs = [r[k] for r in results for k in ("ours", "ours_any", "ours_opt") if k in r]
    own_valid = sum(x.get("own") == "valid" for x in runs)
    own_rejected = [x for x in runs if x["status"] == "rejected" or (x["status"] == "solved" and x.get("own") != "valid")]
    print(f"validation (ours, every plan of ours): {own_valid} valid, {len(own_rejected)} rejected or unchecked")
    opt = [r for r in results if "ours_opt" in r]
    if opt:
        co = sum(answered(r["ours_opt"]) for r in opt)
        cl = sum(answered(r["lmcut"]) for r in opt)
        both = [r for r in opt if r["ours_opt"]["status"] == "solved" and r["lmcut"]["status"] == "solved"]
        same = sum(r["ours_opt"]["cost"] == r["lmcut"]["cost"] for r in both)
        tr = [r["ours_opt"]["time"] / max(r["lmcut"]["time"], 1e-3) for r in both]
        print(f"optimal: {len(opt)} instances, ours {co}, astar(lmcut) {cl}, equal cost on {same}/{len(both)} both solved, median time ratio {median(tr):.2f}")
    for r in invalid:
        print(f"INVALID: {r['domain']}/{r['problem']}: {r.get('valid')} {r.get('valid_opt', '')} {r.get('valid_any', '')}")


if __name__ == "__main__":
    main()

"""The planner's own edges, this install against another, in the same run: per motion check, what OMPL's
motion validator pays (held-tool and transit edges), and whether every verdict is the same.

    python scripts/bench_edges.py --baseline PYTHON [--label 'release 0.13.1'] [--cell config/cells/dual_ur3.yaml]
        [--goals 3,5+2] [--seed 1] [--rounds 15] [--report docs/performance.md]

Each install plans the goals once (proposed mode, the seed given) while recording every edge its evaluators
take (``verdict`` and ``edge`` calls: the validator's, the motion search's, the densified paths'), then checks the
recorded edges again as its motion validator does (``verdict`` where the install has
it, else ``edge``), once per round.  Both run as long-lived workers, one round each in turn, the first one
alternating, so that a load change hits both; a figure is the median over the rounds of the mean per edge.
The two must record the same edges (the same plans) and give each the same verdict and end accumulators.  The
last columns: how many collision pairs each install's bounds keep over a whole edge whose cable passes (the union
over its states; since 0.15 Coal sees, state by state, only those whose boxes overlap in that state).
"""

from __future__ import annotations

import argparse
import datetime
import gc
import hashlib
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import planner_edges  # beside this script

KINDS = planner_edges.KINDS


def worker(cell_path: str, goals: list[list[int]], seed: int) -> None:
    """Record the edges of the plans, print their verdicts, then time one pass over them per line read."""
    from tetherplan.cell.workcell import WorkCell

    cell = WorkCell.from_file(cell_path)
    recorded = planner_edges.record(cell, goals, seed, cell_path)  # the cell's own benchmark poses

    def validate(evaluator, q1, q2, start):
        if hasattr(evaluator, "verdict"):  # since 0.14: the validator's own call
            result = evaluator.verdict(q1, q2, start)
            return bool(result.valid), [float(a) for a in result.end_accumulators] if result.valid else None
        result = evaluator.edge(q1, q2, start)
        len(result.path)  # what the validator read of it: the number of states ...
        return bool(result.valid), [float(a) for a in result.path.end_accumulators] if result.valid else None  # ... and the end

    import tetherplan

    print(json.dumps({
        "version": tetherplan.__version__,
        "digest": {kind: digest(edges) for kind, edges in recorded.items()},
        "verdicts": {kind: [validate(*edge) for edge in edges] for kind, edges in recorded.items()},
        "pairs": {kind: pairs_to_coal(kind, edges) for kind, edges in recorded.items()},
    }), flush=True)  # fmt: skip
    for _ in sys.stdin:
        times = {}
        for kind, edges in recorded.items():
            gc.collect()
            gc.disable()  # a collection that falls in one install's pass and not the other's is noise, not cost
            t0 = time.perf_counter()
            for edge in edges:
                validate(*edge)
            times[kind] = (time.perf_counter() - t0) / max(len(edges), 1)
            gc.enable()
        print(json.dumps(times), flush=True)


def digest(edges: list) -> str:
    """What identifies the recorded edges: their ends and start accumulators, in order."""
    h = hashlib.sha256()
    for _, q1, q2, start in edges:
        h.update(q1.tobytes() + q2.tobytes() + np.asarray(start, float).tobytes())
    return h.hexdigest()


def pairs_to_coal(kind: str, edges: list) -> float:
    """The mean number of pairs the compiled bounds keep for an edge whose cable passes, all the states after the
    first bounded at once (before 0.15 all of them reached Coal's narrow phase in every state)."""
    counts = []
    for evaluator, q1, q2, start in edges:
        if kind == "held":
            *_, cable_ok, columns, lengths_ok = evaluator.kernel.motion(q1, q2, np.asarray(start, float), True)
        else:
            _, columns, lengths_ok = evaluator.kernel.motion(q1, q2)
            cable_ok = True
        if cable_ok and lengths_ok and columns.shape[1]:
            counts.append(int(evaluator.checker.bounds.overlapping(columns).sum()))
    return float(np.mean(counts)) if counts else 0.0


class Worker:
    """One install's worker process: its first report (what it recorded), then one round per :meth:`round`."""

    def __init__(self, python: str, args: argparse.Namespace):
        self.python, self.errors = python, tempfile.TemporaryFile("w+")  # a file, not a pipe nobody drains
        command = [python, __file__, "--worker", "--cell", args.cell, "--goals", args.goals, "--seed", str(args.seed)]
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.errors, text=True)
        self.first = self._read()

    def _read(self) -> dict:
        line = self.process.stdout.readline()
        if not line:
            self.errors.seek(0)
            last = (self.errors.read().strip().splitlines() or ["(no output)"])[-1]
            sys.exit(f"bench_edges: error: {self.python} exited {self.process.wait()}: {last}")
        return json.loads(line)

    def round(self) -> dict:
        self.process.stdin.write("go\n")
        self.process.stdin.flush()
        return self._read()

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()


def parse_goals(text: str) -> list[list[int]]:
    try:
        return [[int(g) for g in part.split("+")] for part in text.split(",")]
    except ValueError:
        sys.exit(f"bench_edges: error: --goals: expected benchmarks like 3,5+2, got {text!r}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", help="the Python interpreter of the other installation")
    parser.add_argument("--label", default="baseline", help="the baseline's name in the report")
    parser.add_argument("--cell", default="config/cells/dual_ur3.yaml")
    parser.add_argument("--goals", default="3,5+2", help="the benchmarks planned for their edges, comma-separated (5+2: goal 5, then 2)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--report", type=Path, help="markdown file whose section for this cell and baseline is rewritten")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    goals = parse_goals(args.goals)
    if args.worker:
        worker(args.cell, goals, args.seed)
        return
    if not args.baseline:
        parser.error("--baseline: give the Python interpreter of the installation to compare against")
    if args.rounds < 1:
        parser.error("--rounds: must be at least 1")
    if not Path(args.cell).is_file():
        parser.error(f"--cell: {args.cell} is not a file")
    workers = {"this": Worker(sys.executable, args), "baseline": Worker(args.baseline, args)}
    ours, theirs = workers["this"].first, workers["baseline"].first
    for kind in KINDS:
        if ours["digest"][kind] != theirs["digest"][kind]:
            sys.exit(f"bench_edges: error: the two installs checked different {kind} edges (their plans differ): nothing to compare")
    times = {name: {kind: [] for kind in KINDS} for name in workers}
    for r in range(args.rounds):
        for name in ("this", "baseline") if r % 2 == 0 else ("baseline", "this"):
            for kind, seconds in workers[name].round().items():
                times[name][kind].append(seconds)
    for worker_ in workers.values():
        worker_.close()
    text = report(args, ours, theirs, times)
    print(text)
    if args.report:
        from tetherplan.bench.report import update_marked

        tag = f"edges-{Path(args.cell).stem}-" + re.sub(r"[^a-z0-9]+", "-", args.label.lower()).strip("-")
        update_marked(args.report, text, tag)


def report(args: argparse.Namespace, ours: dict, theirs: dict, times: dict) -> str:
    rows = [
        f"Generated by `python scripts/bench_edges.py --baseline PYTHON --label '{args.label}' --cell {args.cell} --goals {args.goals}"
        f" --seed {args.seed} --rounds {args.rounds}` on {datetime.date.today()} (tetherplan {ours['version']} against"
        f" {theirs['version']}), one worker at a time on a {os.cpu_count()}-core {platform.machine()} machine: every edge the"
        f" planner's evaluators take while planning benchmarks {args.goals} (seed {args.seed}: the motion validator's, the"
        " motion search's and the densified paths'), the same in both, checked again as OMPL's motion validator checks one;"
        " the median over the alternating rounds of the mean µs per edge.",
        "",
        f"| edges | count | valid | this one µs | {args.label} µs | {args.label} / this one | the rounds' ratios | same verdicts "
        f"| pairs kept per edge, this one | {args.label} |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for kind in KINDS:
        a, b = ours["verdicts"][kind], theirs["verdicts"][kind]
        if not a:
            rows.append(f"| {kind} | 0 | — | — | — | — | — | — | — | — |")
            continue
        same = sum(x == y for x, y in zip(a, b))
        t_this, t_base = (1e6 * float(np.median(times[name][kind])) for name in ("this", "baseline"))
        paired = np.array(times["baseline"][kind]) / np.array(times["this"][kind])  # each round's pair, one right after the other
        name = "held-tool" if kind == "held" else "transit"
        rows.append(
            f"| {name} | {len(a)} | {sum(v for v, _ in a)} | {t_this:.1f} | {t_base:.1f} | {t_base / t_this:.2f}× "
            f"| {paired.min():.2f}–{paired.max():.2f}× | {same} of {len(b)} | {ours['pairs'][kind]:.1f} | {theirs['pairs'][kind]:.1f} |"
        )
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    main()

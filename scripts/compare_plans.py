"""Behaviour unchanged: every plan of the 8 benchmarks x seeds, per shipped cell, written once and compared.

Run it on the code before a change with ``--write DIR`` and on the code after it with ``--against DIR``: each
plan is made through the public API (``tetherplan.plan_task``, ``tetherplan.write_plan``) and compared as its
file, waypoint for waypoint and sample for sample, with the wall-clock fields (``planning_time_s``, ``timing``)
left out and the files it names taken from the checkout's root on (the same cell file in two checkouts is one
cell).  A recording of an older plan format is read with this release's own reader and written again first, so
a renamed key is not a difference; everything the reader carries over is compared.  Exit code 1 names every plan
that differs and the first key where it does.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

import tetherplan as tp

BENCHMARKS = ("1", "2", "3", "4", "5", "5,2", "1,3", "4,3")
CELLS = ("config/cells/dual_ur3.yaml", "config/cells/baxter.yaml", "config/cells/baxter_stock_grippers.yaml")
WALL_CLOCK = ("planning_time_s", "timing")
CHECKOUT_FILE = re.compile(r"^/.*?/(config|urdf)/")  # an absolute path into a checkout's config/ or urdf/


def relocated(value):
    """The JSON value with every absolute path into a checkout's config/ or urdf/ made relative to the checkout."""
    if isinstance(value, dict):
        return {k: relocated(v) for k, v in value.items()}
    if isinstance(value, list):
        return [relocated(v) for v in value]
    return CHECKOUT_FILE.sub(r"\1/", value) if isinstance(value, str) else value


def plan_file(cell: str, benchmark: str, seed: int) -> dict:
    task = tp.task_for_goals([int(g) for g in benchmark.split(",")], cell)
    plan = tp.plan_task(task, mode="proposed", seed=seed)
    with tempfile.TemporaryDirectory() as tmp:
        data = json.loads(tp.write_plan(plan, Path(tmp) / "plan.json").read_text())
    return relocated({k: v for k, v in data.items() if k not in WALL_CLOCK})


def recorded(path: Path) -> dict:
    """A recorded plan as this release writes it: read by ``plan_from_json`` (the wall clock put back as zeros) and
    serialised again, when its format is older than today's."""
    from tetherplan.io.plan_file import plan_from_json, plan_to_json
    from tetherplan.model.plan import FORMAT_VERSION

    data = json.loads(path.read_text())
    if data["format_version"] != FORMAT_VERSION:
        data = plan_to_json(plan_from_json({**data, "planning_time_s": 0.0, "timing": {}}))
        # The task is echoed as it was written; release 0.10 writes a benchmark task's cell file as "cell", not "scene".
        if "scene" in data["task"]:
            data["task"]["cell"] = data["task"].pop("scene")
    return relocated({k: v for k, v in data.items() if k not in WALL_CLOCK})


def first_difference(a, b, where: str = "") -> str | None:
    """The first key path where two JSON values differ (None: equal)."""
    if type(a) is not type(b):
        return where or "(root)"
    if isinstance(a, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                return f"{where}.{key}"
            found = first_difference(a[key], b[key], f"{where}.{key}")
            if found:
                return found
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{where} (length {len(a)} vs {len(b)})"
        return next((d for k, (x, y) in enumerate(zip(a, b)) if (d := first_difference(x, y, f"{where}[{k}]"))), None)
    return None if a == b else where


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="directory to write the plans into (the code before the change)")
    group.add_argument("--against", type=Path, help="directory of plans to compare with (written before the change)")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--cells", default=",".join(CELLS))
    args = parser.parse_args()
    differ, count = [], 0
    for cell in args.cells.split(","):
        for benchmark in BENCHMARKS:
            for seed in range(args.seeds):
                name = f"{Path(cell).stem}_{benchmark.replace(',', '+')}_{seed}.json"
                data = plan_file(cell, benchmark, seed)
                count += 1
                if args.write:
                    args.write.mkdir(parents=True, exist_ok=True)
                    (args.write / name).write_text(json.dumps(data))
                    continue
                where = first_difference(recorded(args.against / name), data)
                if where:
                    differ.append(f"{name}: differs at {where}")
    if args.write:
        print(f"{count} plans written to {args.write}")
        return 0
    print(f"{count - len(differ)} of {count} plans identical to {args.against}", *differ, sep="\n")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())

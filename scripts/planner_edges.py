"""The edges a plan's evaluators take, recorded while it plans: for the scripts that time them again
(``bench_validity.py``, ``bench_edges.py``), in this install or an earlier one (before 0.14 without ``verdict``)."""

from __future__ import annotations

import numpy as np

KINDS = ("held", "transit")


def record(cell, goals: list[list[int]], seed: int, cell_path=None) -> dict[str, list[tuple]]:
    """Plan each benchmark (proposed mode) in ``cell`` and return, per kind of edge, every (evaluator, q1, q2, start)
    its evaluators' ``edge`` and ``verdict`` took: the motion validator's, the motion search's, the densified paths'.
    ``cell_path``: the cell file whose benchmark poses the tasks take (None: the default cell's)."""
    from tetherplan.io.task_file import task_for_goals
    from tetherplan.motion import evaluators as ev
    from tetherplan.regrasp.planner import plan_task

    recorded = {kind: [] for kind in KINDS}
    classes = {"held": ev.HeldToolEvaluator, "transit": ev.TransitEvaluator}
    originals = {(kind, name): vars(cls)[name] for kind, cls in classes.items() for name in ("edge", "verdict") if name in vars(cls)}

    def recording(kind, method):
        def check(self, q1, q2, start=(0.0, 0.0, 0.0), *args, **kwargs):
            recorded[kind].append((self, np.array(q1, float), np.array(q2, float), tuple(start)))
            return method(self, q1, q2, start, *args, **kwargs)

        return check

    for (kind, name), method in originals.items():
        setattr(classes[kind], name, recording(kind, method))
    try:
        for g in goals:
            plan_task(task_for_goals(g, cell_path), "proposed", seed, None, cell)
    finally:
        for (kind, name), method in originals.items():
            setattr(classes[kind], name, method)
    return recorded

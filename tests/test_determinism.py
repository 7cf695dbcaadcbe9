"""Same task, seed and cell: the same plan file (but for the time field), under load and any hash seed."""

import json
import os
import subprocess
import sys


def test_same_plan_under_load_and_different_hash_seeds(tmp_path):
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        runs = []
        for k, hash_seed in enumerate(("0", "1", "12345")):
            env = {**os.environ, "PYTHONHASHSEED": hash_seed}
            out = tmp_path / f"plan{k}.json"
            cmd = [sys.executable, "-m", "tetherplan.cli", "plan", "--goal", "5,2", "--seed", "3", "--out", str(out)]
            runs.append((subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True), out))
        for proc, _ in runs:
            assert proc.wait(timeout=300) == 0, proc.stderr.read()
    finally:
        for b in burners:
            b.kill()
    texts = []
    for _, out in runs:
        data = json.loads(out.read_text())
        data.pop("planning_time_s"), data.pop("timing")  # wall-clock seconds
        texts.append(json.dumps(data, sort_keys=True))
    assert texts[0] == texts[1] == texts[2]

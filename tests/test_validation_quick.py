"""The validation scripts run: validation/fem_transition.py --quick end to end (about 60-90 s on one core)."""

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_fem_transition_quick_runs_and_writes_finite_sigma_F():
    out = ROOT / "docs" / "figures" / "fem_transition_quick.json"
    start = time.time()
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "validation/fem_transition.py", "--quick"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, f"exit code {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    assert out.exists()
    # written by this run, not left over from an earlier one
    assert out.stat().st_mtime >= start - 1.0
    doc = json.loads(out.read_text())
    assert doc["rows"], "no runs in the quick json"
    for row in doc["rows"]:
        assert "error" not in row, row.get("error")
        assert row["sigma_F_N"] is not None and math.isfinite(row["sigma_F_N"]), row["phi0"]

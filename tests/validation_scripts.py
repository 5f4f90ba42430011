"""Running the validation scripts as a user would, for the --quick tests (tests/test_validation_*quick.py).

Each script is run as a subprocess from the repository root; scripts that take --out write into a
temporary folder, the others write their ``*_quick.*`` files under docs/figures/, and a test reads back
only what its own run wrote.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"


def run_script(*args, timeout=1200):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"exit code {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def fresh_json(path, start):
    assert path.exists(), path
    assert path.stat().st_mtime >= start - 1.0, f"{path} was not written by this run"
    return json.loads(path.read_text())


def quick_variants(script, names):
    """Run a variant study's --quick mode; its runs by variant name, after checking they are ``names``."""
    start = time.time()
    run_script(f"validation/{script}.py", "--quick")
    doc = fresh_json(FIG / f"{script}_quick.json", start)
    runs = {r["variant"]: r for r in doc["runs"]}
    assert sorted(runs) == sorted(names)
    return runs, doc

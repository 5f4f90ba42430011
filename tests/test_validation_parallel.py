"""validation/parallel.py: a study's worker processes end with the study, however it is stopped."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _children(pid):
    """The pids whose parent is ``pid`` (from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's prctl")
def test_workers_end_when_the_study_is_killed():
    """Two workers each running a 60 s task; SIGTERM to the study (what ``kill`` and ``pkill`` send, which
    the pool cannot catch) must end both within a few seconds instead of leaving them to finish."""
    code = ("import sys, time; sys.path.insert(0, 'validation'); import parallel; "
            "list(parallel.completed(time.sleep, [(60,), (60,)], 2))")
    study = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    try:
        workers = []
        for _ in range(200):  # the spawned workers import the interpreter afresh: allow up to 20 s
            workers = [c for c in _children(study.pid) if _alive(c)]
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        time.sleep(1.0)  # past the workers' initializer
        workers = [c for c in _children(study.pid) if _alive(c)]
        assert len(workers) >= 2, workers  # the two workers (and the pool's resource tracker)
        os.kill(study.pid, signal.SIGTERM)
        study.wait(timeout=10)
        deadline = time.time() + 10
        while time.time() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers), [w for w in workers if _alive(w)]
    finally:
        if study.poll() is None:
            study.kill()


@pytest.mark.parametrize("jobs", [1, 2])
def test_progress_bar_moves_within_the_runs(tmp_path, jobs):
    """The study's bar over its runs moves as the runs report their steps (in this process, or through the
    workers' queue): two runs each reporting four quarters must show fractional counts between 0 and 2 on the
    way, end at 2/2, and return both results."""
    (tmp_path / "quarters.py").write_text(
        "import time\nimport parallel\n\n\ndef quarters(x):\n    for _ in range(4):\n"
        "        parallel.report(0.25)\n        time.sleep(0.6)\n    return x\n")
    code = (f"import sys; sys.path[:0] = ['validation', {str(tmp_path)!r}]; import parallel, quarters; "
            f"print(sorted(r for _, r in parallel.completed(quarters.quarters, [(1,), (2,)], {jobs}, progress=True)))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[1, 2]"
    counts = [float(m) for m in re.findall(r"\| (\d+(?:\.\d+)?)/2 \[", proc.stderr)]
    assert any(0 < c < 2 and c != 1 for c in counts), counts  # a fraction of a run, reported from inside it
    assert counts == sorted(counts) and counts[-1] == 2.0, counts

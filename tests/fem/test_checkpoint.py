"""FEM checkpoints (fem.checkpoint_every, fem.resume): a run killed after a checkpoint and resumed gives the
record of the uninterrupted run to the last bit, fields included; a finished run is extended; a checkpoint
of another scene or time step is refused before anything is written."""

import meshio
import numpy as np
import pytest

from csplow import load_scene
from csplow.errors import InputError
from csplow.fem import run

STEPS, DT = 16, 0.05  # d/v: 16 steps of a coarse plow, checkpoints every 4 and fields every 6


class Killed(Exception):
    pass


class Record:
    """on_step with a checkpoint state: the force of every step; raises Killed at step ``kill``, as a kill would."""

    def __init__(self, kill=None):
        self.F, self.kill = [], kill

    def __call__(self, step):
        if step.n == self.kill:
            raise Killed
        self.F.append(step.info["F_x"])

    def checkpoint_state(self):
        return self.F

    def restore(self, value):
        self.F = list(value)


def scene(steps=STEPS, **values):
    sc = load_scene("paper-bulk")
    d = sc.plate.depth
    return sc.with_values({"model": "fem", "fem.mesh_h": 0.2, "fem.time_step": DT, "drag.distance": steps * DT * d,
                           "fem.checkpoint_every": 4 * DT, "fem.output_interval": 6 * DT, "fem.initial_outer": 3,
                           **values})


def fields(folder):
    with meshio.xdmf.TimeSeriesReader(str(folder / "fem_fields.xdmf")) as r:
        r.read_points_cells()
        return [r.read_data(k) for k in range(r.num_steps)]


def same_fields(a, b):
    return len(a) == len(b) and all(
        ta == tb and all(np.array_equal(ca[k][0], cb[k][0]) for k in ca) and all(
            np.array_equal(pa[k], pb[k]) for k in pa) for (ta, pa, ca), (tb, pb, cb) in zip(a, b))


def same_record(ra, rb):
    return (np.array_equal(ra.F_x, rb.F_x) and np.array_equal(ra.F_z, rb.F_z)
            and np.array_equal(ra.theta_deg, rb.theta_deg, equal_nan=True) and np.array_equal(ra.eta_m, rb.eta_m)
            and ra.delta_A_over_AP == rb.delta_A_over_AP
            and ra.extra["iterations_per_step"] == rb.extra["iterations_per_step"])


@pytest.mark.parametrize("values", [{}, {"fem.rheology": "nonlocal"}, {"fem.top": "moving"},
                                    {"fem.coupling": "midpoint", "fem.transport": "muscl"}],
                         ids=["local-fixed", "nonlocal", "moving-top", "midpoint"])
def test_a_killed_run_resumes_to_the_uninterrupted_record_bit_for_bit(tmp_path, values):
    sc = scene(**values)
    whole = Record()
    ra = run(sc, out_dir=tmp_path / "a", on_step=whole)
    with pytest.raises(Killed):  # killed at step 11: the last checkpoint holds step 8
        run(sc, out_dir=tmp_path / "b", on_step=Record(kill=11))
    # what the killed run wrote is readable as it is: its outputs at steps 0 and 6
    assert len(fields(tmp_path / "b")) == 2
    resumed = Record()
    rb = run(sc.with_values({"fem.resume": True}), out_dir=tmp_path / "b", on_step=resumed)
    assert same_record(ra, rb)
    assert resumed.F == whole.F and len(whole.F) == STEPS + 1
    assert same_fields(fields(tmp_path / "a"), fields(tmp_path / "b"))
    assert len(list((tmp_path / "b").glob("fem_snapshot_*.png"))) == 3  # steps 0, 6, 12
    # the mass balance closes over the two parts as over one (to round-off, as for one run)
    assert rb.extra["solid_mass_balance_defect"] < 1e-12


def test_a_finished_run_is_extended_to_the_longer_run(tmp_path):
    run(scene(), out_dir=tmp_path / "a")  # its last checkpoint holds the last step
    longer = scene(steps=STEPS + 4)
    extended = run(longer.with_values({"fem.resume": True}), out_dir=tmp_path / "a")
    direct = run(longer)
    assert extended.F_x.size == STEPS + 5 and same_record(extended, direct)


def test_resume_refuses_a_checkpoint_it_cannot_continue(tmp_path):
    out = tmp_path / "a"
    run(scene(steps=16), out_dir=out)
    before = sorted((p.name, p.stat().st_mtime_ns) for p in out.iterdir())
    cases = [({"material.phi0": 0.6}, "different scene"),
             # a drag of 12 steps' length is run in 16 shorter ones
             ({"drag.distance": 12 * DT * load_scene("paper-bulk").plate.depth}, "time step"),
             ({"fem.max_steps": 10}, "beyond this run's 10 steps")]
    for values, words in cases:
        with pytest.raises(InputError, match=words):
            run(scene(steps=16, **{"fem.resume": True, **values}), out_dir=out)
    assert sorted((p.name, p.stat().st_mtime_ns) for p in out.iterdir()) == before  # nothing rewritten
    (out / "fem_checkpoint.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a readable FEM checkpoint"):
        run(scene(steps=16, **{"fem.resume": True}), out_dir=out)

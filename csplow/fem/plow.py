"""The time-dependent quasi-static plow: ALG2 velocity-pressure step + upwind phi transport.

Units inside: lengths d, speeds v, times d/v, stresses rho_s g d; converted to SI at the end.
Each step: (1) solve the quasi-static flow for the current phi (warm start from the previous step),
(2) carry phi with the step's face fluxes (CFL sub-steps), (3) record force, band angle, front.
With ``fem.top = "moving"`` step (2) also moves the surface by the kinematic condition, moves the mesh
(ALE, :mod:`csplow.fem.surface`), carries phi with the GCL-consistent fluxes and rebuilds the
operators (and the one factorisation) on the moved mesh before the next solve.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from csplow.errors import InputError, SimulationError
from csplow.results import RunResult
from csplow.scene import same_run_scene

from . import alg2
from .alg2 import ALG2, HeldPressure
from .band import Z_LINE, front_near
from .coupling import midpoint_corrector, predictor_dt
from .fluidity import Fluidity, FluidityDG
from .law import Law
from .problem import PlowProblem
from .transport import Transport

MIN_STEPS = 16
CHECKPOINT = "fem_checkpoint.npz"


class HelmholtzFilter:
    """The packings seen by the law when ``fem.filter_length`` > 0 (a length scale for the softening of
    dense material; the transported phi itself stays conservative): called with the element packing, it
    returns (phi_friction, phi_dilatancy), the packings seen by mu_eff and by tan psi,

        phi_friction = m phi_bar + (1 - m) phi,   phi_bar = (1 - l^2 Laplacian)^-1 phi,
        phi_dilatancy = phi_bar ("filtered", the default) or phi ("local": ``fem.filter_dilatancy``),

    phi_bar on continuous P1 with natural boundary conditions, returned as element means; m =
    ``fem.filter_weight``. With m = 1 and the filtered dilatancy both see the plain implicit-gradient
    filter, which regularises softening only partly: the softening zone can still shrink to the elements
    (Jirásek & Rolshoven, Int. J. Eng. Sci. 41, 2003), and a band narrower than l dilates past phi_eq,
    since the filtered packing it sees is still denser. m > 1 is Vermeer & Brinkgreve's (1994)
    over-nonlocal variable: a band that dilates more than its surroundings is stronger than its mean
    packing says, so its softening spreads over a zone of width ~ l sqrt(m - 1). As there, only the
    strength sees it; the softening variable evolves locally ("local": phi relaxes to phi_eq itself) or
    with the filtered one. A dilatancy driven by phi_friction instead would make phi anti-diffusive, a
    mode cos(kx) growing at (m - 1 - m/(1 + l^2 k^2)) phi K gamma_dot, fastest on the elements
    (measured: phi spread to 0.27–0.77 within 0.1 d of plate travel). All keep the integral of phi: the
    filter's natural boundary conditions conserve it, and the weights sum to one.

    >>> import numpy as np
    >>> from skfem import MeshTri
    >>> mesh = MeshTri().refined(3)
    >>> phi = np.full(mesh.t.shape[1], 0.6)
    >>> [bool(np.allclose(p, 0.6)) for p in HelmholtzFilter(mesh, 0.2, weight=2.0)(phi)]
    [True, True]
    """

    def __init__(self, mesh, length, weight=1.0, dilatancy="filtered"):
        from scipy.sparse.linalg import splu
        from skfem import Basis, BilinearForm, ElementTriP1
        from skfem.helpers import dot, grad

        self.basis = Basis(mesh, ElementTriP1())
        l2 = length**2

        @BilinearForm
        def a(u, v, w):
            return u * v + l2 * dot(grad(u), grad(v))

        self.lu = splu(a.assemble(self.basis).tocsc())
        t = mesh.t
        self.t = t
        area = 0.5 * np.abs((mesh.p[0, t[1]] - mesh.p[0, t[0]]) * (mesh.p[1, t[2]] - mesh.p[1, t[0]])
                            - (mesh.p[0, t[2]] - mesh.p[0, t[0]]) * (mesh.p[1, t[1]] - mesh.p[1, t[0]]))
        self.load_w = area / 3.0
        self.weight = weight
        self.local_dilatancy = dilatancy == "local"

    def __call__(self, phi_el):
        b = np.bincount(self.t.ravel(), weights=np.repeat((phi_el * self.load_w)[None, :], 3, axis=0).ravel(),
                        minlength=self.basis.N)
        phi_bar = self.lu.solve(b)[self.t].mean(axis=0)
        # m = 1 gives phi_bar exactly (1 x + 0 y = x in floating point): no special case
        friction = self.weight * phi_bar + (1.0 - self.weight) * phi_el
        return friction, (phi_el if self.local_dilatancy else phi_bar)


def band_geometry(prob, u, threshold):
    """Flow front x_f(z) per horizontal strip (largest x of elements whose lab-frame speed |u + e_x|
    exceeds ``threshold``), the band angle theta = atan(1/b) of the fit x_f = a + b z over
    -0.9 < z < -0.1, and x_f at half depth resolved inside the elements (csplow.fem.band.front_near: the
    velocity along z = -d/2 within 3 h of the strip's element value, which it keeps where nothing flows
    there or the window misses the front). Returns (theta_deg, x_half, speed_el).

    x_half is the record's eta, whose rate decides its stationary fraction: by whole elements it would move
    in steps of the centroid spacing (h/3 on the structured fine region), which reads as standing still
    wherever that spacing is within 5 % of 2 v dt (h = 0.025 d at dt = 0.004375 d/v: 9.6 % of a run
    whose resolved front stood still 2.8 %; docs/fem.md "The flow front η")."""
    D = prob.disc
    ux = np.stack([np.asarray(D.ub.interpolate(u))[k] for k in range(2)])  # (2, nel, nq)
    sp_ = np.sqrt((ux[0] + 1.0) ** 2 + ux[1] ** 2)
    speed = (sp_ * D.w).sum(1) / D.area
    flowing = speed > threshold
    zc, xc = prob.zc, prob.xc
    zs = np.linspace(-0.9, -0.1, 17)
    hz = max(prob.h, 0.025)
    xf = np.full(zs.size, np.nan)
    for k, z in enumerate(zs):
        sel = flowing & (np.abs(zc - z) < hz)
        if sel.any():
            xf[k] = xc[sel].max()
    ok = np.isfinite(xf)
    theta = np.nan
    if ok.sum() >= 4:
        b = np.polyfit(zs[ok], xf[ok], 1)[0]
        theta = np.degrees(np.arctan2(1.0, b)) if b > 0 else 90.0
    sel = flowing & (np.abs(zc - Z_LINE) < hz)
    x_half = xc[sel].max() if sel.any() else 0.0
    if sel.any():
        x_line = front_near(prob, u, x_half, threshold)
        x_half = x_line if math.isfinite(x_line) else x_half
    return theta, x_half, speed


def seeded_bed(prob, phi0, phi_c, angle_deg=0.0, width=0.25):
    """The initial packing per element: ``phi0`` everywhere, and with ``angle_deg`` > 0 a straight band of
    critical-state material (``phi_c``) of ``width`` (normal to it, in d) from the plate tip (0, -1) to the
    surface at the angle theta to the horizontal: the elements whose centroid lies above the tip and within
    width/2 of the line x = (z + 1) / tan(theta). This is the state the paper's cycle starts from (a dilated
    band cut at the tip), given to the continuum rather than left for it to form.

    >>> from csplow.fem.problem import PlowProblem
    >>> prob = PlowProblem(h=0.2)
    >>> phi = seeded_bed(prob, 0.63, 0.603, 45.0, 0.3)
    >>> sorted(set(phi.round(3).tolist()))
    [0.603, 0.63]
    """
    phi = np.full(prob.disc.nel, phi0)
    if angle_deg > 0.0:
        th = np.radians(angle_deg)
        dist = np.abs(prob.xc * np.sin(th) - (prob.zc + 1.0) * np.cos(th))
        phi[(dist < 0.5 * width) & (prob.zc > -1.0)] = phi_c
    return phi


def _settings(scene):
    f = scene.fem
    d = scene.plate.depth
    H = min(f.domain_depth, scene.bed.depth / d)
    if H < 1.0:
        raise InputError(f"fem: domain depth {H:g} d is above the plate tip; allowed: bed.depth >= plate.depth")
    if f.mesh_h > 0.25 * min(1.0, f.domain_length):
        raise InputError(f"fem.mesh_h = {f.mesh_h:g} is too coarse for the plate; allowed: <= 0.25")
    if f.inertia > 0 and f.top != "fixed":
        raise InputError(f"fem.inertia = {f.inertia:g} needs fem.top = 'fixed' (the moving top's mesh moves, and "
                         "the lagged acceleration is taken at fixed nodes); allowed with 'moving': 0")
    if 0.0 < f.seed_band_angle < 10.0:
        raise InputError(f"fem.seed_band_angle = {f.seed_band_angle:g} deg would run the seeded band along the surface "
                         "out of the domain; allowed: 0 (no seeded band) or 10 ... 80 deg")
    if f.filter_weight != 1.0 and f.filter_length <= 0:
        raise InputError(f"fem.filter_weight = {f.filter_weight:g} weights a filter that is off; allowed: "
                         "fem.filter_length > 0 with it, or filter_weight = 1")
    if f.filter_dilatancy != "filtered" and f.filter_length <= 0:
        raise InputError(f"fem.filter_dilatancy = '{f.filter_dilatancy}' chooses for a filter that is off; "
                         "allowed: fem.filter_length > 0 with it")
    if not f.creep_dilates and f.rheology != "nonlocal":
        raise InputError("fem.creep_dilates = false needs fem.rheology = 'nonlocal' (the local law has no "
                         "creep below its yield threshold); allowed with 'local': true")
    if f.transport == "muscl" and f.top != "fixed":
        raise InputError("fem.transport = 'muscl' needs fem.top = 'fixed' (the moving top's transport on the "
                         "moved mesh is upwind only); allowed with 'moving': 'upwind'")
    if f.coupling == "midpoint" and (f.top != "fixed" or f.inertia > 0):
        raise InputError("fem.coupling = 'midpoint' needs fem.top = 'fixed' and fem.inertia = 0 (its corrector solves "
                         "on the step's mesh, and the lagged acceleration would count the half step as a whole one); "
                         f"got top = '{f.top}', inertia = {f.inertia:g}; allowed otherwise: 'staggered'")
    if f.transport == "muscl" and f.cfl > 0.5:
        raise InputError(f"fem.cfl = {f.cfl:g} with fem.transport = 'muscl': its limited reconstruction stays "
                         "bounded only up to 0.5; allowed: 0 < fem.cfl <= 0.5")
    return f, H


@dataclass(frozen=True)
class Step:
    """What a plow step hands to ``run(..., on_step=...)``: the step number ``n``, the plate travel ``x``
    (in d; time in d/v), the problem it was solved on (the moved one with the moving top), the converged
    ALG2 state (``state["u"]``: the P2 velocity in the plate's frame, in v) and its info (``info["F_x"]``:
    the plate force in ρ_s g d² per unit width), the fitted band angle ``theta`` in degrees, the packing
    ``phi`` per element the step was solved with, and the ``solver`` (for csplow.fem.power)."""

    n: int
    x: float
    problem: PlowProblem
    state: dict
    info: dict
    theta: float
    phi: np.ndarray
    solver: ALG2


def run(scene, out_dir=None, progress=False, on_step=None):
    """Run the FEM on ``scene``; see the module docstring and docs/fem.md.

    ``on_step``: called with a :class:`Step` after every recorded step (n = 0 is the initial state), for
    measurements that the run itself does not make (validation/fem_transition.py, fem_mesh_convergence.py);
    the solver never reads anything back from it. Where it has the methods ``checkpoint_state()`` (a
    JSON-serialisable value) and ``restore(value)``, that value is saved in every checkpoint and handed back on
    resume, so that its own record continues too.

    Checkpoints (``fem.checkpoint_every`` > 0, with ``out_dir``): ``fem_checkpoint.npz`` holds everything the
    march carries from a recorded step to the next (packing, ALG2 state, the nonlocal fluidity, the moving
    top's surface, records, counters, the field writer's and ``on_step``'s state), written atomically after
    the step's record; ``fem.resume = true`` continues from it, and the record is that of the uninterrupted
    run, bit for bit (tests/fem/test_checkpoint.py)."""
    cpu0, wall0 = time.process_time(), time.perf_counter()
    f, H = _settings(scene)
    mat, plate = scene.material, scene.plate
    d, v, g, W = plate.depth, plate.speed, scene.bed.gravity, plate.width
    rho_s = mat.grain_density
    prob = PlowProblem(h=f.mesh_h, grading=f.mesh_grading, length=f.domain_length, depth=H,
                       wall_friction=plate.wall_friction, tip_ratio=f.tip_refinement, fine_length=f.fine_length)
    law = Law.from_scene(scene)
    D = prob.disc

    def make_solver(prob, factorised=None):
        fl = None
        if f.rheology == "nonlocal":
            # the fluidity floor is the local law's regularisation: the same viscosity cap mu_s p / delta
            space = FluidityDG if f.fluidity_element == "P1DG" else Fluidity
            fl = space(prob.disc, law, A=mat.nonlocal_A, grain_ratio=mat.grain_diameter / d,
                       g_min=max(f.regularisation, 1e-6) / mat.mu_s)
        return ALG2(prob, law, r0=f.augmentation, relax=f.pressure_relaxation, p_floor=f.pressure_floor,
                    tol=f.tolerance, max_iter=f.max_iterations, phi_ref=mat.phi0, delta=f.regularisation,
                    fluidity=fl, creep_dilates=f.creep_dilates, factorised=factorised,
                    stall_window=alg2.STALL_WINDOW, anderson=f.anderson, dilatancy_step=f.dilatancy_step,
                    check_every=f.check_every, wall_normal=f.wall_normal_stress)

    def make_filter(mesh):
        return HelmholtzFilter(mesh, f.filter_length, f.filter_weight, f.filter_dilatancy) if f.filter_length > 0 else (lambda x: (x, x))

    solver = make_solver(prob)
    tr = Transport(prob.mesh, order=2 if f.transport == "muscl" else 1)
    filt = make_filter(prob.mesh)
    moving = f.top == "moving"
    if moving:
        from . import surface
        from .mesh import plow_grid

        mesh0 = prob.mesh
        top = surface.MovingTop(*plow_grid(f.mesh_h, f.mesh_grading, f.domain_length, H, tip_ratio=f.tip_refinement,
                                           fine_length=f.fine_length),
                                hinge=-1.0, h_max=scene.bed.spill_height / d)
        if not np.array_equal(top.p_ref, mesh0.p):  # pragma: no cover - the grid and the mesh share plow_grid
            raise SimulationError("fem: the moving top's grid does not match the plow mesh")
        top_f = surface.top_facets(mesh0, top.top_nodes)
        ale = surface.ALETransport(mesh0, top_f)
        A_start = float(tr.area.sum())
        acc_tot = {}
        H_hist, t_remesh, nkin_tot, n_refactor = [top.h.copy()], 0.0, 0, 0
    phi = seeded_bed(prob, mat.phi0, mat.phi_c, f.seed_band_angle, f.seed_band_width)
    M_start = float(np.sum(phi * tr.area))
    X = scene.drag.distance / d
    # at least MIN_STEPS steps over the drag (the common analysis needs a record, not two points)
    nsteps = max(int(np.ceil(X / f.time_step - 1e-9)), MIN_STEPS)
    dt = X / nsteps if nsteps == MIN_STEPS else f.time_step
    out = Path(out_dir) if out_dir is not None else None
    ck_path = out / CHECKPOINT if out is not None else None
    ck = _read_checkpoint(ck_path, scene, dt) if f.resume and ck_path is not None and ck_path.exists() else None
    # the march lags the yield pressure by one step (convex steps, see alg2)
    solver.lag_pressure = True
    if ck is None:
        state = solver.initial_state()
        # the initial state is settled by outer updates of the held pressure until the force's remainder is < tolerance
        dt0 = min(f.time_step, scene.drag.distance / d / MIN_STEPS)
        state["py"] = mat.phi0 * np.maximum(-prob.zq, 0.0) * 2.0
        outer0, F_outer, settle_rem, P_res = 0, [], np.inf, []
        held = HeldPressure(f.initial_anderson, f.pressure_relaxation, f.pressure_floor, D.w, prob.plate_w)
        for outer0 in range(1, f.initial_outer + 1):
            phi_mu, phi_psi = filt(phi)
            x_held = held.take(state)
            state, info0 = solver.solve(phi, state, dt=dt0, phi_law=phi_mu, phi_dilatancy=phi_psi)
            if not info0["converged"]:
                break
            F_outer.append(info0["F_x"])
            P_res.append(held.update(x_held, state))
            settle_rem = (settling_remainder(F_outer) if not held.accelerated else
                          held.remainder(F_outer)) / abs(F_outer[-1])
            if settle_rem < f.tolerance and f.initial_settling == "remainder":
                break
    froude2 = v**2 / (g * d)
    if f.max_steps:
        nsteps = min(nsteps, f.max_steps)
    if ck is not None and ck[1]["n"] > nsteps:
        raise InputError(f"fem.resume: the checkpoint {ck_path} holds step {ck[1]['n']} (plate travel "
                         f"{ck[1]['n'] * dt:g} d), beyond this run's {nsteps} steps; allowed: a drag.distance (and "
                         "fem.max_steps) that reach at least as far as the checkpoint")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    writer = None
    if out is not None:
        resume = None if ck is None else {**ck[1]["fields"], **{k[7:]: a for k, a in ck[0].items()
                                                                 if k.startswith("fields_")}}
        writer = _Fields(prob, out, scene, moving=moving, resume=resume)
    T, Xp, FX, FZ, TH, ETA = [], [], [], [], [], []
    iters, t_solve, t_point, t_trans, nsub_tot, n_fluidity = [], 0.0, 0.0, 0.0, 0, 0
    lags = []  # per recorded step: the held yield pressure's distance from its solve's (ALG2 info's pressure_lag)
    V_out = M_out = M_in = 0.0
    next_out = 0.0
    n_ck = -1  # the recorded step the checkpoint holds (its transport is still to be done)
    cost_before = (0.0, 0.0)  # CPU and wall seconds of the run's earlier parts (resumed runs)
    if ck is not None:
        arrs, c = ck
        n_ck, outer0, phi = c["n"], c["initial_outer"], arrs["phi"]
        settle_rem = np.inf if c.get("initial_remainder") is None else c["initial_remainder"]
        F_outer = c.get("initial_forces", [])
        P_res = c.get("initial_pressure_residuals", [])
        state = {k[6:]: arrs[k] for k in arrs if k.startswith("state_")}
        state.setdefault("g", None)
        T, Xp, FX, FZ, TH, ETA = (list(arrs["record"][k]) for k in range(6))
        iters = [int(i) for i in arrs["iterations"]]
        # (checkpoints from before the lag was recorded: NaN for their steps)
        lags = [float(v) for v in arrs["pressure_lag"]] if "pressure_lag" in arrs else [math.nan] * len(iters)
        t_solve, t_point, t_trans, nsub_tot, n_fluidity = (c[k] for k in ("t_solve", "t_point", "t_trans",
                                                                           "transport_substeps", "n_fluidity"))
        V_out, M_out, M_in, next_out = c["V_out"], c["M_out"], c["M_in"], c["next_out"]
        cost_before = (c["cpu_seconds"], c["wall_seconds"])
        if solver.fluidity is not None:
            solver.fluidity.restore({k[9:]: arrs[k] for k in arrs if k.startswith("fluidity_")})
        if moving:
            top.h = arrs["surface_h"]
            H_hist = list(arrs["surface_h_history"])
            acc_tot = c["moving"]["accounting"]
            t_remesh, nkin_tot, n_refactor = (c["moving"][k] for k in ("remesh_seconds", "kinematic_substeps",
                                                                       "refactorisations"))
            # the mesh and the operators of the surface the checkpointed step was solved on
            prob = PlowProblem(h=f.mesh_h, wall_friction=plate.wall_friction, mesh=top.mesh(like=mesh0))
            D = prob.disc
            solver = make_solver(prob, factorised=solver.solver.fact)
            solver.lag_pressure = True
            if f.filter_length > 0:
                filt = make_filter(prob.mesh)
            if writer is not None:
                writer.set_problem(prob)
        if on_step is not None and hasattr(on_step, "restore"):
            on_step.restore(c["on_step"])
    if f.inertia > 0:  # the march starts from the settled quasi-static state, as the plate starts moving
        solver.set_inertia(f.inertia * froude2, dt, mat.phi0)
    next_ck = n_ck * dt + f.checkpoint_every if n_ck >= 0 else f.checkpoint_every

    def checkpoint(n):
        arrays = {"phi": phi, "record": np.array([T, Xp, FX, FZ, TH, ETA], dtype=float),
                  "iterations": np.array(iters, dtype=np.int64), "pressure_lag": np.array(lags, dtype=float),
                  **{f"state_{k}": np.asarray(val) for k, val in state.items() if val is not None}}
        if solver.fluidity is not None:
            arrays.update({f"fluidity_{k}": a for k, a in solver.fluidity.checkpoint_state().items()})
        info_ck = {"n": n, "dt": dt, "scene": _scene_key(scene), "initial_outer": outer0,
                   "initial_remainder": _finite(settle_rem), "initial_forces": F_outer,
                   "initial_pressure_residuals": P_res,
                   "t_solve": t_solve, "t_point": t_point,
                   "t_trans": t_trans, "transport_substeps": nsub_tot, "n_fluidity": n_fluidity,
                   "V_out": V_out, "M_out": M_out, "M_in": M_in, "next_out": next_out,
                   "cpu_seconds": cost_before[0] + time.process_time() - cpu0,
                   "wall_seconds": cost_before[1] + time.perf_counter() - wall0,
                   "fields": None,
                   "on_step": on_step.checkpoint_state() if hasattr(on_step, "checkpoint_state") else None}
        if writer is not None:
            info_ck["fields"], strip = writer.checkpoint_state()
            arrays.update({f"fields_{k}": a for k, a in strip.items()})
        if moving:
            arrays["surface_h"] = top.h
            arrays["surface_h_history"] = np.array(H_hist)
            info_ck["moving"] = {"accounting": acc_tot, "remesh_seconds": t_remesh, "kinematic_substeps": nkin_tot,
                                 "refactorisations": n_refactor}
        _write_checkpoint(ck_path, arrays, info_ck)

    def tally(info_, state_, n, x):
        """A solve's cost into step n's (both solves of a midpoint step count); a solve that did not converge, at
        plate travel x (d), stops the run with its cause."""
        nonlocal t_solve, t_point, n_fluidity
        iters[-1] += info_["iterations"]
        t_solve += info_["t_solve"]
        t_point += info_["t_pointwise"]
        n_fluidity += info_["fluidity_newton"]
        if not info_["converged"] or not np.all(np.isfinite(state_["u"])):
            raise _unconverged(n, x * d, info_, f, solver.stall_window)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=nsteps, initial=max(n_ck, 0), desc="fem plow", unit="step")
    info = None
    try:
        for n in range(max(n_ck, 0), nsteps + 1):
            if n != n_ck:  # (n == n_ck: resumed, step n solved and recorded, its transport next)
                # the flow for the current packing (n = 0: the initial state at x = 0)
                phi_mu, phi_psi = filt(phi)
                state, info = solver.solve(phi, state, dt=predictor_dt(dt, f.coupling), phi_law=phi_mu,
                                           phi_dilatancy=phi_psi)
                iters.append(0)
                tally(info, state, n, n * dt)
                lags.append(math.nan if info["pressure_lag"] is None else info["pressure_lag"])
                t_n = n * dt
                theta, x_half, speed = band_geometry(prob, state["u"], f.band_threshold)
                T.append(t_n)
                Xp.append(t_n)
                FX.append(info["F_x"])
                FZ.append(info["F_z"])
                TH.append(theta)
                ETA.append(t_n + x_half)
                if on_step is not None:
                    on_step(Step(n, t_n, prob, state, info, theta, phi, solver))
                if writer is not None and t_n >= next_out - 1e-9:
                    writer.write(t_n, state, phi, speed, law, solver)
                    next_out += f.output_interval
                if writer is not None:
                    writer.strip(t_n, speed)
                if ck_path is not None and f.checkpoint_every > 0 and (n == nsteps or n * dt >= next_ck - 1e-9):
                    checkpoint(n)
                    next_ck = n * dt + f.checkpoint_every
            if n == nsteps:
                break
            if f.coupling == "midpoint":
                # the flow at the half step (csplow.fem.coupling); the record above stays the predictor's
                def corrector_flow(phi_half, phi_start, warm=state):  # warm-started from the predictor
                    return solver.solve(phi_half, warm, dt=0.5 * dt, phi_law=filt(phi_half)[0],
                                        phi_dilatancy=filt(phi_start)[1])

                def half_step(phi_, u_, dt_):
                    return tr.advance(phi_, D.face_fluxes(u_), dt_, mat.phi0, f.cfl)[0]

                state, info_c = midpoint_corrector(phi, state["u"], corrector_flow, half_step,
                                                   lambda u_: tr.divergence(D.face_fluxes(u_)), dt)
                tally(info_c, state, n, (n + 0.5) * dt)
            t0 = time.perf_counter()
            Fl = D.face_fluxes(state["u"])
            if moving:
                phi_new, acc, nk = _moving_step(top, ale, top_f, prob, state["u"], Fl, phi, dt, mat.phi0, f.cfl)
                for k_, v_ in acc.items():
                    acc_tot[k_] = acc_tot.get(k_, 0.0) + v_
                o, i, nsub = acc["out"], acc["in"], acc["n_sub"]
                vol_out = acc["vol_out"] - acc["vol_in"]
                nkin_tot += nk
                H_hist.append(top.h.copy())
            else:
                bnd = ~tr.interior
                vol_out = dt * np.maximum(Fl[bnd], 0.0).sum()
                phi_new, o, i, nsub = tr.advance(phi, Fl, dt, mat.phi0, f.cfl)
            if not np.all(np.isfinite(phi_new)):
                raise SimulationError(f"fem: phi became NaN at step {n}")
            V_out += vol_out
            M_out += o
            M_in += i
            nsub_tot += nsub
            phi = phi_new
            t_trans += time.perf_counter() - t0
            if moving:
                # the operators and the factorisation on the moved mesh (same connectivity: the state,
                # dof- and element-wise, carries over as it is)
                t0 = time.perf_counter()
                prob = PlowProblem(h=f.mesh_h, wall_friction=plate.wall_friction, mesh=top.mesh(like=mesh0))
                D = prob.disc
                lag = solver.lag_pressure
                solver = make_solver(prob, factorised=solver.solver.fact)
                solver.lag_pressure = lag
                n_refactor += _checked_factorisation(solver, n)
                if f.filter_length > 0:
                    filt = make_filter(prob.mesh)
                if writer is not None:
                    writer.set_problem(prob)
                t_remesh += time.perf_counter() - t0
            if bar is not None:
                bar.update(1)
                if info is not None:
                    bar.set_postfix(F=f"{info['F_x']:.3f}", it=info["iterations"])
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    # net dilation of the material that passed the plate (units d^2 per d of travel)
    if moving:
        areas = ale.area(prob.mesh.p)
        area = areas.sum()
        M_dom = np.sum(phi * areas)
        # net volume produced = growth of the domain + net volume that crossed the boundary (the same
        # quantity as the fixed top's formula below, which assumes a constant domain)
        dA = (area - A_start) + V_out
    else:
        area = tr.area.sum()
        M_dom = np.sum(phi * tr.area)
        dA = (V_out - M_out / mat.phi0) + (area - M_dom / mat.phi0)
    travel = T[-1] if T[-1] > 0 else np.nan
    dA_AP = dA / travel
    Fscale = rho_s * g * d**2 * W
    files = []
    if writer is not None:
        files = writer.finish(np.array(T) * d / v, np.array(FX) * Fscale)
    extra_top = {}
    cost_top = {}
    if moving:
        a_ = {k: float(v) for k, v in acc_tot.items() if k != "n_sub"}
        extra_top = {
            "surface_x_d": top.xs.tolist(), "surface_h_d": top.h.tolist(),
            "surface_h_history_d": [hh.tolist() for hh in H_hist], "surface_h_max_d": float(top.h.max()),
            "spill_height_d": top.h_max,
            # solid (units d^2 per unit width, phi x area) that crossed the moving surface
            "spilled_solid_d2": a_.get("spill", 0.0), "top_solid_out_d2": a_.get("top_out", 0.0),
            "top_solid_in_d2": a_.get("top_in", 0.0), "top_volume_out_d2": a_.get("vol_top_out", 0.0),
            "top_volume_in_d2": a_.get("vol_top_in", 0.0), "spilled_volume_d2": a_.get("vol_spill", 0.0),
            "solid_in_d2": M_in, "domain_area_change_d2": float(area - A_start),
        }
        cost_top = {"remesh_seconds": t_remesh, "kinematic_substeps": nkin_tot,
                    "superlu_refactorisations": n_refactor}
    res = RunResult(
        model="fem", scene=scene, t=np.array(T) * d / v, x=np.array(Xp) * d,
        F_x=np.array(FX) * Fscale, F_z=np.array(FZ) * Fscale, theta_deg=np.array(TH),
        eta_m=np.array(ETA) * d, delta_A_over_AP=float(dA_AP),
        cost={"cpu_seconds": cost_before[0] + time.process_time() - cpu0,
              "wall_seconds": cost_before[1] + time.perf_counter() - wall0,
              "steps": len(T), "newton_iterations": int(np.sum(iters)), "nonlinear_iterations": int(np.sum(iters)),
              "nonlinear_method": "alg2", "rheology": f.rheology, "fluidity_newton_iterations": n_fluidity,
              "dofs": int(D.nu + D.np_), "elements": int(D.nel),
              "assembly_seconds": solver.setup_seconds, "solve_seconds": t_solve,
              "pointwise_seconds": t_point, "transport_seconds": t_trans, "transport_substeps": nsub_tot,
              **cost_top},
        extra={"iterations_per_step": iters, "pressure_lag_per_step": [_finite(v) for v in lags],
               "band_threshold_v": f.band_threshold, "phi_final_range":
               [float(phi.min()), float(phi.max())], "mean_phi_final": float(M_dom / area),
               "force_scale_N": Fscale, "domain_d": [prob.length, prob.depth],
               "top": f.top, "initial_outer_updates": outer0, "initial_remainder": _finite(settle_rem),
               "initial_forces_N": [F * Fscale for F in F_outer], "initial_pressure_residuals": P_res,
               "froude_squared": froude2,
               "inertia_coefficient": f.inertia * froude2,
               "solid_mass_balance_defect": float(abs(M_dom - M_start - M_in + M_out) / M_start), **extra_top},
        files=files,
    )
    return res


def settling_remainder(F):
    """The distance from the last of the forces ``F`` (one per held-pressure update of the initial state) to
    their limit, estimated geometrically: the pressures move a fixed fraction ω towards their target per
    update, so the force's changes shrink by a near-constant ratio ρ, and what is still to come after a
    change ΔF is ΔF ρ/(1 − ρ); testing the last change alone stops short of the limit by that much wherever
    ρ is close to 1. The run records the estimate (``initial_remainder``, relative), so that an initial
    state cut at ``fem.initial_outer`` says so: on the rough plate at h = 0.1 d the settling takes 41
    updates, and the default 30 left its force 1 % short. The estimate cannot see a slow mode that turns the
    force later: on the rough plate at h = 0.07 d and tolerance 5e-4 it stopped at 2.990 ρgWd² on the way up
    to 2.996; taken on at 5e-5 the updates swing, undamped, between 2.935 and 3.005 (docs/localisation.md,
    "The first solve settled").
    With fewer than three forces, or changes that do not shrink, the estimate is infinite; changes that
    alternate in sign bound the remainder by the last one.

    >>> F = [2.0 - 0.9**k for k in range(1, 40)]      # ρ = 0.9, limit 2: 0.9^39 = 0.0164 still to come
    >>> round(settling_remainder(F), 4), round(2.0 - F[-1], 4)
    (0.0164, 0.0164)
    >>> settling_remainder([1.0, 1.1])
    inf
    """
    if len(F) < 3:
        return np.inf
    d1, d2 = F[-2] - F[-3], F[-1] - F[-2]
    if d2 == 0.0:
        return 0.0
    rho = d2 / d1 if d1 != 0.0 else np.inf
    if rho < 0.0:
        return abs(d2)
    if rho >= 1.0:
        return np.inf
    return abs(d2) * rho / (1.0 - rho)


def _finite(x):
    """x, or None where it is not finite (JSON has no infinity and no NaN)."""
    return float(x) if np.isfinite(x) else None


def _unconverged(n, x_m, info, f, stall_window):
    """The error of a step ``n`` (the plate at ``x_m`` metres) that ALG2 did not converge: a stalled residual
    (its floor, and what reaches below it) or the iteration limit (the likely causes)."""
    hist = "; ".join(f"it {h[0]}: res {h[1]:.2e}, dF {h[2]:.2e}" for h in info["history"][-6:])
    if info.get("stalled_at") is not None:
        return SimulationError(
            f"fem: step {n} (plate at x = {x_m:.4g} m): ALG2's residual stalls at "
            f"{info['stalled_at']:.2e} (no {100 * alg2.STALL_DROP:g} % fall over {stall_window} iterations, stopped at "
            f"{info['iterations']}), above the tolerance {f.tolerance:g}; last residuals: {hist}. A residual "
            "floor: on a softening band the iteration cycles (dense material localising below the mesh "
            "size), and none gets below its linear solves' accuracy; a fem.tolerance above "
            f"{info['stalled_at']:.1e} is what it reaches here"
            + ("" if f.anderson else ", or fem.anderson = 5 (Anderson acceleration) can take a cycling "
               "band below it (docs/fem.md)"))
    return SimulationError(
        f"fem: step {n} (plate at x = {x_m:.4g} m) did not converge in {info['iterations']} "
        f"ALG2 iterations (tolerance {f.tolerance:g}); last residuals: {hist}. Likely cause: "
        "softening without a length scale (dense material localising below the mesh size) or "
        "a mesh too coarse for the band; try a larger fem.tolerance, more fem.max_iterations, "
        "a smaller fem.time_step or a finer fem.mesh_h")


def _scene_key(scene) -> str:
    """The scene as run, without what may change between a run and its resumption (how far it goes, the
    checkpoint settings, the title)."""
    d = scene.to_dict()
    for k in ("resume", "checkpoint_every", "max_steps"):
        d["fem"].pop(k, None)
    d["drag"].pop("distance", None)
    d.pop("title", None)
    return json.dumps(d, sort_keys=True, default=str)


def _write_checkpoint(path, arrays, info):
    """``arrays`` and the JSON ``info`` into ``path``, atomically (a kill while writing leaves the last one)."""
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as fh:
        np.savez(fh, _info=np.frombuffer(json.dumps(info).encode(), dtype=np.uint8), **arrays)
    os.replace(tmp, path)


def _read_checkpoint(path, scene, dt):
    """(arrays, info) of the checkpoint at ``path``, refused (exit 2) where another scene or time step wrote it."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != "_info"}
            info = json.loads(z["_info"].tobytes().decode())
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"fem.resume: {path} is not a readable FEM checkpoint ({exc}); allowed: the "
                         f"{CHECKPOINT} a run of this scene wrote (or delete it to start afresh)") from None
    if not same_run_scene(info["scene"], _scene_key(scene)):
        raise InputError(f"fem.resume: the checkpoint {path} was written by a different scene; allowed: resume "
                         "the scene that wrote it, with only drag.distance, fem.max_steps and the checkpoint "
                         "settings changed (or delete the checkpoint)")
    if info["dt"] != dt:
        raise InputError(f"fem.resume: the checkpoint {path} was written with the time step {info['dt']:g} d/v, "
                         f"this run's is {dt:g}; allowed: the same fem.time_step (a drag.distance that keeps "
                         "at least 16 steps at it)")
    return arrays, info


def _checked_factorisation(solver, step):
    """1 where the rebuilt ALG2's factorisation needed SuperLU (see :class:`csplow.fem.linalg.Factorised`,
    which checks every factorisation), else 0; a factorisation that is inaccurate even then stops the run."""
    fact = solver.solver.fact
    if not fact.accurate:  # pragma: no cover - SuperLU has been accurate
        raise SimulationError(f"fem: the saddle-point factorisation on the moved mesh of step {step} is inaccurate "
                              f"with PARDISO and SuperLU alike (relative residual {fact.residual:.1e})")
    return int(fact.fallback == "superlu")


def _moving_step(top, ale, top_f, prob, u, Fl, phi, dt, phi_in, cfl):
    """One ALE step of the moving top: kinematic surface update (spill cap), node motion, transport.
    Returns (phi_new, accounting, kinematic sub-steps); ``top.h`` holds the new surface."""
    from .surface import spill_facets

    _, _, nk, capped = top.advance_surface(prob.disc, u, dt)
    p0, p1 = prob.mesh.p, top.points()
    spf = spill_facets(prob.mesh, top.top_nodes, capped, top_f)
    phi_new, acc = ale.advance(phi, Fl, dt, p0, p1, phi_in, cfl, spf)
    return phi_new, acc, nk


class _Fields:
    """XDMF time series (meshio) of u, p, phi, gamma_dot, mu_eff, I (nonlocal law: also the fluidity g and its
    stress ratio); PNG snapshots; the space-time strip.

    The XDMF's XML is rewritten after every output (meshio writes it only when the series is closed), so that
    the fields of a run that is killed stay readable in ParaView. ``resume``: the :meth:`checkpoint_state` of
    a checkpoint; the series that run wrote is read back up to the checkpoint's last output and written
    anew, and the snapshots and the strip continue from there."""

    def __init__(self, prob, out, scene, moving=False, resume=None):
        import meshio

        self.prob, self.out, self.scene = prob, out, scene
        self.d = scene.plate.depth
        m = prob.mesh
        self.points = np.vstack([m.p, np.zeros(m.p.shape[1])]).T * self.d
        # moving top: the XDMF keeps the first mesh and carries the nodes' vertical displacement
        self.moving, self.z_ref = moving, m.p[1].copy()
        self.cells = [("triangle", m.t.T.astype(np.int64))]
        self.path = out / "fem_fields.xdmf"
        import contextlib

        earlier = []
        if resume is not None:
            if resume["outputs"]:
                with meshio.xdmf.TimeSeriesReader(str(self.path)) as rd:
                    rd.read_points_cells()
                    earlier = [rd.read_data(k) for k in range(resume["outputs"])]

        self.writer = meshio.xdmf.TimeSeriesWriter(str(self.path.resolve()))
        with contextlib.chdir(out):  # meshio opens its .h5 relative to the working directory
            self.writer.__enter__()
        self.writer.write_points_cells(self.points, self.cells)
        self.outputs = 0
        for t, pdata, cdata in earlier:
            self.writer.write_data(t, point_data=pdata, cell_data=cdata)
            self.outputs += 1
        self._flush()
        self.pngs = [out / f"fem_snapshot_{k:03d}.png" for k in range(resume["pngs"] if resume else 0)]
        self.strip_t = list(resume["strip_t"]) if resume else []
        self.strip_v = list(resume["strip_v"]) if resume else []
        sel = np.abs(prob.zc + 0.5) < max(prob.h, 0.025)
        self.strip_sel = np.flatnonzero(sel)
        self.strip_x = prob.xc[self.strip_sel]

    def write(self, t, state, phi, speed, law, solver):
        prob, D = self.prob, self.prob.disc
        sc = self.scene
        v = sc.plate.speed
        nd = D.ub.nodal_dofs
        u = state["u"]
        U = np.vstack([u[nd[0]], u[nd[1]], np.zeros(nd.shape[1])]).T * v
        pel = (D.pressure(state["p"]) * D.w).sum(1) / D.area
        gd = (state["gd"] * D.w).sum(1) / D.area
        pq = np.maximum(pel, 1e-12)
        I = law.inertial(gd, pq)
        mu = law.mu_eff(phi, I)
        scale_p = sc.material.grain_density * sc.bed.gravity * self.d
        cd = {"p": [pel * scale_p], "phi": [phi], "gamma_dot": [gd * v / self.d], "mu_eff": [mu], "I": [I],
              "speed_lab": [speed * v]}
        pdata = {"u": U}
        fl = solver.fluidity
        if fl is not None and fl.g is not None:
            # the nonlocal law's fluidity g = gamma_dot/mu [1/s] and its stress ratio mu = gamma_dot/(g + g_min)
            pdata["fluidity"] = fl.vertex_values(fl.g) * v / self.d
            ge = (fl.to_quadrature(fl.g) * D.w).sum(1) / D.area
            cd["mu_nonlocal"] = [gd / (ge + fl.g_min)]
        if self.moving:
            pdata["mesh_dz"] = (prob.mesh.p[1] - self.z_ref) * self.d
        self.writer.write_data(t * self.d / v, point_data=pdata, cell_data=cd)
        self.outputs += 1
        self._flush()
        self._png(t, phi, speed)

    def _flush(self):
        from meshio.xdmf.time_series import write_xml

        write_xml(self.writer.filename, self.writer.xdmf_file)
        self.writer.h5_file.flush()

    def checkpoint_state(self):
        """What a resumed run needs to continue the fields: the outputs and snapshots so far (counts), and the
        strip (arrays: plate travel, and the speeds along the strip per step)."""
        strip = {"strip_t": np.array(self.strip_t, dtype=float),
                 "strip_v": np.array(self.strip_v, dtype=float).reshape(len(self.strip_v), self.strip_sel.size)}
        return {"outputs": self.outputs, "pngs": len(self.pngs)}, strip

    def set_problem(self, prob):
        """The moved mesh (moving top): snapshots use its nodes; the strip keeps its elements."""
        self.prob = prob
        m = prob.mesh
        self._png_points = np.vstack([m.p, np.zeros(m.p.shape[1])]).T * self.d

    def _png(self, t, phi, speed):
        import os

        os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
        import pyvista as pv
        import vtk

        # without a display VTK warns once per run that it has no X server, then renders off-screen
        # anyway; its warnings are not the user's business, its errors still reach stderr
        vtk.vtkLogger.SetStderrVerbosity(vtk.vtkLogger.VERBOSITY_ERROR)

        prob = self.prob
        cells = np.hstack([np.full((prob.mesh.t.shape[1], 1), 3), prob.mesh.t.T]).ravel()
        xyz = getattr(self, "_png_points", self.points)
        grid = pv.UnstructuredGrid(cells, np.full(prob.mesh.t.shape[1], pv.CellType.TRIANGLE), xyz / self.d)
        grid.cell_data["phi"] = phi
        grid.cell_data["speed"] = speed
        name = self.out / f"fem_snapshot_{len(self.pngs):03d}.png"
        pl = pv.Plotter(off_screen=True, shape=(2, 1), window_size=(1000, 800))
        pl.subplot(0, 0)
        pl.add_mesh(grid.copy(), scalars="phi", cmap="viridis", show_scalar_bar=True,
                    scalar_bar_args={"title": "phi", "vertical": True, "position_x": 0.85, "position_y": 0.15,
                                     "height": 0.7, "title_font_size": 14, "label_font_size": 12})
        pl.add_text(f"plate travel {t:.2f} d (plate at x = 0, tip at z = -1)", font_size=9)
        pl.view_xy()
        pl.camera.zoom(1.6)
        pl.subplot(1, 0)
        g2 = grid.copy()
        pl.add_mesh(g2, scalars="speed", cmap="magma", clim=(0, 1.5), show_scalar_bar=True,
                    scalar_bar_args={"title": "speed / v", "vertical": True, "position_x": 0.85,
                                     "position_y": 0.15, "height": 0.7, "title_font_size": 14,
                                     "label_font_size": 12})
        pts = g2.cell_data_to_point_data()
        try:
            cont = pts.contour([self.scene.fem.band_threshold], scalars="speed")
            if cont.n_points:
                pl.add_mesh(cont, color="cyan", line_width=3)
        except Exception:  # noqa: BLE001 - a missing contour is not an error
            pass
        pl.view_xy()
        pl.camera.zoom(1.6)
        pl.screenshot(str(name))
        pl.close()
        self.pngs.append(name)

    def strip(self, t, speed):
        self.strip_t.append(t)
        self.strip_v.append(speed[self.strip_sel])

    def _strip_csv(self):
        if self.strip_v:
            order = np.argsort(self.strip_x)
            arr = np.column_stack([np.array(self.strip_t), np.array(self.strip_v)[:, order]])
            hdr = "plate_travel_d," + ",".join(f"x{v:.4f}" for v in self.strip_x[order])
            np.savetxt(self.out / "fem_spacetime.csv", arr, delimiter=",", header=hdr, comments="")

    def close(self):
        if self.writer is not None:
            self.writer.__exit__(None, None, None)
            self.writer = None

    def finish(self, t_s, F_N):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        files = [str(self.path), str(self.path.with_suffix(".h5"))] + [str(p) for p in self.pngs]
        self._strip_csv()
        order = np.argsort(self.strip_x)
        xs = self.strip_x[order]
        V = np.array(self.strip_v)[:, order] if self.strip_v else np.zeros((1, xs.size))
        tt = np.array(self.strip_t)
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        # lab frame: position ahead of the plate's start = plate travel + x
        for k in range(len(tt)):
            ax[0].scatter(tt[k] + xs, np.full(xs.size, tt[k]), c=V[k], s=4, cmap="magma", vmin=0, vmax=1.2)
        ax[0].set_xlabel("lab position x / d (from the plate's start)")
        ax[0].set_ylabel("plate travel / d")
        ax[0].set_title("flow speed / v at half plate depth")
        ax[1].plot(tt, F_N)
        ax[1].set_xlabel("plate travel / d")
        ax[1].set_ylabel("F_x [N]")
        fig.tight_layout()
        st = self.out / "fem_spacetime.png"
        fig.savefig(st, dpi=110)
        plt.close(fig)
        files += [str(st), str(self.out / "fem_spacetime.csv")]
        return [f for f in files if Path(f).exists()]

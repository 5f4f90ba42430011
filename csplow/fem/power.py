r"""Where the plate's work goes: the rate-of-work balance of a converged quasi-static plow step.

A measurement unit, read from a step (``run(..., on_step=...)``) and never by the solver. In the lab frame
the plate moves at v and the bed far away rests, so with the consistent reaction R of csplow.fem.alg2
(R·u_lab, summed over every dof) the discrete equations give, exactly for a converged step,

    P_plate = F_x(toe incl.) v = D_shear + W_p + P_lift + D_wall + P_inert,
    D_shear = ∫ σ' : D'(u) dA       (shear work; σ' = λ + r (D'(u) − q), the ALG2 deviatoric stress)
    W_p     = −∫ p ∇·u dA           (work of the pressure on the dilatancy: negative where the bed dilates)
    P_lift  = ∫ φ ρ_s g u_z dA      (raising the bed's weight)
    D_wall  = ∫ t_w u_z ds          (the plate's wall friction on the slip along it)
    P_inert = ∫ ρ Du/Dt · u_lab dA  (with ``fem.inertia``: the work on the bed's momentum; 0 quasi-static)

in units of ρ_s g d² v per unit width (the plate force's unit times v). The shear work is split by packing:
``D_dense`` is the part in elements denser than ``phi_split`` (e.g. halfway between φc and φ0).
With μ_eff = μ(I) + tan ψ and ∇·u = tan ψ γ̇ (Taylor's stress-dilatancy relation) W_p would hand the
dilatant part of the shear work, ∫ tan ψ p γ̇, back as work against the confining pressure. In the march
it returns less: the implicit rate (``fem.time_step``) caps ∇·u where K φ γ̇ Δt is not small, i.e. in the
band. Measured on paper-bulk (φ0 = 0.63, h = 0.14 d, Δt = 0.08 d/v, steps 1-4): D_shear is ∫ μ_eff p_y γ̇
within 2 %, W_p is 40-46 % of −∫ tan ψ p_y γ̇. So D_shear + W_p is not the critical-state dissipation.
"""

from __future__ import annotations


def power_balance(solver, state, phi_el, phi_split=None):
    """The terms of the balance above for ``state`` (a converged step of ``solver``, an ALG2) and the
    packing ``phi_el`` it was solved with; ``phi_split``: also the shear work in elements with φ > phi_split.

    Returns a dict: plate, shear, pressure, lift, wall, inertia, residual (plate − the sum; 0 up to the
    step's tolerance) and, with ``phi_split``, shear_dense and dense_share = shear_dense / shear.
    """
    pb = solver.pb
    D = pb.disc
    u, p, q, lam = state["u"], state["p"], state["q"], state["lam"]
    s_u = D.strain(u)
    sig = lam + solver.r * (s_u - q)
    w_shear = (sig * s_u).sum(0) * D.w  # (nel, nq)
    shear = float(w_shear.sum())
    pressure = float(-(D.w * D.pressure(p) * D.divergence(u)).sum())
    f_body = pb.body_force(phi_el)
    lift = float(-f_body @ u)
    inertia_load = state.get("inertia_load")
    inertia = 0.0
    if inertia_load is not None:
        # in the lab frame, u + e_x: unlike the weight the inertial force has an x-part, whose work on the
        # plate frame's uniform translation the far boundaries' reactions take up
        inertia = float(inertia_load @ (u + D.uniform(1.0, 0.0)))
        f_body = f_body - inertia_load  # the reaction balances the inertial force as it does the weight
    wall = 0.0
    if pb.wall_friction > 0:
        uz = (pb.plate_uz_op @ u).reshape(state["lam_b"].shape)
        t_w = state["lam_b"] + solver.rb * (uz - state["s_b"])
        wall = float((pb.plate_w * t_w * uz).sum())
    plate = float(solver.force(u, p, q, lam, f_body, toe=True)[0])
    out = {"plate": plate, "shear": shear, "pressure": pressure, "lift": lift, "wall": wall, "inertia": inertia,
           "residual": plate - (shear + pressure + lift + wall + inertia)}
    if phi_split is not None:
        dense = float(w_shear[phi_el > phi_split].sum())
        out.update(shear_dense=dense, dense_share=dense / shear if shear > 0 else float("nan"))
    return out

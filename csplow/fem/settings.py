"""Numerical settings of the continuum FEM: the ``[fem]`` section of a scene.

Kept free of heavy imports: :mod:`csplow.scene` imports this module to build its schema.
Lengths are in units of the plate depth d, rates in units of v/d, stresses in units of rho g d.
"""

from csplow.scene import Field

SETTINGS: dict[str, Field] = {
    "mesh_h": Field(float, 0.1, "d", "element size near the plate tip and along the expected band, "
                    "relative to the plate depth d", low=0.002, high=0.5),
    "mesh_grading": Field(float, 4.0, "", "ratio of the largest to the smallest element size "
                          "(elements grow geometrically away from the plate tip)", low=1.0, high=20.0),
    "fine_length": Field(float, 1.8, "d", "how far ahead of the plate the mesh keeps its finest spacing mesh_h "
                         "(beyond it the elements grow by 1.25 per cell to mesh_grading times mesh_h): the passive "
                         "wedge and its band; a loose bed's flow reaches further (docs/localisation.md)",
                         low=0.5, high=20.0),
    "domain_length": Field(float, 3.0, "d", "length of the domain ahead of the plate, in plate depths "
                           "(the passive wedge reaches about d/tan(theta_min) ~ 1.6 d; with the moving top's heap "
                           "the band is flatter and 4.5 d is needed)", low=1.0, high=20.0),
    "domain_depth": Field(float, 1.5, "d", "depth of the domain below the surface, in plate depths "
                          "(capped at the bed depth)", low=1.0, high=10.0),
    "method": Field(str, "alg2", "", "nonlinear method: 'alg2' (augmented Lagrangian, exact yield "
                    "surface, no viscosity regularisation; see docs/fem.md for the comparison)",
                    choices=("alg2",)),
    "regularisation": Field(float, 1e-3, "v/d", "delta of the regularised yield stress "
                            "tau = mu_eff p gamma_dot / sqrt(gamma_dot^2 + delta^2), i.e. the viscosity "
                            "eta = mu_eff p / sqrt(gamma_dot^2 + delta^2); 0 = exact rigid-plastic ALG2 "
                            "(its rigid-zone stress can drift on fine meshes, see docs/fem.md)", low=0.0,
                            high=1.0),
    "tip_refinement": Field(float, 8.0, "", "the mesh is refined geometrically towards the plate tip "
                            "down to mesh_h / tip_refinement (1 = none)", low=1.0, high=64.0),
    "rheology": Field(str, "local", "", "flow rule: 'local' (mu = mu_eff(phi, I), no length scale: bands as wide "
                      "as the elements) or 'nonlocal' (granular fluidity with the cooperativity length "
                      "xi = material.nonlocal_A d_g / sqrt(|mu - mu_qs(phi)|), Kamrin & Koval 2012; resolve xi: "
                      "mesh_h < xi; see docs/localisation.md)", choices=("local", "nonlocal")),
    "fluidity_element": Field(str, "P1", "", "nonlocal law only: the space of the fluidity g: 'P1' (continuous, at the "
                              "vertices, from vertex averages of gamma_dot and phi: g >= 0 by an M-matrix, but where xi < h "
                              "it spreads a band over about three elements, a smoothed local law) or 'P1DG' (discontinuous, "
                              "interior penalty, coupled at the flow's quadrature points: its xi -> 0 limit is the local law "
                              "element by element); docs/localisation.md", choices=("P1", "P1DG")),
    "creep_dilates": Field(bool, True, "", "nonlocal law only: material creeping below its yield threshold "
                           "mu_qs(phi) (flowing only because fluidity diffuses in) dilates at tan psi gamma_dot like "
                           "yielded material (true), or keeps its volume (false: the dilatancy uses the local law's "
                           "rate mu g_loc <= gamma_dot at the current stress ratio; a probe of what erodes the dense "
                           "bed, docs/localisation.md)"),
    "dilatancy_step": Field(str, "implicit", "", "how a march step integrates the dilatancy's relaxation of phi "
                            "towards phi_eq, at x = K phi gamma_dot time_step: 'implicit' (linearly implicit Euler, the rate "
                            "times 1/(1 + x); its local error is x^2/2 of phi - phi_eq) or 'exponential' (the exact "
                            "relaxation at the step's phi and gamma_dot, the rate times (1 - e^-x)/x; its local error is "
                            "(phi - phi_eq)/phi, about 1/20, of the implicit one); both stop at phi_eq "
                            "(docs/fem.md, docs/localisation.md)", choices=("implicit", "exponential")),
    "coupling": Field(str, "staggered", "", "how a march step couples the flow and the packing: 'staggered' (the flow "
                      "for phi^n, then phi carried with it: first order, the flow a step behind the packing) or "
                      "'midpoint' (a predictor at phi^n carries phi half a step, the corrector solves the flow there "
                      "and carries phi^n the whole step: the implicit midpoint rule, second order, two solves per "
                      "step; fixed top, no inertia); csplow.fem.coupling, docs/localisation.md",
                      choices=("staggered", "midpoint")),
    "inertia": Field(float, 0.0, "", "factor on the bed's inertia rho Du/Dt (rho = phi rho_s; in the plow's units "
                     "Fr^2 phi Du/Dt, Fr^2 = v^2/(g d)): 0 = quasi-static (the default), 1 = the physical inertia, "
                     "> 1 exaggerates it (a probe of what renewal would need, docs/localisation.md); backward Euler "
                     "in the plate frame with the convection lagged; needs top = 'fixed'", low=0.0, high=1e4),
    "rate_terms": Field(str, "both", "", "where the rate term a I of phi_eq(I) = phi_c - a I acts: 'both' (the "
                        "law: mu_eff = mu(I) + K (phi - phi_eq(I)), tan psi = K (phi - phi_eq(I))), 'friction' (only the "
                        "rate strengthening K a I in mu_eff; the dilatancy drives phi to phi_c) or 'dilatancy' (only the "
                        "over-dilation: tan psi drives phi to phi_eq(I), mu_eff = mu(I) + K (phi - phi_c)); a probe of "
                        "what the local law's force events need, docs/localisation.md",
                        choices=("both", "friction", "dilatancy")),
    "filter_length": Field(float, 0.0, "d", "length of the Helmholtz filter of phi seen by mu_eff and "
                           "tan psi (0 = local law; > 0 gives the softening a length scale)", low=0.0, high=1.0),
    "filter_weight": Field(float, 1.0, "", "over-nonlocal weight m of the filtered packing: mu_eff sees "
                           "m phi_bar + (1 - m) phi (Vermeer & Brinkgreve 1994; tan psi: filter_dilatancy); 1 = the plain filter, "
                           "which only partly regularises softening (Jirasek & Rolshoven 2003), m > 1 spreads a band's "
                           "softening to its neighbours; needs filter_length > 0", low=1.0, high=4.0),
    "filter_dilatancy": Field(str, "filtered", "", "the packing tan psi sees when filter_length > 0: 'filtered' "
                              "(phi_bar, as mu_eff with filter_weight = 1) or 'local' (the transported phi: the softening "
                              "variable evolves locally, as in Vermeer & Brinkgreve; a band thinner than the filter then "
                              "stops at phi_eq instead of dilating past it)", choices=("filtered", "local")),
    "pressure_relaxation": Field(float, 0.5, "", "relaxation of the pressure that sets the yield "
                                 "stress mu_eff p and the wall's normal stress: the plow holds them during a "
                                 "step (from the previous one) and moves them this fraction towards the new "
                                 "pressure after it", low=0.0, low_open=True, high=1.0),
    "wall_normal_stress": Field(str, "element", "", "the normal stress sigma_n in the plate's wall friction "
                                "bound mu_w sigma_n: 'element' (p - sigma'_xx from the adjacent "
                                "element's means) or 'reaction' (the consistent normal traction of the plate's "
                                "dofs, the reaction that gives the plate force); docs/localisation.md",
                                choices=("element", "reaction")),
    "initial_settling": Field(str, "remainder", "", "when the initial state's pressure updates stop: 'remainder' "
                              "(once the force's geometric remainder is below tolerance, or at initial_outer) or "
                              "'all' (every one of initial_outer updates: a probe of whether they converge; on "
                              "fine meshes they can swing without settling, docs/localisation.md)", choices=("remainder", "all")),
    "initial_outer": Field(int, 30, "", "most pressure updates that settle the initial state before the "
                           "march starts", low=1, high=1000),
    "initial_anderson": Field(int, 0, "", "depth m of the Anderson acceleration of the initial state's pressure "
                              "updates (0 = plain relaxed updates, which on fine meshes can swing without settling; m > 0 "
                              "stops once the force's last two changes are below tolerance); docs/localisation.md",
                              low=0, high=50),
    "augmentation": Field(float, 1.0, "", "ALG2 augmentation r in units of mu_s rho g max(-z, h) / (v/d) "
                          "(the local yield stress over the rate scale)", low=1e-3, high=1e3),
    "pressure_floor": Field(float, 0.0, "rho g d", "no-tension cut-off: the yield stress uses "
                            "max(p, floor) (0 = plain tension cut-off, p >= 0)", low=0.0, high=0.1),
    "tolerance": Field(float, 1e-3, "", "nonlinear tolerance: relative residual ||D'(u) - q|| / ||D'(u)|| "
                       "and relative drift of the plate force per 50 iterations (from the last 10)", low=1e-10, high=0.1),
    "anderson": Field(int, 0, "", "depth m of the Anderson acceleration of ALG2's iteration (the last m iterates "
                      "recombined; 0 = plain ALG2): it takes the local law's softening band below the residual floor at "
                      "which plain ALG2 cycles (docs/fem.md 'Anderson acceleration')", low=0, high=50),
    "max_iterations": Field(int, 2000, "", "most nonlinear iterations per step", low=1, high=1000000),
    "check_every": Field(int, 10, "", "ALG2 iterations between convergence tests (the force's drift is always "
                         "taken over 10): 10 makes a warm-started step take 20 iterations at least, 1 lets it stop "
                         "from the 11th (validation/bench_alg2_check.py)", choices=(1, 2, 5, 10)),
    "cfl": Field(float, 0.5, "", "Courant number of the explicit upwind transport of phi "
                 "(sub-steps are taken when a step would exceed it)", low=0.0, low_open=True, high=1.0),
    "transport": Field(str, "upwind", "", "scheme of the phi transport: 'upwind' (first order, numerical "
                       "diffusion of speed times h / 2) or 'muscl' (limited linear reconstruction with Heun's step, second "
                       "order on smooth fields, bounded for cfl <= 0.5; fixed top only)",
                       choices=("upwind", "muscl")),
    "time_step": Field(float, 0.08, "d/v", "time step of the quasi-static march (plate travel per step "
                       "in plate depths)", low=1e-5, high=1.0, low_open=False),
    "output_interval": Field(float, 0.25, "d", "plate travel between field outputs (XDMF, PNG)",
                             low=0.0, low_open=True),
    "band_threshold": Field(float, 0.1, "v", "lab-frame speed above which material counts as flowing "
                            "(band angle theta and flow front eta)", low=1e-4, high=0.9),
    "top": Field(str, "fixed", "", "top boundary: 'fixed' (flat traction-free top z = 0; material lifted "
                 "through it leaves the plane) or 'moving' (ALE: a traction-free surface h(x, t) moved by the "
                 "kinematic condition, capped at bed.spill_height, the excess leaving the plane; operators "
                 "rebuilt every step; see docs/fem.md 'Free surface')", choices=("fixed", "moving")),
    "seed_band_angle": Field(float, 0.0, "deg", "initial condition: a band of critical-state material (phi = "
                             "material.phi_c, the paper's dilated band) from the plate tip to the surface at this angle "
                             "theta to the horizontal, seed_band_width wide, in the bed at phi0 (0 = none, a uniform bed); "
                             "a probe of whether the continuum keeps a band pinned in the material once it has one "
                             "(docs/localisation.md)", low=0.0, high=80.0),
    "seed_band_width": Field(float, 0.25, "d", "width, normal to the band, of the seeded band (seed_band_angle)",
                             low=0.0, low_open=True, high=1.0),
    "checkpoint_every": Field(float, 0.0, "d", "with an output folder: write fem_checkpoint.npz there after a step every "
                              "this much plate travel and after the last step (0: none); a run killed between them loses only "
                              "the steps since the last one", low=0.0),
    "resume": Field(bool, False, "", "continue from the fem_checkpoint.npz in the output folder when there is one: the "
                    "record is that of the uninterrupted run, bit for bit; with a longer drag.distance a finished run "
                    "is extended"),
    "max_steps": Field(int, 0, "", "stop after this many steps (0 = whole drag distance); for quick runs",
                       low=0),
}

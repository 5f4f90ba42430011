"""The paper's wedge model (Gravish, Umbanhowar & Goldman 2010), the analytic baseline.

See :mod:`csplow.wedge.model` for the closed forms and the A-B-C shear-band cycle.
"""

from .model import WedgeCycle, cycle, force, force_min, run, theta_max, theta_min

__all__ = ["WedgeCycle", "cycle", "force", "force_min", "run", "theta_max", "theta_min"]

"""taichi-isph: Incompressible SPH with pairwise-force capillarity (Nair & Pöschel 2017).

Call ``taichi_isph.runtime.init(arch, precision)`` (or ``ti.init``) before making a Simulation.
"""

__version__ = "0.1.0"

from .params import SimParams  # noqa: E402
from .particles import BODY, LIQUID, WALL  # noqa: E402

__all__ = ["SimParams", "LIQUID", "WALL", "BODY", "__version__"]


def __getattr__(name):  # Simulation imports Taichi kernels: load it on first use
    if name == "Simulation":
        from .simulation import Simulation

        return Simulation
    raise AttributeError(name)

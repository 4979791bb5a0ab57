"""geardyn: nonlinear dynamics of spur gear transmissions.

Mesh stiffness with sliding friction (potential energy method), a gear-bearing model with
backlash integrated as the piecewise-smooth system it is, and the analyses built on it.
"""

from geardyn._core import GeardynError, IntegrationError
from geardyn._core import __version__ as _core_version
from geardyn.analysis.basins import basins
from geardyn.analysis.frequency import frequency_response
from geardyn.analysis.maps import open_map, parameter_map
from geardyn.analysis.sweep import bifurcation
from geardyn.config import load_config
from geardyn.engine.simulate import simulate  # noqa: E402  (the function shadows its module name)
from geardyn.figures.basins import plot_basins
from geardyn.figures.maps import plot_parameter_map
from geardyn.model.geometry import Gear, GearPair
from geardyn.model.planetary import PlanetarySet
from geardyn.model.stiffness import (
    Breakage,
    Crack,
    DamagedMesh,
    FourierFit,
    MeshStiffness,
    Spall,
    TipRelief,
    TVMSVariant,
    damaged_mesh,
    fourier_fit,
    mesh_stiffness,
)
from geardyn.model.system import GearBearingSystem
from geardyn.model.train import GearTrain

__version__ = "0.1.0"
assert _core_version == __version__, "python package and compiled core versions differ"

__all__ = [
    "Breakage",
    "Crack",
    "DamagedMesh",
    "FourierFit",
    "Gear",
    "GearBearingSystem",
    "GearPair",
    "GearTrain",
    "PlanetarySet",
    "GeardynError",
    "IntegrationError",
    "MeshStiffness",
    "Spall",
    "TVMSVariant",
    "TipRelief",
    "basins",
    "bifurcation",
    "damaged_mesh",
    "open_map",
    "parameter_map",
    "plot_basins",
    "plot_parameter_map",
    "fourier_fit",
    "frequency_response",
    "load_config",
    "mesh_stiffness",
    "simulate",
]

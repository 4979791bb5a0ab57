"""Mesh stiffness of an involute spur pair: potential energy method with sliding friction
(tooth.py, fillet.py), the exact piecewise DTVMS (mesh.py) and its Fourier series (fourier.py)."""

from geardyn.stiffness.fourier import FourierFit, fourier_fit
from geardyn.stiffness.mesh import Breakpoint, MeshStiffness, mesh_stiffness

__all__ = ["Breakpoint", "FourierFit", "MeshStiffness", "fourier_fit", "mesh_stiffness"]

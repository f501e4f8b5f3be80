"""predyn: predictive dynamics of a 55-DOF digital human.

The public API, re-exported explicitly.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("predyn")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+source"

from predyn.dynamics.kinematics import center_of_mass, link_point, link_poses  # noqa: E402
from predyn.dynamics.lagrange import ExternalLoad, inverse_dynamics  # noqa: E402
from predyn.errors import InputError  # noqa: E402
from predyn.model.io import load_model, read_model  # noqa: E402
from predyn.model.schema import Model  # noqa: E402
from predyn.urdf import to_urdf  # noqa: E402

__all__ = [
    "ExternalLoad",
    "InputError",
    "Model",
    "center_of_mass",
    "inverse_dynamics",
    "link_point",
    "link_poses",
    "load_model",
    "read_model",
    "to_urdf",
]

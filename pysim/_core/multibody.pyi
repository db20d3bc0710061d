"""
Multibody tree: system description, mass matrix, dynamics, energy
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['DescriptionError', 'Integrator', 'Model', 'aba', 'configuration_rate', 'energy', 'external_forces', 'forward_dynamics', 'kinematics', 'load_description', 'mass_matrix', 'parse_description', 'rnea']
class DescriptionError(ValueError):
    pass
class Model:
    """
    Immutable multibody tree (body 0: prescribed base)
    """
    def bodies(self) -> list:
        """
        Body data as exported from the description (mass, inertia about the mass centre, vectors, pins)
        """
    def body_index(self, name: str) -> int:
        ...
    def bushings(self) -> list:
        ...
    def neutral(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Reference configuration q (zero angles, identity quaternions)
        """
    def point_forces(self) -> list:
        ...
    @property
    def nq(self) -> int:
        ...
    @property
    def num_bodies(self) -> int:
        ...
    @property
    def nv(self) -> int:
        ...
    @property
    def source(self) -> str:
        ...
class Integrator:
    """
    CVODE integration with piecewise-constant inputs
    """
    def __init__(self, model: Model, rtol: typing.SupportsFloat | typing.SupportsIndex = 1e-09, atol: typing.SupportsFloat | typing.SupportsIndex = 1e-12, max_steps: typing.SupportsInt | typing.SupportsIndex = 20000, method: str = 'adams') -> None:
        ...
    def advance(self, t: typing.SupportsFloat | typing.SupportsIndex, h: typing.SupportsFloat | typing.SupportsIndex, tau: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], point_force: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], q_IF2BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"] = ..., omega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ..., domega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ...) -> None:
        ...
    def set_state(self, t: typing.SupportsFloat | typing.SupportsIndex, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], q_IF2BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"] = ...) -> None:
        ...
    @property
    def last_rhs_evaluations(self) -> int:
        ...
    @property
    def last_steps(self) -> int:
        ...
    @property
    def q(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def q_IF2BB(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 1]"]:
        ...
    @property
    def t(self) -> float:
        ...
    @property
    def v(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
def aba(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], tau: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], q_IF2BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"] = ..., omega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ..., domega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ..., fext: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, n]"] | None = None) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    Forward dynamics (ABA) with joint forces tau and optional external forces fext ((n_bodies, 6), [n, f] per body in body axes at the mass centre, as external_forces returns), under the prescribed base motion
    """
def configuration_rate(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    ...
def energy(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], q_IF2BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"] = ..., omega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ...) -> tuple[float, float, float]:
    """
    (kinetic, potential, total) mechanical energy [J]
    """
def external_forces(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], point_force: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"]) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"], float]:
    """
    Force elements at (q, v), base at rest at identity: (spatial forces [n, f] per body in body axes at the mass centre, joint spring/damper forces, potential energy)
    """
def forward_dynamics(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], tau: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], point_force: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], q_IF2BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"] = ..., omega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ..., domega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ...) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    Forward dynamics with springs, dampers, bushings and point forces
    """
def kinematics(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], q_IF2BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"] = ..., omega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ...) -> tuple[list, list, list]:
    """
    Per body: rotation R (columns: body axes in IF), mass-centre position in IF, spatial velocity [omega; v_cm] in body axes
    """
def load_description(path: str, extra_block_types: collections.abc.Sequence[str] = []) -> Model:
    ...
def mass_matrix(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
    """
    Joint-space mass matrix (CRBA)
    """
def parse_description(text: str, source: str = '<string>', extra_block_types: collections.abc.Sequence[str] = []) -> Model:
    """
    Parse description text; raises DescriptionError (a ValueError) naming the source and line
    """
def rnea(model: Model, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], qdd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], q_IF2BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 1]"] = ..., omega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ..., domega_BB_BB: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ..., fext: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, n]"] | None = None) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    Inverse dynamics (RNEA) with optional external forces fext ((n_bodies, 6), as for aba)
    """

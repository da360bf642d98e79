"""Physical and numerical parameters of a simulation, validated at construction."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

import numpy as np

__all__ = ["PhysicsParams", "INTEGRATORS", "RANGES"]

INTEGRATORS = ("euler", "semi-implicit", "rk4", "implicit")
"""Names of the time integrators, in the order of their kernel codes."""

# name -> (low, high, low inclusive, high inclusive). Every range is finite: the products the
# kernel forms (spring constant x stretch, damping x speed, 1 / mass, travel / dt) then stay
# far from overflow, so no accepted value can turn a step into inf or NaN.
_RANGES = {
    "mass": (1e-6, 1e6, True, True),
    "k_regular": (0.0, 1e9, True, True),
    "k_face": (0.0, 1e9, True, True),
    "k_diagonal": (0.0, 1e9, True, True),
    "damping": (0.0, 1e9, True, True),
    "stiffness_damping": (0.0, 1e3, True, True),
    "drag": (0.0, 1e9, True, True),
    "gravity": (0.0, 1e4, True, True),
    "floor_stiffness": (0.0, 1e9, True, True),
    "floor_damping": (0.0, 1e9, True, True),
    "friction": (0.0, 100.0, True, True),
    "friction_velocity": (1e-9, 1e3, True, True),
    "dt": (1e-7, 1.0, True, True),
    "max_stretch": (1.0, 1e6, False, True),
    "max_substep_travel": (0.0, 1.0, False, True),
    "cg_tolerance": (0.0, 1.0, False, False),
    "muscle_strength": (0.0, 0.9, True, True),
    "contact_stiffness": (0.0, 1e9, True, True),
    "contact_damping": (0.0, 1e9, True, True),
    "contact_friction": (0.0, 100.0, True, True),
}
RANGES = _RANGES
"""name -> (low, high, low inclusive, high inclusive) of every float field of PhysicsParams"""
MAX_CG_ITERATIONS = 10_000
"""upper bound of PhysicsParams.cg_max_iterations"""


def _interval(low, high, low_inclusive=True, high_inclusive=False) -> str:
    return f"{'[' if low_inclusive else '('}{low:g}, {high:g}{']' if high_inclusive else ')'}"


def real_number(name: str, value, interval: str = "") -> float:
    """`value` as a float if it is a real number (not a bool, str, bytes or complex), else a
    ValueError naming `name` (and the allowed `interval`, if given)."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "fiu":
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        within = f" in {interval}" if interval else ""
        raise ValueError(f"{name} must be a real number{within}, got {value!r} "
                         f"({type(value).__name__})")
    try:
        return float(value)
    except OverflowError:  # an int too large for a float
        return math.inf if value > 0 else -math.inf


def check_range(name: str, value, low: float, high: float, low_inclusive=True,
                high_inclusive=False) -> float:
    """Return `value` as a float, or raise ValueError naming `name` and the allowed range."""
    interval = _interval(low, high, low_inclusive, high_inclusive)
    number = real_number(name, value, interval)
    above = number >= low if low_inclusive else number > low
    below = number <= high if high_inclusive else number < high
    if not (above and below):  # NaN fails both comparisons
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return number + 0.0  # -0.0 becomes 0.0: a sign that no caller expects


def check_integer(name: str, value, low: int = 1, high: int | None = None) -> int:
    """Return `value` as an int, or raise ValueError naming `name` and the range [low, high]."""
    interval = f"[{low}, {'inf)' if high is None else f'{high}]'}"
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    whole = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    if whole:
        try:
            whole = int(value) == value
        except (ValueError, OverflowError):  # NaN, inf
            whole = False
    if not whole or value < low or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer in {interval}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class PhysicsParams:
    """Parameters of the mass-spring model (SI units; y is up, the floor is y = 0).

    The defaults describe a unit cube of 8 kg that lands from a metre without visible sag:
    its fastest spring mode (w = 2 sqrt(2) sqrt(k/m) = 126 rad/s) and the floor
    (sqrt(k_floor/m) = 224 rad/s) are well inside the semi-implicit limit at dt = 1 ms.
    """

    mass: float = 1.0
    """mass of every particle in kg, in [1e-6, 1e6]"""
    k_regular: float = 2000.0
    """spring constant of REGULAR (edge) springs in N/m, in [0, 1e9]"""
    k_face: float = 2000.0
    """spring constant of FACE (face diagonal) springs in N/m, in [0, 1e9]"""
    k_diagonal: float = 2000.0
    """spring constant of DIAGONAL (body diagonal) springs in N/m, in [0, 1e9]"""
    damping: float = 5.0
    """spring damping kd in N s/m (Witkin's damped spring), in [0, 1e9]"""
    stiffness_damping: float = 0.0
    """Rayleigh stiffness-proportional damping beta in s, in [0, 1e3]: each spring's damping is
    damping + beta k, so that it follows the spring constant when that changes"""
    drag: float = 0.1
    """viscous drag per particle in N s/m, in [0, 1e9]"""
    gravity: float = 9.81
    """gravitational acceleration g in m/s^2 (pointing to -y), in [0, 1e4]"""
    floor_stiffness: float = 5.0e4
    """penalty stiffness of the floor in N/m per particle, in [0, 1e9]"""
    floor_damping: float = 200.0
    """penalty damping of the floor in N s/m per particle, in [0, 1e9]"""
    friction: float = 0.5
    """Coulomb friction coefficient mu of the floor, in [0, 100]"""
    friction_velocity: float = 1.0e-2
    """tangential speed in m/s below which friction is regularized (viscous), in [1e-9, 1e3]"""
    dt: float = 1.0e-3
    """time step of one substep in s, in [1e-7, 1]"""
    integrator: str = "semi-implicit"
    """one of "euler", "semi-implicit", "rk4", "implicit\""""
    max_stretch: float = 100.0
    """a spring longer than max_stretch times its rest length marks its body unstable, in (1, 1e6]"""
    max_substep_travel: float = 0.5
    """a particle moving farther than this fraction of the shortest rest length in one substep
    marks its body unstable: the time step no longer resolves the springs, in (0, 1]"""
    cg_tolerance: float = 1.0e-10
    """relative residual at which the implicit integrator's conjugate gradient stops, in (0, 1)"""
    cg_max_iterations: int = 200
    """iteration cap of the implicit integrator's conjugate gradient, in [1, 10000]"""
    muscle_strength: float = 0.3
    """how far a muscle reaches: an actuated cell's springs rest at L0 (1 + muscle_strength a)
    for an actuation a in [-1, 1] (0.7x to 1.3x by default; EvoGym spans 0.6x to 1.6x), in
    [0, 0.9]"""
    contact_stiffness: float = 5.0e4
    """penalty stiffness in N/m of a particle pressed into another component (the floor's),
    in [0, 1e9]"""
    contact_damping: float = 200.0
    """penalty damping in N s/m of contact between components (the floor's), in [0, 1e9]"""
    contact_friction: float = 0.5
    """Coulomb friction coefficient between components, in [0, 100]"""

    def __post_init__(self):
        for name, (low, high, low_inc, high_inc) in _RANGES.items():
            object.__setattr__(
                self, name, check_range(name, getattr(self, name), low, high, low_inc, high_inc)
            )
        if not isinstance(self.integrator, str) or self.integrator not in INTEGRATORS:
            raise ValueError(
                f"integrator must be one of {', '.join(map(repr, INTEGRATORS))}, "
                f"got {self.integrator!r}"
            )
        object.__setattr__(self, "cg_max_iterations",
                           check_integer("cg_max_iterations", self.cg_max_iterations,
                                         high=MAX_CG_ITERATIONS))

    def replace(self, **changes) -> "PhysicsParams":
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise ValueError(f"unknown PhysicsParams field(s): {', '.join(sorted(unknown))}")
        return replace(self, **changes)

    @property
    def stiffness(self) -> tuple[float, float, float]:
        """(k_regular, k_face, k_diagonal) in N/m, indexed by SpringType."""
        return (self.k_regular, self.k_face, self.k_diagonal)

"""Physical and numerical parameters of a simulation, validated at construction."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

__all__ = ["PhysicsParams", "INTEGRATORS"]

INTEGRATORS = ("euler", "semi-implicit", "rk4", "implicit")
"""Names of the time integrators, in the order of their kernel codes."""

# name -> (low, high, low inclusive, high inclusive)
_RANGES = {
    "mass": (0.0, math.inf, False, False),
    "k_regular": (0.0, math.inf, True, False),
    "k_face": (0.0, math.inf, True, False),
    "k_diagonal": (0.0, math.inf, True, False),
    "damping": (0.0, math.inf, True, False),
    "stiffness_damping": (0.0, math.inf, True, False),
    "drag": (0.0, math.inf, True, False),
    "gravity": (0.0, math.inf, True, False),
    "floor_stiffness": (0.0, math.inf, True, False),
    "floor_damping": (0.0, math.inf, True, False),
    "friction": (0.0, math.inf, True, False),
    "friction_velocity": (0.0, math.inf, False, False),
    "dt": (0.0, 1.0, False, True),
    "max_stretch": (1.0, math.inf, False, False),
    "max_substep_travel": (0.0, math.inf, False, False),
    "cg_tolerance": (0.0, 1.0, False, False),
}


def check_range(name: str, value, low: float, high: float, low_inclusive=True,
                high_inclusive=False) -> float:
    """Return `value` as a float, or raise ValueError naming `name` and the allowed range."""
    interval = f"{'[' if low_inclusive else '('}{low:g}, {high:g}{']' if high_inclusive else ')'}"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in {interval}, got {value!r}") from None
    above = number >= low if low_inclusive else number > low
    below = number <= high if high_inclusive else number < high
    if not (above and below):  # NaN fails both comparisons
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return number


def check_integer(name: str, value, low: int = 1) -> int:
    """Return `value` as an int, or raise ValueError naming `name` and the range [low, inf)."""
    try:
        whole = not isinstance(value, bool) and int(value) == value
    except (TypeError, ValueError, OverflowError):
        whole = False
    if not whole or value < low:
        raise ValueError(f"{name} must be an integer in [{low}, inf), got {value!r}")
    return int(value)


@dataclass(frozen=True)
class PhysicsParams:
    """Parameters of the mass-spring model (SI units; y is up, the floor is y = 0).

    The defaults describe a unit cube of 8 kg that lands from a metre without visible sag:
    its fastest spring mode (w = 2 sqrt(2) sqrt(k/m) = 126 rad/s) and the floor
    (sqrt(k_floor/m) = 224 rad/s) are well inside the semi-implicit limit at dt = 1 ms.
    """

    mass: float = 1.0
    """mass of every particle in kg, in (0, inf)"""
    k_regular: float = 2000.0
    """spring constant of REGULAR (edge) springs in N/m, in [0, inf)"""
    k_face: float = 2000.0
    """spring constant of FACE (face diagonal) springs in N/m, in [0, inf)"""
    k_diagonal: float = 2000.0
    """spring constant of DIAGONAL (body diagonal) springs in N/m, in [0, inf)"""
    damping: float = 5.0
    """spring damping kd in N s/m (Witkin's damped spring), in [0, inf)"""
    stiffness_damping: float = 0.0
    """Rayleigh stiffness-proportional damping beta in s, in [0, inf): each spring's damping is
    damping + beta k, so that it follows the spring constant when that changes"""
    drag: float = 0.1
    """viscous drag per particle in N s/m, in [0, inf)"""
    gravity: float = 9.81
    """gravitational acceleration g in m/s^2 (pointing to -y), in [0, inf)"""
    floor_stiffness: float = 5.0e4
    """penalty stiffness of the floor in N/m per particle, in [0, inf)"""
    floor_damping: float = 200.0
    """penalty damping of the floor in N s/m per particle, in [0, inf)"""
    friction: float = 0.5
    """Coulomb friction coefficient mu of the floor, in [0, inf)"""
    friction_velocity: float = 1.0e-2
    """tangential speed in m/s below which friction is regularized (viscous), in (0, inf)"""
    dt: float = 1.0e-3
    """time step of one substep in s, in (0, 1]"""
    integrator: str = "semi-implicit"
    """one of "euler", "semi-implicit", "rk4", "implicit\""""
    max_stretch: float = 100.0
    """a spring longer than max_stretch times its rest length marks its body unstable, in (1, inf)"""
    max_substep_travel: float = 0.5
    """a particle moving farther than this fraction of the shortest rest length in one substep
    marks its body unstable: the time step no longer resolves the springs, in (0, inf)"""
    cg_tolerance: float = 1.0e-10
    """relative residual at which the implicit integrator's conjugate gradient stops, in (0, 1)"""
    cg_max_iterations: int = 200
    """iteration cap of the implicit integrator's conjugate gradient, in [1, inf)"""

    def __post_init__(self):
        for name, (low, high, low_inc, high_inc) in _RANGES.items():
            object.__setattr__(
                self, name, check_range(name, getattr(self, name), low, high, low_inc, high_inc)
            )
        if self.integrator not in INTEGRATORS:
            raise ValueError(
                f"integrator must be one of {', '.join(map(repr, INTEGRATORS))}, "
                f"got {self.integrator!r}"
            )
        object.__setattr__(self, "cg_max_iterations",
                           check_integer("cg_max_iterations", self.cg_max_iterations))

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

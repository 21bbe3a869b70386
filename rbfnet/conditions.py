"""Flight condition of a two-dimensional airfoil: Mach number, speed, chord, pivot, moment reference.

Everything inside rbfnet is SI and radians. A :class:`Condition` is immutable and hashable, so it
can key caches of simulated histories.

Conventions (design card): pitch ``theta`` nose-up positive about the pivot at ``pivot_xc`` (a
fraction of the chord aft of the leading edge), plunge ``h`` positive up, ``Cm`` nose-up positive
about ``moment_ref_xc``. Nondimensional time ``s = 2 V t / c`` (semichords travelled), reduced
frequency ``k = omega c / (2 V)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["Condition", "SPEED_OF_SOUND_MPS"]

#: Speed of sound at sea level, ISA (m/s); the design card's default.
SPEED_OF_SOUND_MPS = 340.3


@dataclass(frozen=True)
class Condition:
    """A steady free stream and the geometry of the section.

    Attributes:
        mach: free-stream Mach number (dimensionless), 0 < mach < 1.
        speed_of_sound_mps: speed of sound a (m/s).
        chord_m: chord c (m).
        pivot_xc: pitch axis, fraction of chord from the leading edge.
        moment_ref_xc: moment reference point, fraction of chord from the leading edge.
    """

    mach: float
    speed_of_sound_mps: float = SPEED_OF_SOUND_MPS
    chord_m: float = 1.0
    pivot_xc: float = 0.25
    moment_ref_xc: float = 0.25

    def __post_init__(self) -> None:
        for name in ("mach", "speed_of_sound_mps", "chord_m", "pivot_xc", "moment_ref_xc"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"condition: {name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not 0.0 < self.mach < 1.0:
            raise ValueError(f"condition: mach must lie in (0, 1) (subsonic), got {self.mach}")
        if self.speed_of_sound_mps <= 0.0:
            raise ValueError(f"condition: speed_of_sound_mps must be positive, got {self.speed_of_sound_mps}")
        if self.chord_m <= 0.0:
            raise ValueError(f"condition: chord_m must be positive, got {self.chord_m}")
        for name in ("pivot_xc", "moment_ref_xc"):
            if not -1.0 <= getattr(self, name) <= 2.0:
                raise ValueError(f"condition: {name} must be a chord fraction in [-1, 2], got {getattr(self, name)}")

    @property
    def velocity_mps(self) -> float:
        """Free-stream speed V = M a (m/s)."""
        return self.mach * self.speed_of_sound_mps

    @property
    def beta(self) -> float:
        """Prandtl-Glauert factor sqrt(1 - M^2) (dimensionless)."""
        return math.sqrt(1.0 - self.mach**2)

    @property
    def semichord_time_s(self) -> float:
        """Time to travel one semichord, c / (2 V) (s); ``s = t / semichord_time_s``."""
        return self.chord_m / (2.0 * self.velocity_mps)

    def reduced_frequency(self, freq_hz: float) -> float:
        """k = omega c / (2 V) for a frequency in Hz."""
        return 2.0 * math.pi * freq_hz * self.semichord_time_s

    def frequency_hz(self, k: float) -> float:
        """Frequency in Hz of the reduced frequency k."""
        return k / (2.0 * math.pi * self.semichord_time_s)

    def metadata(self) -> dict[str, float]:
        """The file-header keys of the time-history format (design card)."""
        return {
            "mach": self.mach,
            "velocity_mps": self.velocity_mps,
            "speed_of_sound_mps": self.speed_of_sound_mps,
            "chord_m": self.chord_m,
            "pivot_xc": self.pivot_xc,
            "moment_ref_xc": self.moment_ref_xc,
        }

    def to_dict(self) -> dict[str, float]:
        """Plain dict that rebuilds the condition with ``Condition(**d)``."""
        return asdict(self)

"""Loads a CFD solver reports in fixed (inertial) axes, turned into the project's body loads.

SU2's ``CL, CD, CMz`` and OpenFOAM's ``forceCoeffs`` are measured in axes that do not turn with the
airfoil, and the moment is taken about a point that may stay put while the airfoil plunges. The
project wants ``CN`` along the body normal and ``Cm`` nose-up about the *moving* moment reference
(design card). This module holds the geometry both readers share.

Frame (the one both solvers' prescribed-motion cases use, see the OpenFOAM probe): x downstream
along the free stream, y up (the lift direction), z = x cross y out of the page. At rest the
airfoil lies on the x axis, leading edge at the origin, trailing edge at (c, 0). Nose-up pitch
lifts the leading edge: seen from +z that is a clockwise turn, a rotation about **-z**. Hence a
nose-up moment is the moment about -z, ``Cm = -Cmz``.

Kinematics (design card): the body pitches by theta about the pivot (chord fraction ``pivot_xc``)
and the pivot plunges by h (up). The chord station xi (fraction of c from the leading edge) sits at::

    x = xi_p c + (xi - xi_p) c cos(theta)
    y = h      - (xi - xi_p) c sin(theta)

Coefficients are per unit span: forces over q c, moments over q c^2 (q = rho V^2 / 2).
"""

from __future__ import annotations

import numpy as np

from ..conditions import Condition
from ..maneuvers import Motion

__all__ = ["NOSE_UP_AXIS", "body_point", "rest_point", "wind_to_body", "transfer_moment", "body_loads"]

#: the rotation axis of nose-up pitch in the fixed frame described above
NOSE_UP_AXIS = (0.0, 0.0, -1.0)


def body_point(motion: Motion, xc: float, condition: Condition) -> tuple[np.ndarray, np.ndarray]:
    """Where chord station ``xc`` of the moving airfoil is.

    Args:
        motion: the motion, (time,) arrays, SI and radians.
        xc: chord fraction from the leading edge (dimensionless).
        condition: chord and pivot.

    Returns:
        (x, y): two (time,) arrays (m) in the fixed frame of the module docstring.
    """
    c, xp = condition.chord_m, condition.pivot_xc
    arm = (xc - xp) * c  # signed distance pivot -> point along the chord (m)
    return xp * c + arm * np.cos(motion.theta), motion.h - arm * np.sin(motion.theta)


def rest_point(xc: float, condition: Condition) -> tuple[float, float]:
    """Chord station ``xc`` of the airfoil at rest (theta = 0, h = 0): (x, y) in m."""
    return xc * condition.chord_m, 0.0


def wind_to_body(cl: np.ndarray, cd: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(CN, CC) from lift and drag in the fixed free-stream axes, body pitched nose-up by theta.

    The body normal (up) is (sin theta, cos theta), the chord direction toward the leading edge
    is (-cos theta, sin theta) (rotate (0, 1) and (-1, 0) about -z by theta); project the force
    (CD, CL) onto them. CC is positive toward the leading edge, as ``rbfnet.aero.Loads`` defines it.

    Args:
        cl, cd: (time,) lift and drag coefficients (force over q c).
        theta: (time,) pitch, nose-up (rad).

    Returns:
        (CN, CC): two (time,) arrays.
    """
    s, c = np.sin(theta), np.cos(theta)
    return cl * c + cd * s, cl * s - cd * c


def transfer_moment(
    cm: np.ndarray,
    cl: np.ndarray,
    cd: np.ndarray,
    origin: tuple[np.ndarray, np.ndarray],
    target: tuple[np.ndarray, np.ndarray],
    chord_m: float,
) -> np.ndarray:
    """Move a nose-up pitching moment from point ``origin`` to point ``target``.

    With F the resultant force and M_z the moment about +z, M_z(Q) = M_z(P) + (P - Q) x F. The
    nose-up moment is -M_z, so in 2-D, with F = (Fx, Fy) = q c (CD, CL)::

        M(Q) = M(P) + (Qx - Px) Fy - (Qy - Py) Fx
        Cm(Q) = Cm(P) + [(Qx - Px) CL - (Qy - Py) CD] / c      (Cm = M / (q c^2))

    A lift acting behind P (Qx > Px) pitches the nose up about P, so moving the reference aft
    adds CL (Qx - Px)/c; a drag acting above P (the body plunged up, Qy > Py) pitches it nose-up
    about P, which the moment about Q does not see: subtract CD (Qy - Py)/c (the probe's
    ``Cm_c/4 = Cm_file - h C_Fx``).

    Args:
        cm: (time,) nose-up moment coefficient about ``origin``.
        cl, cd: (time,) force coefficients along fixed y and x.
        origin, target: (x, y) of P and Q (m), floats or (time,) arrays.
        chord_m: the chord c (m).

    Returns:
        (time,) nose-up moment coefficient about ``target``.
    """
    dx = (np.asarray(target[0]) - np.asarray(origin[0])) / chord_m
    dy = (np.asarray(target[1]) - np.asarray(origin[1])) / chord_m
    return cm + dx * cl - dy * cd


def body_loads(
    motion: Motion,
    condition: Condition,
    cl: np.ndarray,
    cd: np.ndarray,
    cm_origin: np.ndarray,
    origin: tuple[np.ndarray, np.ndarray],
) -> dict[str, np.ndarray]:
    """The project's loads from fixed-axis ones.

    Args:
        motion: the motion at the load samples, (time,) arrays.
        condition: chord, pivot and moment reference.
        cl, cd: (time,) lift and drag in the fixed free-stream axes.
        cm_origin: (time,) nose-up moment about ``origin``.
        origin: (x, y) of the point the solver took the moment about (m), fixed or moving.

    Returns:
        name -> (time,) array: ``CN, CC`` (body axes), ``CL, CD`` (as given), ``Cm`` (nose-up about
        ``condition.moment_ref_xc`` of the moving airfoil).
    """
    cn, cc = wind_to_body(cl, cd, motion.theta)
    ref = body_point(motion, condition.moment_ref_xc, condition)
    cm = transfer_moment(cm_origin, cl, cd, origin, ref, condition.chord_m)
    return {"CN": cn, "Cm": cm, "CL": np.asarray(cl, float), "CD": np.asarray(cd, float), "CC": cc}

"""The derived sweep axes of an SE(3) base: translation, linear speeds, added mass.

Each sets fields of an SE(3) scenario (:mod:`sasaki.scenario_se3`) from one
number, the others kept (the table of axes, their help and units, is
:data:`sasaki.sweep.spec.DERIVED`):

``translation_distance``, ``translation_azimuth_deg``, ``translation_elevation_deg``
    ``pT = p0 + d (cos e cos a, cos e sin a, sin e)``: the distance ``d = |pT - p0|``
    (m) and the direction of the displacement in the frame of the positions
    (azimuth ``a`` from x towards y, elevation ``e`` towards +z; in the ship
    convention of ``se3-auv``, x forward and z down, a negative elevation is a
    climb).  ``p0`` is kept, and whichever of the three is not given is the base's.
``linear_speed0``, ``linear_speedT``
    ``|V0|``, ``|VT|`` (m/s), the body-frame direction kept (body x if zero).
``plant_m_error``, ``plant_offset_error_x``, ``plant_offset_error_y``, ``plant_offset_error_z``
    Model error: the plant's mass ``m (1 + e)``, and its reference point's offset
    from the centre of mass ``c + e`` (m) along each body axis (the model's ``c``,
    ``vehicle.offset``, or the base's ``plant.offset`` where given), so the plant's
    centre of mass is not where the controller's model puts it.
``added_mass_anisotropy``
    The ratio ``r = M_a[1,1] / M_a[0,0]`` (sway over surge) of a diagonal added
    mass ``M_a = diag(a, b, c)`` (body x the long axis), set as
    ``diag(s, r s, r (c / b) s)`` with ``s = tr(M_a) / (1 + r + r c / b)``: the
    trace (the mean added mass, of the order of the displaced fluid's) and the
    heave/sway ratio ``c / b`` (1 for a body of revolution) are kept.  ``r = 1``
    is a body whose added mass is the same along and across (a sphere's): the
    Munk moment ``(M_a v) x v`` vanishes and the fluid does not couple rotation
    and translation; the REMUS 100 of ``se3-auv`` has ``r = 35.5 / 0.93 = 38``
    (a slender hull of length/diameter 7), so a sideways velocity costs 38 times
    the added mass of a forward one and the Munk moment turns the hull.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ScenarioError

__all__ = ["with_magnitude", "magnitudes", "changes", "AXES"]

#: the derived axes this module sets, in the order of :data:`sasaki.sweep.spec.DERIVED`
AXES = ("translation_distance", "translation_azimuth_deg", "translation_elevation_deg",
        "linear_speed0", "linear_speedT", "added_mass_anisotropy", "plant_m_error",
        "plant_offset_error_x", "plant_offset_error_y", "plant_offset_error_z")


def with_magnitude(v: Any, value: float) -> np.ndarray:
    """``v`` (an array of shape [3], or None) scaled to the norm ``value`` (x if ``v`` is
    zero or None), shape=[3]."""
    n = np.linalg.norm(v) if v is not None else 0.0
    out: np.ndarray = (v / n if n > 0 else np.array([1.0, 0.0, 0.0])) * value
    return out


def magnitudes(s: Any, d: dict[str, float], ends: tuple[tuple[str, str], ...],
               unit: str) -> dict[str, np.ndarray]:
    """The vectors ``attr`` of ``s`` scaled to the magnitudes ``d[axis]`` (in ``unit``,
    >= 0; :func:`with_magnitude`) for the pairs ``(axis, attr)`` of ``ends`` in ``d``."""
    ch = {}
    for end, attr in ends:
        if end in d:
            if not d[end] >= 0.0:
                raise ScenarioError(f"{end} is the magnitude |{attr}| ({unit}), >= 0; got "
                                    f"{d[end]!r} (a direction is set by maneuver.{attr})")
            ch[attr] = with_magnitude(getattr(s, attr), d[end])
    return ch


def changes(s: Any, d: dict[str, float]) -> dict[str, Any]:
    """The fields of the SE(3) scenario ``s`` that the axes ``d`` of :data:`AXES` set:
    ``pT``, ``V0``, ``VT``, ``added_mass``, ``plant_m``, ``plant_offset`` (see the
    module doc)."""
    ch: dict[str, Any] = {}
    if any(k.startswith("translation_") for k in d):
        ch["pT"] = _translation_end(s, d)
    ch.update(magnitudes(s, d, (("linear_speed0", "V0"), ("linear_speedT", "VT")), "m/s"))
    if "added_mass_anisotropy" in d:
        ch["added_mass"] = _added_mass(s.added_mass, d["added_mass_anisotropy"])
    if "plant_m_error" in d:
        ch["plant_m"] = (s.plant_m if s.plant_m is not None else s.m) * (1.0 + d["plant_m_error"])
    errs = [d.get(f"plant_offset_error_{a}", 0.0) for a in "xyz"]
    if any(f"plant_offset_error_{a}" in d for a in "xyz"):
        c = next((v for v in (s.plant_offset, s.body_offset) if v is not None), np.zeros(3))
        ch["plant_offset"] = np.asarray(c, float) + np.asarray(errs, float)
    return ch


def _translation_end(s: Any, d: dict[str, float]) -> np.ndarray:
    """``pT = p0 + dist (cos el cos az, cos el sin az, sin el)``, the base's where not given."""
    r = np.asarray(s.pT, float) - np.asarray(s.p0, float)
    dist = float(np.linalg.norm(r))
    n = r / dist if dist > 0 else np.array([1.0, 0.0, 0.0])
    dist = d.get("translation_distance", dist)
    if not dist >= 0.0:
        raise ScenarioError(f"translation_distance is |pT - p0| (m), >= 0; got {dist!r} "
                            "(a direction is set by translation_azimuth_deg and "
                            "translation_elevation_deg)")
    if "translation_azimuth_deg" in d or "translation_elevation_deg" in d:
        az = math.radians(d.get("translation_azimuth_deg", math.degrees(math.atan2(n[1], n[0]))))
        el = math.radians(d.get("translation_elevation_deg",
                                math.degrees(math.asin(max(-1.0, min(1.0, n[2]))))))
        n = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return np.asarray(s.p0, float) + dist * n


def _added_mass(Ma: np.ndarray | None, ratio: float) -> np.ndarray:
    """``diag(s, r s, r q s)``, ``q`` the base's heave/sway ratio and ``s`` keeping the
    trace, shape=[3, 3]."""
    if not (math.isfinite(ratio) and ratio > 0.0):
        raise ScenarioError(f"added_mass_anisotropy is the sway/surge ratio "
                            f"M_a[1,1] / M_a[0,0], > 0; got {ratio!r}")
    if Ma is None:
        raise ScenarioError("added_mass_anisotropy needs the base's vehicle.added_mass "
                            "(a body in a fluid); this base has none")
    a = np.asarray(Ma, float)
    diag = np.diag(a)
    if np.any(a != np.diag(diag)) or not np.all(diag > 0):
        raise ScenarioError(f"added_mass_anisotropy needs a diagonal vehicle.added_mass with "
                            f"entries > 0 (body x the surge axis), got {a.tolist()}")
    q = diag[2] / diag[1]
    s = float(diag.sum()) / (1.0 + ratio + ratio * q)
    return np.diag([s, ratio * s, ratio * q * s])

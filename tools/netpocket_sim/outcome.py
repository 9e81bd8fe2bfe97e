"""The capture outcome of one recorded run: where the target is relative to the pocket, how
the net holds it through the tow, and a one-word verdict (docs/outcome.md).

Signals (plant outputs; the stand-ins used when an older plant does not declare them):

- ``target.depth``, ``target.radial``: the target centre's depth from the root ring plane
  along the pocket axis -y_B and its distance from that axis, m (else computed from
  ``sc.q``, ``sc.r``, ``target.r`` and ``ring.y_root``);
- ``target.v_rel[1..3]``: target minus spacecraft velocity in the body frame, m/s (else
  R(q)^T (``target.v`` - ``sc.v``));
- ``contact.force_peak``, ``contact.face_force_peak``: the largest net-target and
  face-target force magnitudes over the internal steps of each communication step, N (else
  the sampled ``contact.force_norm`` and ``contact.face_force``, which can miss a short
  strike: ``force_peaks_from`` says which were used);
- ``contact.points`` (else ``contact.force_norm`` > 0) for net contact; ``phase`` for the tow.

Windows: the closure is the samples before the tow's start (``phase`` = 0; 0-10 s by
default), the tow the samples from it on (``phase`` >= 1; 10-20 s). The pocket is the
frustum of the eight straight rods (:class:`PocketGeometry`); from ``rod.t_close`` on it is
the closed pocket, before it the rods' shape at that time (a tow that starts before the rods
have closed is judged against the pocket it has).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .interface import FmuInterface, Scalar

FACE_FORCE_STRIKE_N = 100.0
"""Verdict ``struck``: the target struck the spacecraft's front face if the face force
(``contact.face_force_peak``) reaches this anywhere in the run, N (the paper's 100 N bound on
the collision force)."""
CONTACT_FRACTION_MIN = 0.5
"""Verdict ``lost``: the net holds the target if it is in contact with it in at least this
fraction of the tow samples (``contact.points`` > 0); fewer is ``lost``."""
DY_RATIO_TOLERANCE = 0.15
"""Verdict ``lost``: the target follows the tow if its displacement along y over the tow is
within this fraction of the spacecraft's, |dy_target / dy_sc - 1| <= 0.15; more is ``lost``."""
MIN_TOW_DISPLACEMENT_M = 1e-3
"""The ratio dy_target / dy_sc is formed (and its rule applied) only if the spacecraft moves
at least this far along y over the tow, m."""
DECAY_WINDOW_S = 1.0
"""The closure's force has decayed if its peak over the last ``DECAY_WINDOW_S`` of the closure
is below ``DECAY_FRACTION`` of the closure's peak (s)."""
DECAY_FRACTION = 0.10
"""See :data:`DECAY_WINDOW_S` and :data:`QUIET_SPAN_S`."""
QUIET_SPAN_S = 0.5
"""The capture collision has decayed once the force stays below ``DECAY_FRACTION`` of the
closure's peak for this long (s): ``collision_decay_s`` is the time from the peak to the start
of the first such span, wherever it falls (in the closure or in the tow). Half a second is
longer than the gaps between the bounces of a net that keeps striking the target (0.3 s on the
1 m mesh) and a twentieth of a phase."""

VERDICTS = ("escaped", "struck", "lost", "captured")
"""The verdicts in their precedence: the first rule that holds names the run."""

LABELS: dict[str, str] = {
    "verdict": "verdict (escaped > struck > lost > captured)",
    "closure_first_contact_s": "closure: first net-target contact (s)",
    "closure_force_peak_N": "closure: net-target force peak (N)",
    "closure_last_s_force_peak_N": "closure: force peak over its last second (N)",
    "closure_force_decayed": "closure: force decayed (last second < 10 % of peak)",
    "collision_peak_s": "capture collision: time of the closure's peak force (s)",
    "collision_decay_s": "capture collision: from its peak to 0.5 s below 10 % of it (s)",
    "tow_contact_fraction": "tow: fraction of samples with net contact",
    "tow_net_force_peak_N": "tow: net-target force peak (N)",
    "tow_face_force_peak_N": "tow: face-target force peak (N)",
    "face_force_peak_N": "face-target force peak, whole run (N)",
    "tow_dy_target_m": "tow: target displacement along y (m)",
    "tow_dy_sc_m": "tow: spacecraft displacement along y (m)",
    "tow_dy_ratio": "tow: displacement ratio target / spacecraft",
    "end_depth_m": "end: target depth along the pocket axis (m)",
    "end_radial_m": "end: target offset from the pocket axis (m)",
    "end_v_rel_mps": "end: target speed relative to the spacecraft (m/s)",
    "tow_pocket_margin_m": "tow: smallest margin of the centre inside the pocket (m)",
    "tow_inside_pocket": "tow: centre inside the pocket throughout",
    "escape_s": "first sample with the centre outside the pocket (s)",
    "pocket_depth_closed_m": "closed pocket: depth of the rod tips (m)",
    "force_peaks_from": "force peaks taken from",
}
"""Metric key -> table label, in the order the keys are reported."""


@dataclass(frozen=True)
class PocketGeometry:
    """The pocket the rods span (body frame; fmu/src/capture/rods.rs).

    Rod i is hinged at a vertex of the regular n-gon root ring (side ``ring_side``,
    circumradius R = a / (2 sin(pi/n)), in the plane y_B = -``y_root``) and folds inwards by
    theta(t), the quintic from 0 to theta_close = asin((R - r_tip_closed) / L) over
    0..``t_close``; its tip is at depth L cos(theta) and radius R - L sin(theta). The pocket at
    depth d (0 <= d <= L cos(theta)) is the n-gon through the rods, whose inner radius runs
    linearly from the ring's inradius R cos(pi/n) (6.977 m) at d = 0 to the tips' r_tip cos(pi/n)
    at the tip depth (0.554 m at 9.781 m once closed).

    Attributes:
        ring_side: a, m (``ring.side``).
        rod_length: L, m (``rod.length``).
        r_tip_closed: tip radius at full closure, m (``rod.r_tip_closed``).
        t_close: closing duration, s (``rod.t_close``).
        y_root: distance of the root ring plane from the spacecraft centre along -y_B, m
            (``ring.y_root``; only for depths computed from positions).
        n_rods: number of rods (8).
    """

    ring_side: float = 5.78
    rod_length: float = 12.0
    r_tip_closed: float = 0.6
    t_close: float = 10.0
    y_root: float = 1.0
    n_rods: int = 8

    def __post_init__(self) -> None:
        for name in ("ring_side", "rod_length", "t_close"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"pocket: {name} must be a positive finite number, got {v}")
        if not math.isfinite(self.y_root):
            raise ValueError(f"pocket: y_root must be finite, got {self.y_root}")
        if self.n_rods < 3:
            raise ValueError(f"pocket: {self.n_rods} rods cannot form a ring (need >= 3)")
        if not (math.isfinite(self.r_tip_closed) and 0.0 <= self.r_tip_closed <= self.circumradius):
            raise ValueError(
                f"pocket: r_tip_closed must lie in [0, {self.circumradius:.4f}] m, got {self.r_tip_closed}"
            )
        if self.circumradius - self.r_tip_closed > self.rod_length:
            raise ValueError(
                f"pocket: rods of {self.rod_length} m cannot reach radius {self.r_tip_closed} m "
                f"from the ring circumradius {self.circumradius:.4f} m"
            )

    @property
    def circumradius(self) -> float:
        """R = a / (2 sin(pi/n)), m (7.552 m)."""
        return self.ring_side / (2.0 * math.sin(math.pi / self.n_rods))

    @property
    def inradius(self) -> float:
        """R cos(pi/n), m (6.977 m): the pocket's inner radius at the root ring."""
        return self.circumradius * math.cos(math.pi / self.n_rods)

    @property
    def theta_close(self) -> float:
        """asin((R - r_tip_closed) / L), rad (35.4 deg)."""
        return math.asin((self.circumradius - self.r_tip_closed) / self.rod_length)

    @property
    def depth_closed(self) -> float:
        """The closed rods' tip depth L cos(theta_close), m (9.781 m)."""
        return self.rod_length * math.cos(self.theta_close)

    def rod_angle(self, t: np.ndarray | float) -> np.ndarray:
        """theta(t), rad: theta_close s(tau), tau = clip(t / t_close, 0, 1), s the quintic."""
        tau = np.clip(np.asarray(t, dtype=float) / self.t_close, 0.0, 1.0)
        return self.theta_close * tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)

    def tip_depth(self, theta: np.ndarray | float | None = None) -> np.ndarray:
        """L cos(theta), m (closed: theta_close)."""
        th = self.theta_close if theta is None else np.asarray(theta, dtype=float)
        return self.rod_length * np.cos(th)

    def inner_radius(self, depth: np.ndarray | float, theta: np.ndarray | float | None = None) -> np.ndarray:
        """The pocket's inner radius (the apothem of its n-gon section) at ``depth``, m: linear
        from R cos(pi/n) at depth 0 to (R - L sin(theta)) cos(pi/n) at the tip depth (closed
        pocket if ``theta`` is None). Outside [0, tip depth] the line is extended."""
        th = self.theta_close if theta is None else np.asarray(theta, dtype=float)
        c = math.cos(math.pi / self.n_rods)
        tip_inner = (self.circumradius - self.rod_length * np.sin(th)) * c
        frac = np.asarray(depth, dtype=float) / self.tip_depth(th)
        return self.inradius + (tip_inner - self.inradius) * frac

    def margin(
        self, depth: np.ndarray | float, radial: np.ndarray | float, theta: np.ndarray | float | None = None
    ) -> np.ndarray:
        """How far the centre is inside the pocket, m: min(depth, tip depth - depth, inner
        radius(depth) - radial); > 0 inside, <= 0 on or beyond a boundary."""
        d = np.asarray(depth, dtype=float)
        r = np.asarray(radial, dtype=float)
        return np.minimum(np.minimum(d, self.tip_depth(theta) - d), self.inner_radius(d, theta) - r)

    def inside(
        self, depth: np.ndarray | float, radial: np.ndarray | float, theta: np.ndarray | float | None = None
    ) -> np.ndarray:
        """0 < depth < tip depth and radial < inner radius(depth) (the closed pocket if
        ``theta`` is None)."""
        d = np.asarray(depth, dtype=float)
        r = np.asarray(radial, dtype=float)
        return (d > 0.0) & (d < self.tip_depth(theta)) & (r < self.inner_radius(d, theta))


_GEOMETRY_PARAMETERS = {
    "ring_side": "ring.side",
    "rod_length": "rod.length",
    "r_tip_closed": "rod.r_tip_closed",
    "t_close": "rod.t_close",
    "y_root": "ring.y_root",
}


def pocket_geometry_for(plant: FmuInterface | None, parameters: Mapping[str, Scalar]) -> PocketGeometry:
    """The run's pocket: each of ``ring.side``, ``rod.length``, ``rod.r_tip_closed``,
    ``rod.t_close``, ``ring.y_root`` as set in ``parameters``, else the plant's declared start
    value, else :class:`PocketGeometry`'s default (the plant's own defaults)."""
    values: dict[str, float] = {}
    for field_name, var in _GEOMETRY_PARAMETERS.items():
        if var in parameters:
            values[field_name] = float(parameters[var])
        elif plant is not None and plant.has(var) and plant.variables[var].start is not None:
            values[field_name] = float(plant.start_value(var))
    return PocketGeometry(**values)


# -- signals --------------------------------------------------------------------------------


def _names(data: np.ndarray) -> tuple[str, ...]:
    return tuple(data.dtype.names or ())


def _column(data: np.ndarray, *names: str) -> tuple[np.ndarray | None, str | None]:
    """The first of ``names`` that is recorded, as floats, with its name."""
    for n in names:
        if n in _names(data):
            return data[n].astype(float), n
    return None, None


def _vector(data: np.ndarray, base: str, n: int) -> np.ndarray | None:
    names = [f"{base}[{i}]" for i in range(1, n + 1)]
    if not all(x in _names(data) for x in names):
        return None
    return np.column_stack([data[x].astype(float) for x in names])


def _to_body(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(q)^T v per row: inertial vectors in the body frame (q scalar first, body to inertial)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    q0, u = q[:, :1], q[:, 1:]
    # R^T v = v - 2 q0 (u x v) + 2 u x (u x v)
    uv = np.cross(u, v)
    return v - 2.0 * q0 * uv + 2.0 * np.cross(u, uv)


def pocket_coordinates(data: np.ndarray, pocket: PocketGeometry) -> tuple[np.ndarray, np.ndarray] | None:
    """(depth, radial) of the target centre per sample, m: the plant's ``target.depth`` and
    ``target.radial``, else from the positions and attitude (None if neither is recorded)."""
    depth, _ = _column(data, "target.depth")
    radial, _ = _column(data, "target.radial")
    if depth is not None and radial is not None:
        return depth, radial
    q, rs, rt = _vector(data, "sc.q", 4), _vector(data, "sc.r", 3), _vector(data, "target.r", 3)
    if q is None or rs is None or rt is None:
        return None
    p = _to_body(q, rt - rs)
    return -p[:, 1] - pocket.y_root, np.hypot(p[:, 0], p[:, 2])


def relative_velocity(data: np.ndarray) -> np.ndarray | None:
    """Target minus spacecraft velocity in the body frame per sample, m/s (``target.v_rel``,
    else from ``target.v``, ``sc.v`` and ``sc.q``; None if neither is recorded)."""
    v = _vector(data, "target.v_rel", 3)
    if v is not None:
        return v
    q, vs, vt = _vector(data, "sc.q", 4), _vector(data, "sc.v", 3), _vector(data, "target.v", 3)
    if q is None or vs is None or vt is None:
        return None
    return _to_body(q, vt - vs)


def tow_start(data: np.ndarray, default: float = 10.0) -> float:
    """The tow's start, s: the first sample with ``phase`` >= 1, else ``default`` (also when
    the recorded phase never reaches the tow)."""
    t = data["time"].astype(float)
    phase, _ = _column(data, "phase")
    if phase is not None and np.any(phase >= 1):
        return float(t[np.flatnonzero(phase >= 1)[0]])
    return float(default)


# -- the outcome ----------------------------------------------------------------------------


def decide(inside: bool, face_force_peak: float, contact_fraction: float, dy_ratio: float | None) -> str:
    """The verdict: ``escaped`` if the centre left the pocket during the tow, else ``struck``
    if the face force reached :data:`FACE_FORCE_STRIKE_N`, else ``lost`` if the net touched
    the target in fewer than :data:`CONTACT_FRACTION_MIN` of the tow samples or
    |dy_ratio - 1| > :data:`DY_RATIO_TOLERANCE` (not applied when ``dy_ratio`` is None), else
    ``captured``."""
    if not inside:
        return "escaped"
    if face_force_peak >= FACE_FORCE_STRIKE_N:
        return "struck"
    if contact_fraction < CONTACT_FRACTION_MIN:
        return "lost"
    if dy_ratio is not None and abs(dy_ratio - 1.0) > DY_RATIO_TOLERANCE:
        return "lost"
    return "captured"


def outcome_metrics(
    data: np.ndarray, pocket: PocketGeometry = PocketGeometry(), t_tow_default: float = 10.0
) -> dict[str, float | bool | str]:
    """The capture outcome of a recorded run (keys and labels: :data:`LABELS`).

    Closure keys need the contact signals and at least one closure sample; tow keys need at
    least two tow samples; ``verdict`` needs the tow's pocket coordinates, net contact, face
    force and the y positions of both bodies. A key whose signals were not recorded is absent.
    ``closure_force_decayed`` is formed only if the run reached the tow (the closure is whole);
    a closure without contact counts as decayed.
    """
    t = data["time"].astype(float)
    if t.size == 0:
        return {}
    out: dict[str, float | bool | str] = {}
    t_tow = tow_start(data, t_tow_default)
    closure = t < t_tow
    tow = ~closure

    force, force_name = _column(data, "contact.force_peak", "contact.force_norm")
    face, face_name = _column(data, "contact.face_force_peak", "contact.face_force")
    points, _ = _column(data, "contact.points")
    if points is not None:
        touching = points > 0
    elif force is not None:
        touching = force > 0
    else:
        touching = None
    if force_name is not None or face_name is not None:
        sampled = force_name == "contact.force_norm" or face_name == "contact.face_force"
        out["force_peaks_from"] = "samples" if sampled else "internal steps"

    # the closure
    if np.any(closure):
        if touching is not None:
            hit = np.flatnonzero(touching & closure)
            if hit.size:
                out["closure_first_contact_s"] = float(t[hit[0]])
        if force is not None:
            peak = float(np.max(force[closure]))
            late = closure & (t >= t_tow - DECAY_WINDOW_S)
            last = float(np.max(force[late])) if np.any(late) else 0.0
            out["closure_force_peak_N"] = peak
            out["closure_last_s_force_peak_N"] = last
            if np.any(tow):
                out["closure_force_decayed"] = bool(last < DECAY_FRACTION * peak) if peak > 0 else True
            if peak > 0:
                out.update(collision_decay(t, force, closure, peak))

    if face is not None:
        out["face_force_peak_N"] = float(np.max(face))
    coords = pocket_coordinates(data, pocket)
    if coords is not None:
        out["pocket_depth_closed_m"] = pocket.depth_closed
    k = np.flatnonzero(tow)
    if k.size < 2:
        return _ordered(out)

    # the tow
    fraction = None
    if touching is not None:
        fraction = float(np.count_nonzero(touching[k])) / k.size
        out["tow_contact_fraction"] = fraction
    if force is not None:
        out["tow_net_force_peak_N"] = float(np.max(force[k]))
    if face is not None:
        out["tow_face_force_peak_N"] = float(np.max(face[k]))
    ratio = None
    have_y = "sc.r[2]" in _names(data) and "target.r[2]" in _names(data)
    if have_y:
        ys, yt = data["sc.r[2]"].astype(float), data["target.r[2]"].astype(float)
        dy_sc, dy_t = float(ys[k[-1]] - ys[k[0]]), float(yt[k[-1]] - yt[k[0]])
        out["tow_dy_target_m"] = dy_t
        out["tow_dy_sc_m"] = dy_sc
        if abs(dy_sc) >= MIN_TOW_DISPLACEMENT_M:
            ratio = dy_t / dy_sc
            out["tow_dy_ratio"] = ratio
    inside = None
    if coords is not None:
        depth, radial = coords
        out["end_depth_m"] = float(depth[-1])
        out["end_radial_m"] = float(radial[-1])
        theta = pocket.rod_angle(t[k])
        margin = pocket.margin(depth[k], radial[k], theta)
        ins = pocket.inside(depth[k], radial[k], theta)
        inside = bool(np.all(ins))
        out["tow_pocket_margin_m"] = float(np.min(margin))
        out["tow_inside_pocket"] = inside
        if not inside:
            out["escape_s"] = float(t[k[np.flatnonzero(~ins)[0]]])
    v_rel = relative_velocity(data)
    if v_rel is not None:
        out["end_v_rel_mps"] = float(np.linalg.norm(v_rel[-1]))
    if inside is not None and face is not None and fraction is not None and have_y:
        out["verdict"] = decide(inside, float(np.max(face)), fraction, ratio)
    return _ordered(out)


def collision_decay(t: np.ndarray, force: np.ndarray, closure: np.ndarray, peak: float) -> dict[str, float]:
    """The capture collision's decay (the seed paper, section 4.1: "the capture collision force
    will rapidly decay to near 0 after the collision"): ``collision_peak_s``, the first sample
    of the closure at its peak force ``peak`` (N), and ``collision_decay_s``, the time from it
    to the start of the first span of at least :data:`QUIET_SPAN_S` with the force below
    ``DECAY_FRACTION peak`` (absent if the run has no such span).

    ``force[i]`` is the largest force over the interval (t[i-1], t[i]], so a span of samples
    i0..i1 below the threshold is quiet from t[i0-1] to t[i1].
    """
    i_peak = int(np.flatnonzero(closure & (force == peak))[0])
    out = {"collision_peak_s": float(t[i_peak])}
    below = force < DECAY_FRACTION * peak
    i = i_peak + 1
    while i < t.size:
        if not below[i]:
            i += 1
            continue
        j = i
        while j + 1 < t.size and below[j + 1]:
            j += 1
        if t[j] - t[i - 1] >= QUIET_SPAN_S - 1e-9:
            out["collision_decay_s"] = float(t[i - 1] - t[i_peak])
            break
        i = j + 1
    return out


def _ordered(values: dict[str, float | bool | str]) -> dict[str, float | bool | str]:
    """``values`` in the order of :data:`LABELS` (the verdict first)."""
    return {k: values[k] for k in LABELS if k in values}

"""The metrics of one recorded run, as a flat table (for CSV rows and a Markdown report).

Windows (docs/design/system.md §9): the capture phase is [t_0, t_tow) and the tow [t_tow, t_end] (from the
plant's ``phase`` output when recorded, else ``t_tow`` = 10 s); jitter, windowed RMS and tow
force statistics are taken over the tow (or, for runs that end before it, over the second half
of the run); the impact excursion over ``impact_window`` s after the first contact. The capture
outcome (:mod:`.outcome`, docs/outcome.md) joins them: where the target is relative to the
pocket, how the net holds it through the tow and the run's one-word ``verdict``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from . import metrics as m
from . import outcome
from .interface import FmuInterface, Scalar
from .outcome import PocketGeometry

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Windows:
    """Metric windows, s.

    Attributes:
        t_tow: start of the tow when the plant does not output ``phase`` (docs/design/system.md §5: 10 s).
        impact_window: length of the impact-excursion window after the first contact.
        rms_window: length of the moving mean of the windowed RMS.
    """

    t_tow: float = 10.0
    impact_window: float = 2.0
    rms_window: float = 1.0


@dataclass(frozen=True)
class TowReference:
    """The spacecraft's position reference the controller follows (its guidance): the
    sustained tow r_ref(t) = r0 + n s(t), s = :func:`metrics.sustained_tow_profile`,
    n = direction / |direction|.

    Attributes:
        t_start: start of the tow, s.
        duration: time after t_start at which the reference has moved ``distance``, s (> 0).
        distance: d, m.
        ramp: rise time of the tow acceleration, s (> 0).
        direction: n before normalisation (inertial), non-zero.
        origin: r0, the reference before the tow, m (inertial).
    """

    t_start: float = 10.0
    duration: float = 10.0
    distance: float = 1.0
    ramp: float = 2.0
    direction: tuple[float, float, float] = (0.0, 1.0, 0.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        n = np.asarray(self.direction, dtype=float)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0.0:
            raise ValueError(f"tow.direction: must be a finite non-zero 3-vector, got {self.direction}")
        o = np.asarray(self.origin, dtype=float)
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise ValueError(f"tow.r0: must be a finite 3-vector, got {self.origin}")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"tow.duration: must be a positive number of s, got {self.duration}")
        if not (np.isfinite(self.ramp) and self.ramp > 0):
            raise ValueError(f"tow.ramp: must be a positive number of s, got {self.ramp}")

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """r_ref(t), (N, 3) m."""
        n = np.asarray(self.direction, dtype=float)
        n = n / np.linalg.norm(n)
        s = m.sustained_tow_profile(t, self.t_start, self.duration, self.distance, self.ramp)
        return np.asarray(self.origin, dtype=float)[None, :] + s[:, None] * n[None, :]


def _parameter(controller: FmuInterface, parameters: Mapping[str, Scalar], name: str, default: float) -> float:
    """A controller parameter's value: set in ``parameters``, else the FMU's start, else ``default``."""
    if name in parameters:
        return float(parameters[name])
    if controller.has(name) and controller.variables[name].start is not None:
        return float(controller.start_value(name))
    return default


def tow_reference_for(controller: FmuInterface, parameters: Mapping[str, Scalar]) -> TowReference | None:
    """The tow reference the controller follows, if it declares one.

    A controller that declares no parameter whose name starts with ``tow`` holds the origin:
    None. Otherwise ``tow.t_start``, ``tow.duration``, ``tow.distance``, ``tow.ramp``,
    ``tow.direction[1..3]`` and ``tow.r0[1..3]`` (set in ``parameters``, else the FMU's start
    values, else 10 s, 10 s, 1 m, 2 s, +y, origin) are used.
    """
    names = [n for n in controller.parameters if n.startswith("tow")]
    if not names:
        return None
    return TowReference(
        t_start=_parameter(controller, parameters, "tow.t_start", 10.0),
        duration=_parameter(controller, parameters, "tow.duration", 10.0),
        distance=_parameter(controller, parameters, "tow.distance", 1.0),
        ramp=_parameter(controller, parameters, "tow.ramp", 2.0),
        direction=tuple(_parameter(controller, parameters, f"tow.direction[{i}]", d) for i, d in zip((1, 2, 3), (0.0, 1.0, 0.0))),
        origin=tuple(_parameter(controller, parameters, f"tow.r0[{i}]", 0.0) for i in (1, 2, 3)),
    )


def attitude_reference_for(controller: FmuInterface, parameters: Mapping[str, Scalar]) -> np.ndarray | None:
    """The desired attitude q_d = ``q_d[1..4]`` the controller holds (set in ``parameters``,
    else its start values), normalised; None if the controller declares none (identity)."""
    if len(controller.vector_names("q_d", "parameter")) != 4:
        return None
    q = np.array([_parameter(controller, parameters, f"q_d[{i}]", 1.0 if i == 1 else 0.0) for i in (1, 2, 3, 4)])
    n = np.linalg.norm(q)
    if not (np.isfinite(n) and n > 0):
        raise ValueError(f"q_d: not an attitude quaternion: {q}")
    return q / n


def _uniform_length(t: np.ndarray) -> int:
    """How many leading samples of ``t`` lie on its first spacing's grid: a run that ended in
    fmi2Discard has one last sample at fmi2LastSuccessfulTime, off the communication grid."""
    dt = np.diff(t)
    if dt.size == 0:
        return int(t.size)
    off = np.flatnonzero(np.abs(dt - dt[0]) > 1e-6 * dt[0] + 1e-12)
    return int(t.size) if off.size == 0 else int(off[0]) + 1


def _vector(data: np.ndarray, base: str) -> np.ndarray | None:
    names = [n for n in data.dtype.names or () if n.startswith(base + "[")]
    if not names:
        return None
    names.sort(key=lambda s: int(s[len(base) + 1 : -1]))
    return np.column_stack([data[n].astype(float) for n in names])


def run_metrics(
    data: np.ndarray,
    windows: Windows = Windows(),
    q_ref: np.ndarray | None = None,
    r_ref: Callable[[np.ndarray], np.ndarray] | None = None,
    pocket: PocketGeometry | None = None,
) -> dict[str, float | bool | str]:
    """The metrics (docs/design/system.md §9) of a recorded run (a :class:`~.master.SimulationResult`'s data),
    then the capture outcome of :func:`~.outcome.outcome_metrics` against ``pocket`` (the
    plant's default pocket if None; :func:`~.outcome.pocket_geometry_for` gives a run's).

    Keys: ``<metric>.<axis>`` for per-axis metrics, e.g. ``att_jitter_deg.y``,
    ``pos_rms_m.z``; scalars ``first_contact_s``, ``tow_force_max_N``, ``tow_force_mean_N``,
    ``tow_force_rms_N``, ``t_end_s``, ``t_tow_s`` (start of the window of the jitter, RMS and
    tow force). With ``contact.face_force`` recorded: ``face_force_max_N``,
    ``first_face_contact_s`` (if the target struck the spacecraft's front face) and
    ``<att|pos>_jitter_prestrike_<unit>.<axis>``, the jitter amplitude over the tow window up to
    the last sample before the strike (the whole window without one; absent if the strike
    leaves fewer than 2 tow samples before it): the paper's capture has no strike, and the
    strike's shake dominates the jitter of the runs that have one. Metrics whose signals were
    not recorded are absent; the impact excursion is NaN-free: absent when no contact happened.
    The outcome's values are floats but for ``verdict`` and ``force_peaks_from`` (words) and
    ``closure_force_decayed``, ``tow_inside_pocket`` (bools).
    """
    t = data["time"].astype(float)
    out: dict[str, float | bool | str] = {"t_end_s": float(t[-1])}
    if t.size < 3:
        raise ValueError(f"data: {t.size} samples; metrics need at least 3")
    phase = data["phase"] if "phase" in (data.dtype.names or ()) else None
    if phase is not None and np.any(phase >= 1):
        t_tow = float(t[np.flatnonzero(phase >= 1)[0]])
    else:
        t_tow = windows.t_tow
    if t_tow >= t[-1] - 2 * (t[1] - t[0]):
        t_tow = float(t[0] + 0.5 * (t[-1] - t[0]))  # short run: second half
    out["t_tow_s"] = t_tow
    span = t[-1] - t_tow
    rms_window = min(windows.rms_window, 0.5 * span)

    contact = None
    for name in ("contact.force_norm", "contact.points"):
        if name in (data.dtype.names or ()):
            contact = data[name].astype(float)
            break
    t_c = None if contact is None else m.first_contact_time(t, contact)
    if t_c is not None:
        out["first_contact_s"] = t_c

    errors: dict[str, np.ndarray] = {}
    q = _vector(data, "sc.q")
    if q is not None:
        errors["att"] = m.attitude_error_deg(q, q_ref)
    r = _vector(data, "sc.r")
    if r is not None:
        errors["pos"] = m.position_error(r, None if r_ref is None else r_ref(t))
    units = {"att": "deg", "pos": "m"}
    # The target striking the spacecraft's front face (a collision on the spacecraft itself),
    # which the paper's capture does not have: its first sample, if any.
    face = data["contact.face_force"].astype(float) if "contact.face_force" in (data.dtype.names or ()) else None
    strike = None if face is None else np.flatnonzero(face > 0.0)
    t_strike = float(t[strike[0]]) if strike is not None and strike.size else None
    # The tow window before the strike: [t_tow, last sample before it] (the whole tow window
    # without a strike); None if the strike leaves fewer than 2 samples of tow before it.
    pre_strike_end = None
    if face is not None:
        if t_strike is None:
            pre_strike_end = float(t[-1])
        else:
            before = t[(t >= t_tow) & (t < t_strike)]
            if before.size >= 2:
                pre_strike_end = float(before[-1])
    # The windowed RMS needs uniform samples: it leaves out a discarded run's last, partial one.
    nu = _uniform_length(t)
    for key, e in errors.items():
        u = units[key]
        per_axis = {
            f"{key}_peak_{u}": m.peak(e),
            f"{key}_jitter_{u}": m.jitter_amplitude(t, e, t_tow, None),
            f"{key}_rms_{u}": m.windowed_rms(t[:nu], e[:nu], rms_window, t_tow, None),
        }
        if pre_strike_end is not None:
            per_axis[f"{key}_jitter_prestrike_{u}"] = m.jitter_amplitude(t, e, t_tow, pre_strike_end)
        if t_c is not None and t_c < t[-1]:
            w = min(windows.impact_window, float(t[-1] - t_c))
            if w > 0:
                per_axis[f"{key}_impact_{u}"] = m.impact_excursion(t, e, t_c, w)
        for name, values in per_axis.items():
            for axis, v in zip(AXES, values):
                out[f"{name}.{axis}"] = float(v)

    force = None
    if "contact.force_norm" in (data.dtype.names or ()):
        force = data["contact.force_norm"].astype(float)
    elif _vector(data, "contact.force") is not None:
        force = _vector(data, "contact.force")
    if force is not None:
        s = m.force_stats(t, force, t_tow, None)
        out.update(tow_force_max_N=s.max, tow_force_mean_N=s.mean, tow_force_rms_N=s.rms)
    if face is not None:
        out["face_force_max_N"] = float(np.max(face)) if face.size else 0.0
        if t_strike is not None:
            out["first_face_contact_s"] = t_strike
    out.update(outcome.outcome_metrics(data, pocket or PocketGeometry(), windows.t_tow))
    return out


_LABELS = {
    "att_peak_deg": "attitude error peak (deg)",
    "att_jitter_deg": "attitude jitter amplitude, tow (deg)",
    "att_rms_deg": "attitude windowed RMS, tow (deg)",
    "att_impact_deg": "attitude impact excursion (deg)",
    "att_jitter_prestrike_deg": "attitude jitter amplitude, tow before the face strike (deg)",
    "pos_peak_m": "position error peak (m)",
    "pos_jitter_m": "position jitter amplitude, tow (m)",
    "pos_rms_m": "position windowed RMS, tow (m)",
    "pos_impact_m": "position impact excursion (m)",
    "pos_jitter_prestrike_m": "position jitter amplitude, tow before the face strike (m)",
    "t_end_s": "end of the run (s)",
    "t_tow_s": "start of the tow window (s)",
    "first_contact_s": "first net-target contact (s)",
    "tow_force_max_N": "contact force while towing, max (N)",
    "tow_force_mean_N": "contact force while towing, mean (N)",
    "tow_force_rms_N": "contact force while towing, RMS (N)",
    "face_force_max_N": "target on the spacecraft's front face, max (N)",
    "first_face_contact_s": "first target-face contact (s)",
}


def _cell(value: float | bool | str) -> str:
    """A table cell: bools as yes / no, words as they are, numbers to 6 digits."""
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    return f"{value:.6g}"


def metrics_markdown(values: Mapping[str, float | bool | str], title: str = "") -> str:
    """A Markdown table: per-axis metrics as rows with x, y, z columns, then scalars, then the
    capture outcome (the keys of :data:`.outcome.LABELS`) in a table of its own."""
    lines = [f"### {title}", ""] if title else []
    lines += ["| metric | x | y | z |", "| --- | ---: | ---: | ---: |"]
    seen: list[str] = []
    for key in values:
        if "." in key and key.rsplit(".", 1)[1] in AXES:
            base = key.rsplit(".", 1)[0]
            if base not in seen:
                seen.append(base)
    for base in seen:
        cells = [f"{values.get(f'{base}.{a}', float('nan')):.4g}" for a in AXES]
        lines.append(f"| {_LABELS.get(base, base)} | " + " | ".join(cells) + " |")
    scalars = [k for k in values if not ("." in k and k.rsplit(".", 1)[1] in AXES)]
    plain = [k for k in scalars if k not in outcome.LABELS]
    if plain:
        lines += ["", "| quantity | value |", "| --- | ---: |"]
        lines += [f"| {_LABELS.get(k, k)} | {_cell(values[k])} |" for k in plain]
    result = [k for k in scalars if k in outcome.LABELS]
    if result:
        lines += ["", "| capture outcome | value |", "| --- | ---: |"]
        lines += [f"| {outcome.LABELS[k]} | {_cell(values[k])} |" for k in result]
    return "\n".join(lines) + "\n"


def _plain(value: object) -> object:
    """A JSON-ready value: numpy scalars as Python ones, non-finite floats as None."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def metrics_json(values: Mapping[str, float | bool | str], **extra: object) -> str:
    """The metrics as a JSON object (``extra`` keys first, e.g. the scenario and the run's
    status; non-finite numbers as null), indented, with a final newline."""
    doc = {k: _plain(v) for k, v in extra.items()}
    doc["metrics"] = {k: _plain(v) for k, v in values.items()}
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"

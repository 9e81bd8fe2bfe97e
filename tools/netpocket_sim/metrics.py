"""The metrics of docs/design/system.md §9, on sampled signals.

Per axis, the small-angle attitude error e_i = 2 sign(q_e0) q_e,i (in deg, from the plant's
quaternion and a reference; identity by default), with q_e = q_ref* (x) q (Hamilton, scalar
first); the same for position, e = r - r_ref (m). On an error signal e (N samples x n axes):

- impact excursion: max over [t_c, t_c + window] of |e_i(t) - e_i(t_c)|, t_c the first contact;
- jitter amplitude: (max - min) / 2 of e_i over a window;
- windowed RMS: RMS of e_i minus its centred moving mean (ECSS-style relative error);
- peak: max |e_i| over the whole run;
- collision force statistics (max, mean, RMS) over a window, e.g. while towing.

All functions check their inputs and raise ValueError naming the argument and the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# -- input checks ---------------------------------------------------------------------------


def _as_2d(name: str, x: np.ndarray | list, cols: int | None = None) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"{name}: must be 1-D or 2-D (samples x axes), got shape {a.shape}")
    if cols is not None and a.shape[1] != cols:
        raise ValueError(f"{name}: must have {cols} columns, got shape {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name}: no samples")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a))[0][0])
        raise ValueError(f"{name}: non-finite value at sample {k}")
    return a


def _time(t: np.ndarray | list, n: int) -> np.ndarray:
    a = np.asarray(t, dtype=float)
    if a.ndim != 1 or a.shape[0] != n:
        raise ValueError(f"t: must be 1-D with {n} samples (one per row of the signal), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("t: non-finite time")
    if n > 1 and np.any(np.diff(a) <= 0):
        raise ValueError("t: must be strictly increasing")
    return a


def _window(t: np.ndarray, t0: float | None, t1: float | None) -> np.ndarray:
    lo = t[0] if t0 is None else t0
    hi = t[-1] if t1 is None else t1
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"window: bounds must be finite, got [{lo}, {hi}]")
    if hi < lo:
        raise ValueError(f"window: end {hi} s is before start {lo} s")
    eps = 1e-9 * max(1.0, abs(hi))
    m = (t >= lo - eps) & (t <= hi + eps)
    if not np.any(m):
        raise ValueError(f"window: no sample in [{lo}, {hi}] s (signal covers [{t[0]}, {t[-1]}] s)")
    return m


# -- errors from the states -----------------------------------------------------------------


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b of (N, 4) scalar-first quaternions (broadcasting)."""
    a0, a1, a2, a3 = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    b0, b1, b2, b3 = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        [
            a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
        ],
        axis=-1,
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """q* = (q0, -q1, -q2, -q3)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def attitude_error_deg(q: np.ndarray, q_ref: np.ndarray | None = None) -> np.ndarray:
    """Small-angle attitude error per body axis, deg: e_i = 2 sign(q_e0) q_e,i, q_e = q_ref* (x) q.

    Args:
        q: (N, 4) attitude quaternions (scalar first, unit norm to 1e-6).
        q_ref: (4,) or (N, 4) reference; identity if None.

    Returns:
        (N, 3) errors in degrees (for small angles, the rotation angle about each body axis).
    """
    q = _as_2d("q", q, 4)
    norm = np.linalg.norm(q, axis=1)
    bad = np.abs(norm - 1.0) > 1e-6
    if np.any(bad):
        k = int(np.argmax(bad))
        raise ValueError(f"q: not a unit quaternion at sample {k} (norm {norm[k]:.9g})")
    if q_ref is None:
        qe = q
    else:
        r = np.asarray(q_ref, dtype=float)
        r = _as_2d("q_ref", r[None, :] if r.ndim == 1 else r, 4)
        if r.shape[0] not in (1, q.shape[0]):
            raise ValueError(f"q_ref: needs 1 or {q.shape[0]} rows, got {r.shape[0]}")
        rn = np.linalg.norm(r, axis=1)
        if np.any(np.abs(rn - 1.0) > 1e-6):
            raise ValueError("q_ref: not a unit quaternion")
        qe = quat_multiply(quat_conjugate(r), q)
    sign = np.where(qe[:, 0] < 0.0, -1.0, 1.0)  # sign(0) taken as +1
    return np.degrees(2.0 * sign[:, None] * qe[:, 1:])


def position_error(r: np.ndarray, r_ref: np.ndarray | None = None) -> np.ndarray:
    """Position error per inertial axis, m: e = r - r_ref (r_ref = 0 if None)."""
    r = _as_2d("r", r)
    if r_ref is None:
        return r.copy()
    ref = np.asarray(r_ref, dtype=float)
    ref = _as_2d("r_ref", ref[None, :] if ref.ndim == 1 else ref, r.shape[1])
    if ref.shape[0] not in (1, r.shape[0]):
        raise ValueError(f"r_ref: needs 1 or {r.shape[0]} rows, got {ref.shape[0]}")
    return r - ref


def sustained_tow_profile(t: np.ndarray, t_start: float, duration: float, distance: float, ramp: float) -> np.ndarray:
    """The sustained tow reference (the controller's guidance), m: from t_start the
    acceleration rises from 0 to a0 over ``ramp`` s along the smoothstep 3 x^2 - 2 x^3, then
    holds a0, with a0 chosen so the reference has moved ``distance`` at t_start + duration.
    Displacement a0 ramp^2 (x^4/4 - x^5/10) for x = tau / ramp < 1, else
    a0 (0.15 ramp^2 + ramp d / 2 + d^2 / 2) with d = tau - ramp; tau = t - t_start >= 0."""
    if not (duration > 0 and math.isfinite(duration)):
        raise ValueError(f"duration: must be a positive number of s, got {duration}")
    if not (ramp > 0 and math.isfinite(ramp)):
        raise ValueError(f"ramp: must be a positive number of s, got {ramp}")

    def unit(tau: np.ndarray) -> np.ndarray:
        tau = np.maximum(tau, 0.0)
        x = np.minimum(tau / ramp, 1.0)
        d = np.maximum(tau - ramp, 0.0)
        rising = ramp**2 * (x**4 / 4.0 - x**5 / 10.0)
        held = 0.15 * ramp**2 + ramp * d / 2.0 + d**2 / 2.0
        return np.where(tau < ramp, rising, held)

    a0 = distance / float(unit(np.array(duration)))
    return a0 * unit(np.asarray(t, dtype=float) - t_start)


# -- metrics on an error signal ------------------------------------------------------------


def first_contact_time(t: np.ndarray, contact: np.ndarray, threshold: float = 0.0) -> float | None:
    """First time at which ``contact`` (contact.points, or contact.force_norm in N) exceeds
    ``threshold``; None if it never does."""
    c = _as_2d("contact", contact, 1)[:, 0]
    t = _time(t, c.shape[0])
    hit = np.flatnonzero(c > threshold)
    return None if hit.size == 0 else float(t[hit[0]])


def impact_excursion(t: np.ndarray, e: np.ndarray, t_contact: float, window: float) -> np.ndarray:
    """max over t in [t_c, t_c + window] of |e_i(t) - e_i(t_c)| per axis (units of e).

    e_i(t_c) is the first sample at or after t_contact.
    """
    e = _as_2d("e", e)
    t = _time(t, e.shape[0])
    if not (window > 0 and math.isfinite(window)):
        raise ValueError(f"window: must be a positive number of s, got {window}")
    m = _window(t, t_contact, t_contact + window)
    seg = e[m]
    return np.max(np.abs(seg - seg[0]), axis=0)


def jitter_amplitude(
    t: np.ndarray, e: np.ndarray, t0: float | None = None, t1: float | None = None
) -> np.ndarray:
    """Half of (max - min) of e_i over [t0, t1] per axis (units of e); whole run by default."""
    e = _as_2d("e", e)
    t = _time(t, e.shape[0])
    seg = e[_window(t, t0, t1)]
    return 0.5 * (seg.max(axis=0) - seg.min(axis=0))


def moving_mean(e: np.ndarray, n: int) -> np.ndarray:
    """Centred moving mean over n samples (n odd), "valid" part only: row j is the mean of
    e[j : j + n], i.e. centred on sample j + (n - 1) / 2. Shape (N - n + 1, axes)."""
    e = _as_2d("e", e)
    if n < 1 or n > e.shape[0]:
        raise ValueError(f"window: {n} samples; needs 1..{e.shape[0]}")
    c = np.cumsum(np.vstack([np.zeros((1, e.shape[1])), e]), axis=0)
    return (c[n:] - c[:-n]) / n


def windowed_rms(
    t: np.ndarray,
    e: np.ndarray,
    window: float,
    t0: float | None = None,
    t1: float | None = None,
) -> np.ndarray:
    """RMS of e_i minus its centred moving mean over ``window`` s, per axis (units of e).

    The moving mean spans n = round(window / dt) samples, made odd (dt the uniform sample
    spacing); only samples whose whole window lies inside [t0, t1] count (no edge padding).
    A sine of amplitude A sampled uniformly, with the window an odd number of samples
    spanning whole periods, gives A / sqrt(2); any straight line gives 0.

    Raises:
        ValueError: non-uniform sampling, or a window longer than [t0, t1].
    """
    e = _as_2d("e", e)
    t = _time(t, e.shape[0])
    if not (window > 0 and math.isfinite(window)):
        raise ValueError(f"window: must be a positive number of s, got {window}")
    m = _window(t, t0, t1)
    ts, seg = t[m], e[m]
    if ts.size < 3:
        raise ValueError("window: fewer than 3 samples in [t0, t1]")
    dt = np.diff(ts)
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean() + 1e-12:
        raise ValueError("t: windowed RMS needs uniform sampling")
    n = int(round(window / dt.mean()))
    if n % 2 == 0:
        n += 1
    if n > seg.shape[0]:
        raise ValueError(
            f"window: {window} s ({n} samples) is longer than the {ts[-1] - ts[0]:.6g} s of data"
        )
    mean = moving_mean(seg, n)
    h = (n - 1) // 2
    centred = seg[h : h + mean.shape[0]] - mean
    return np.sqrt(np.mean(centred**2, axis=0))


def peak(e: np.ndarray) -> np.ndarray:
    """max |e_i| over the whole signal, per axis (units of e)."""
    e = _as_2d("e", e)
    return np.max(np.abs(e), axis=0)


@dataclass(frozen=True)
class ForceStats:
    """Collision force statistics over a window, N."""

    max: float
    mean: float
    rms: float
    samples: int


def force_stats(
    t: np.ndarray, force: np.ndarray, t0: float | None = None, t1: float | None = None
) -> ForceStats:
    """Max, mean and RMS of the force magnitude over [t0, t1].

    Args:
        force: (N,) magnitudes (contact.force_norm) or (N, 3) vectors (contact.force), N.
    """
    f = _as_2d("force", force)
    mag = f[:, 0] if f.shape[1] == 1 else np.linalg.norm(f, axis=1)
    if np.any(mag < 0):
        raise ValueError("force: negative magnitude")
    t = _time(t, f.shape[0])
    seg = mag[_window(t, t0, t1)]
    return ForceStats(
        max=float(seg.max()),
        mean=float(seg.mean()),
        rms=float(np.sqrt(np.mean(seg**2))),
        samples=int(seg.size),
    )

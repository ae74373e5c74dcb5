"""A simulated mouse teacher drawing the letters (§5.1.2), seeded.

The paper's demonstrator drew each letter four times with each input type on
a Java applet with a USB optical mouse: a drag gives a trajectory segment, a
click a keyframe. This module stands in for that person. It knows the
letter's centre line (:mod:`klfd.letters.geometry`) and draws it the way
people move a mouse; every parameter is in :class:`MouseTeacherModel` and
was fixed from the motor-control literature before any experiment result
was looked at.

The model
---------
Plan. Drawing starts at the paper's start pixel (the first pixel of the
ground-truth traversal); when that lies off the centre line's first stroke
(B and D: thinning rounds the bottom-left corner, so the start pixel is on
the bottom bar 19 px right of the corner) the teacher first goes from it to
the nearest point of the first stroke. Then it follows the strokes in order.

Drags (TD: the whole letter in one drag; HD: the curved strokes). A drag is
cut into *movements* at corners (a turn sharper than ``corner_angle_deg``);
tangent joins, such as a bar flowing into a bowl, stay in one movement.
Each movement

- follows a minimum-jerk time course along its arc length (Flash & Hogan
  1985: bell-shaped speed, zero speed at both ends), lasting
  ``movement_base_s + length / drag_speed_px_s`` seconds, times a
  per-demonstration speed factor (log-normal, ``speed_jitter``);
- ends at the corner plus an aiming error (isotropic Gaussian, ``aim_px``);
  it starts wherever the previous movement ended, and the start and end
  offsets are blended linearly along the movement;
- drifts sideways: a smooth random offset along the path normal, a Gaussian
  process over arc length (squared-exponential, RMS ``drift_px``, length
  scale ``drift_length_px``) pinned to zero at the movement's start - a
  slow wander off the intended line, the reason straight lines are hard to
  drag (§6.3);
- is followed by a rest of ``corner_pause_s`` at the corner.

On top of the whole drag: physiological tremor, band-limited Gaussian noise
in ``tremor_band_hz`` with RMS ``tremor_px`` per axis, and the pointer's
integer pixel positions, sampled at ``sample_rate_hz``.

Clicks (KD: every stroke end and points along curves at most 45 degrees
apart, :data:`klfd.letters.geometry.ARC_CLICK_STEP_DEG`; HD: the ends of
straight strokes). Each click lands at its target plus an aiming error
(Gaussian, ``aim_px``), rounded to a pixel. The time from one click (or
release) to the next is a dwell plus Fitts' law,
``click_dwell_s + fitts_a_s + fitts_b_s_per_bit * log2(1 + D / fitts_width_px)``.
In HD the click that would end a straight stroke is left out when a drag
starts at the same place: the press of the drag marks it.

Not modelled: the 2/3 power law slowing on curves, overshoot with
corrective sub-movements, fatigue or learning across repetitions.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from klfd.letters import INPUT_TYPES, LETTERS
from klfd.letters.geometry import Arc, Line, design
from klfd.letters.skeleton import ground_truth


@dataclass(frozen=True)
class MouseTeacherModel:
    """Parameters of the simulated mouse teacher (see the module docstring).

    Units: pixels, seconds, hertz. Values are typical for a person drawing
    carefully with an optical mouse at default pointer gain.
    """

    sample_rate_hz: float = 60.0
    """Pointer samples per second during a drag (a polling recorder)."""
    drag_speed_px_s: float = 250.0
    """Mean speed of a drag movement, arc length over its duration."""
    movement_base_s: float = 0.25
    """Fixed part of a movement's duration."""
    speed_jitter: float = 0.15
    """Log-normal sigma of the per-demonstration speed factor."""
    corner_pause_s: float = 0.10
    """Rest at a corner inside a drag."""
    corner_angle_deg: float = 30.0
    """A turn sharper than this ends a movement (a corner)."""
    drift_px: float = 4.0
    """RMS sideways drift off the intended line."""
    drift_length_px: float = 50.0
    """Arc-length correlation scale of the drift."""
    tremor_px: float = 0.5
    """RMS per axis of the physiological tremor."""
    tremor_band_hz: tuple[float, float] = (8.0, 12.0)
    """Frequency band of the tremor."""
    aim_px: float = 3.0
    """Standard deviation per axis of a click or a movement's end point."""
    click_dwell_s: float = 0.15
    """Time from arriving at a target to pressing the button."""
    fitts_a_s: float = 0.20
    fitts_b_s_per_bit: float = 0.15
    fitts_width_px: float = 12.0
    """Fitts' law intercept, slope and effective target width for clicks."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if any(not np.isfinite(v) or v < 0 for v in values):
                raise ValueError(f"MouseTeacherModel.{f.name}: expected finite values >= 0, got {value!r}")
        if self.sample_rate_hz <= 0 or self.drag_speed_px_s <= 0 or self.drift_length_px <= 0:
            raise ValueError("MouseTeacherModel: sample_rate_hz, drag_speed_px_s and drift_length_px must be > 0")
        low, high = self.tremor_band_hz
        if not 0 < low < high:
            raise ValueError(f"MouseTeacherModel.tremor_band_hz: expected 0 < low < high, got {self.tremor_band_hz}")


def drawing_plan(letter: str) -> list[tuple[Line | Arc, bool]]:
    """The strokes the teacher follows, each with its HD mode (True = drag),
    starting at the ground-truth start pixel (see the module docstring)."""
    spec = design(letter)
    start = ground_truth(spec.name).start
    strokes = list(zip(spec.strokes, spec.hybrid_drag))
    first, first_drag = strokes[0]
    dense = first.polyline()
    nearest = int(np.argmin(np.linalg.norm(dense - start, axis=1)))
    if isinstance(first, Arc):
        angle = first.start_deg + (first.end_deg - first.start_deg) * nearest / (len(dense) - 1)
        trimmed: Arc | Line = Arc(first.center, first.radii, angle, first.end_deg)
    else:
        trimmed = Line(tuple(dense[nearest]), first.end)
    plan = [(trimmed, first_drag)] + strokes[1:]
    if np.linalg.norm(dense[nearest] - start) > 1.0:
        plan.insert(0, (Line(tuple(start), tuple(dense[nearest])), False))
    return plan


def _movements(strokes: list, corner_angle_deg: float) -> list[np.ndarray]:
    """Dense polylines of the movements of one drag: strokes joined where the
    path turns by less than ``corner_angle_deg``."""
    movements: list[list[np.ndarray]] = []
    for stroke in strokes:
        line = stroke.polyline()
        if movements:
            previous = movements[-1][-1]
            a, b = previous[-1] - previous[-2], line[1] - line[0]
            turn = np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1)))
            if turn < corner_angle_deg:
                movements[-1].append(line[1:])
                continue
        movements.append([line])
    return [np.concatenate(parts) for parts in movements]


def _drift(length: float, model: MouseTeacherModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Sideways drift at 1-px arc-length steps: (s (m,), d (m,)) with d(0) = 0."""
    from scipy.ndimage import gaussian_filter1d

    ell = model.drift_length_px
    kernel_sigma = ell / np.sqrt(2.0)  # smoothing white noise by this gives an SE kernel of scale ell
    pad = int(np.ceil(4 * kernel_sigma))
    s = np.arange(int(np.ceil(length)) + 1, dtype=float)
    noise = rng.standard_normal(s.size + 2 * pad)
    smooth = gaussian_filter1d(noise, kernel_sigma, mode="constant")[pad:-pad]
    smooth *= model.drift_px * np.sqrt(2.0 * np.sqrt(np.pi) * kernel_sigma)
    return s, smooth - smooth[0] * np.exp(-0.5 * (s / ell) ** 2)


def _along(polyline: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points and unit normals of a polyline at arc lengths ``s``."""
    steps = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    cumulative = np.concatenate(([0.0], np.cumsum(steps)))
    points = np.stack([np.interp(s, cumulative, polyline[:, i]) for i in range(2)], axis=1)
    tangent = np.gradient(polyline, cumulative, axis=0)
    tangent = np.stack([np.interp(s, cumulative, tangent[:, i]) for i in range(2)], axis=1)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    return points, np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)


def _tremor(n: int, model: MouseTeacherModel, rng: np.random.Generator) -> np.ndarray:
    """Band-limited tremor, shape (n, 2), RMS ``tremor_px`` per axis."""
    if n < 4 or model.tremor_px == 0:
        return np.zeros((n, 2))
    spectrum = np.fft.rfft(rng.standard_normal((n, 2)), axis=0)
    frequency = np.fft.rfftfreq(n, 1.0 / model.sample_rate_hz)
    low, high = model.tremor_band_hz
    spectrum[(frequency < low) | (frequency > high)] = 0
    signal = np.fft.irfft(spectrum, n, axis=0)
    rms = np.sqrt(np.mean(signal**2, axis=0))
    return signal * np.where(rms > 0, model.tremor_px / np.maximum(rms, 1e-12), 0.0)


def _drag(strokes: list, t0: float, speed: float, model: MouseTeacherModel, rng) -> tuple[np.ndarray, np.ndarray]:
    """One drag along ``strokes``: times (n,) from ``t0`` and positions (n, 2)
    in whole pixels. The first sample is the press."""
    dt = 1.0 / model.sample_rate_hz
    position = strokes[0].polyline()[0] + rng.normal(0.0, model.aim_px, 2)
    samples = [position[None, :]]
    for polyline in _movements(strokes, model.corner_angle_deg):
        start_offset = position - polyline[0]
        end_offset = rng.normal(0.0, model.aim_px, 2)
        length = float(np.sum(np.linalg.norm(np.diff(polyline, axis=0), axis=1)))
        s_grid, drift = _drift(length, model, rng)
        duration = (model.movement_base_s + length / model.drag_speed_px_s) / speed
        tau = np.minimum(np.arange(1, int(np.ceil(duration / dt)) + 1) * dt / duration, 1.0)
        s = length * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
        points, normals = _along(polyline, s)
        w = (s / max(length, 1e-12))[:, None]
        moved = points + (1 - w) * start_offset + w * end_offset + np.interp(s, s_grid, drift)[:, None] * normals
        rest = np.repeat(moved[-1:], int(round(model.corner_pause_s / dt)), axis=0)
        samples += [moved, rest]
        position = moved[-1]
    path = np.concatenate(samples)
    path = path + _tremor(len(path), model, rng)
    return t0 + dt * np.arange(len(path)), np.rint(path)


def _click_interval(a: np.ndarray, b: np.ndarray, model: MouseTeacherModel) -> float:
    """Seconds from a click (or release) at ``a`` to the next click at ``b``."""
    distance = float(np.linalg.norm(np.subtract(b, a)))
    return (model.click_dwell_s + model.fitts_a_s
            + model.fitts_b_s_per_bit * np.log2(1.0 + distance / model.fitts_width_px))


def demonstrate(letter: str, kind: str, seed, model: MouseTeacherModel | None = None):
    """One simulated demonstration of ``letter`` as ``kind`` (TD, KD or HD).

    Parameters
    ----------
    seed : int or sequence of int
        Seeds ``numpy.random.default_rng``; the same seed gives the same
        demonstration.

    Returns
    -------
    klfd.Demonstration
        State ``[x, y]`` in pixels, time in seconds from 0; clicks are
        keyframes.
    """
    from klfd.demonstration import Demonstration

    if kind not in INPUT_TYPES:
        raise ValueError(f"unknown demonstration type {kind!r}; expected one of {', '.join(INPUT_TYPES)}")
    model = model or MouseTeacherModel()
    rng = np.random.default_rng(seed)
    speed = float(np.exp(rng.normal(0.0, model.speed_jitter)))
    plan = drawing_plan(letter)
    if kind == "TD":
        t, x = _drag([stroke for stroke, _ in plan], 0.0, speed, model, rng)
        return Demonstration(t, x)
    drag_flags = [kind == "HD" and drag for _, drag in plan]
    times: list[np.ndarray] = []
    points: list[np.ndarray] = []
    marks: list[np.ndarray] = []
    aimed = np.asarray(plan[0][0].start, float)  # where the hand is heading for, or was last aimed

    def click(target: np.ndarray) -> None:
        nonlocal aimed
        t = 0.0 if not times else times[-1][-1] + _click_interval(aimed, target, model)
        times.append(np.array([t]))
        points.append(np.rint(target + rng.normal(0.0, model.aim_px, 2))[None, :])
        marks.append(np.array([True]))
        aimed = target

    if not drag_flags[0]:
        click(aimed)
    i = 0
    while i < len(plan):
        if drag_flags[i]:
            j = i
            while j < len(plan) and drag_flags[j]:
                j += 1
            strokes = [stroke for stroke, _ in plan[i:j]]
            t0 = 0.0 if not times else times[-1][-1] + _click_interval(aimed, np.asarray(strokes[0].start), model)
            t, x = _drag(strokes, t0, speed, model, rng)
            times.append(t)
            points.append(x)
            marks.append(np.zeros(len(t), dtype=bool))
            aimed = np.asarray(strokes[-1].end, float)
            i = j
            continue
        targets = plan[i][0].click_points()
        if i + 1 < len(plan) and drag_flags[i + 1]:
            targets = targets[:-1]  # the drag's press marks this stroke's end
        for target in targets:
            click(np.asarray(target, float))
        i += 1
    return Demonstration(np.concatenate(times), np.concatenate(points), np.concatenate(marks))


def demonstration_seed(seed: int, letter: str, kind: str, index: int) -> list[int]:
    """The seed of one demonstration: independent streams per letter, type
    and repetition, all derived from the experiment's ``seed``."""
    return [int(seed), LETTERS.index(design(letter).name), INPUT_TYPES.index(kind), int(index)]


def demonstrations(letter: str, kind: str, n: int = 4, seed: int = 0, model: MouseTeacherModel | None = None) -> list:
    """``n`` demonstrations of one letter and type (the paper collected four)."""
    return [demonstrate(letter, kind, demonstration_seed(seed, letter, kind, i), model) for i in range(n)]

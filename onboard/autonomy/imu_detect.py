"""Gravity estimation and tip-over / strike / landing detection from IMU samples.

Gravity (a unit "down" vector in the body frame) is propagated with the gyro and corrected toward
the accelerometer only when quasi-static (| |a| − g | < `static_accel` and |ω| < `static_gyro`),
with gain `gain` s⁻¹ — a complementary filter. From it and the current shape's face normals:

* tilt: angle between gravity and the current base polygon's outward normal — the nearest of the
  model shape's, the shape's resting on that face under its weight (`set_rest`, from
  `rest_normals`: after a break the sag tilts the body by 8–14°) and, during a step, the policy
  shape's — and of every face that is one rest with the base (`RestModel.same_rest`: a sagging
  robot on the support polygon of two or more faces; the IMU cannot tell them apart) once the
  robot is seen to sag (`sags`: lying still on its base, gravity nearer the resting shape's normal
  than the gravity-free one's; a world without weight, as the quasi-static one, rests on its faces
  alone and steps over the edges the faces of a rest share);
* tipping: |ω| above `tip_gyro` or tilt above `tip_tilt`, held for `tip_debounce`; it holds until
  a landing, or until the robot is at rest again (`landed_rest`) on its base without its tilt
  having reached `tip_tilt` (a tip that did not happen: no tipping flag left over at rest);
* strike: |a| above `strike_accel` (rising edge), then a `strike_refractory` dead time;
* landed: at rest for `landed_rest` — or, sooner, with gravity steady within `settle_angle` of a
  face's normal and the low-passed |ω| below `settle_rate` for `settle_hold` (a landed robot rocks
  and rings on its base for up to 0.8 s after its base nodes stop, measured in the dynamic world:
  |a| 1–4 m/s² off g, |ω| 0.2–0.5 rad/s, gravity within 4° of the face's normal; full stillness
  was recognised 0.65–0.79 s late; a landed twelve-rod sways on its still base, its body frame
  swinging 4–8° off the face's normal in every shape the detector knows, at 0.3–0.7 rad/s for
  seconds: within 5° it was recognised up to 0.55 s late) — with gravity within `landed_angle`
  of some face's normal,
  which is then the new base polygon (the old base only if the tilt reached `tip_tilt`
  meanwhile) — the normals of the shape the robot has now (gravity-free or resting), or during a
  step of the policy's shape too (`set_step_shape`: it lands deformed); a face that is one rest
  with the base is the base. A slow roll that never reached the tip thresholds (a damaged robot on
  a flat support polygon: 14° and 0.5 rad/s measured) is a landing too, once the robot lies still
  with gravity within `landed_angle` of another face's normal and `slow_roll` nearer to it than to
  the base's;
* at rest: | |a| − g | < `rest_accel` and |ω| < `rest_gyro` for `rest_time`, both low-passed
  with time constant `rest_filter` so that sensor noise does not restart the timer;
* rolled: the faces gravity came nearest to, in turn, since the base was set (a face passed a
  second time cuts the list back to it: the robot rolled back) — the odometry's way over a roll
  that goes on past the landing face (the twelve-rod's DP steps rolled over four faces).

Thresholds live in `DetectorConfig` (defaults from hal-notes, for both robots; a robot file or
run config may override them). Times in s, angles in rad, accelerations in m/s².
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from tensegrity_roll.hal.interfaces import ImuSample
from tensegrity_roll.onboard.autonomy.rest_normals import RestModel, face_normals
from tensegrity_roll.onboard.model.structure import Structure

GRAVITY = 9.80665


@dataclass(frozen=True)
class DetectorConfig:
    gain: float = 1.5
    static_accel: float = 0.1 * GRAVITY
    static_gyro: float = 0.5
    rest_accel: float = 0.5
    rest_gyro: float = 0.3
    rest_time: float = 0.5
    tip_gyro: float = 0.7
    tip_tilt: float = math.radians(15)
    tip_debounce: float = 0.06
    strike_accel: float = 2.5 * GRAVITY
    strike_refractory: float = 0.25
    landed_angle: float = math.radians(12)
    landed_rest: float = 0.08  # s: with the 0.05 s rest filter, a landing is recognised ~0.25 s after the impact
    slow_roll: float = math.radians(3)  # rad: at rest this much nearer another face than the base: it rolled there
    settle_angle: float = math.radians(8)  # rad: gravity this near a face's normal (a twelve-rod's sway: 7.7°) ...
    settle_rate: float = 0.6  # rad/s: ... the low-passed |ω| below this ...
    settle_hold: float = 0.1  # s: ... for this long: landed there, rocking or not
    rest_filter: float = 0.05  # s
    stale_after: float = 0.05  # s without a sample: the IMU is stale

    @classmethod
    def from_dict(cls, data: dict) -> DetectorConfig:
        """Config from a mapping; unknown keys are an error naming them (angles in degrees when
        the key ends in `_deg`)."""
        from tensegrity_roll.onboard.core.errors import TensegrityError

        known = {f.name for f in fields(cls)}
        values = {}
        for key, value in (data or {}).items():
            name = key[:-4] if key.endswith("_deg") else key
            if name not in known:
                raise TensegrityError(f"detector config: unknown key {key!r}")
            values[name] = math.radians(float(value)) if key.endswith("_deg") else float(value)
        return cls(**values)


@dataclass
class DetectorOutput:
    tilt: float  # rad from the current base's normal
    rate: float  # rad/s, |ω|
    tipping: bool
    strike: bool  # a strike happened in this update
    at_rest: bool
    landed_face: int | None  # set once when the robot has settled on a new face
    stale: bool  # no IMU sample recently


@dataclass
class TipStrikeDetector:
    structure: Structure
    base: int
    config: DetectorConfig = field(default_factory=DetectorConfig)

    def __post_init__(self) -> None:
        self.down: np.ndarray | None = None  # from the first sample's accelerometer unless aligned
        self.normals = np.zeros((len(self.structure.faces), 3))
        self.rest: RestModel | None = None  # the shape resting on each face (normals, support polygons)
        self._rests: dict[int, list[int]] = {}  # face → the faces that are one rest with it
        self.sags = False  # the robot lying still was seen nearer its resting normals (`_judge_sag`)
        self.step_normals: np.ndarray | None = None  # (F, 3) of the policy's shape during a step
        self.peak_tilt = 0.0  # rad, the largest tilt from the base since a landing was armed
        self.last_time: float | None = None
        self.tip_since: float | None = None
        self.rest_since: float | None = None
        self.last_strike = -math.inf
        self.was_tipping = False
        self.armed_landing = False
        self.tipping = False
        self.rolled: list[int] = []  # faces passed since the base was set (module docstring)
        self.steady_face: int | None = None  # the face gravity has stayed steady on (`settle_*`) ...
        self.steady_since = 0.0  # ... since, s
        self.accel_error = 0.0  # low-passed | |a| - g |, m/s²
        self.rate_filtered = 0.0  # low-passed |ω|, rad/s

    def set_shape(self, shape: np.ndarray) -> None:
        """Face normals (body frame) of the shape the robot has now (N, 3); the resting normals of
        an older shape are forgotten."""
        self.normals = face_normals(self.structure, shape)
        self.rest, self._rests = None, {}
        self.sags = False

    def set_rest(self, rest: RestModel) -> None:
        """The shape resting on each face under its weight: its normals (body frame) and which faces
        are one rest (`rest_normals`)."""
        self.rest, self._rests = rest, {}
        self.sags = False

    def same_rest(self, f: int, g: int) -> bool:
        """Faces f and g are one rest (the same face without a rest model, or while not seen to sag)."""
        return g in self._rest_of(f)

    def rest_faces(self, face: int) -> list[int]:
        """The faces that are one rest with `face` (`face` alone without a rest model, or while not
        seen to sag)."""
        return list(self._rest_of(face))

    def _rest_of(self, face: int) -> list[int]:
        if not self.sags or self.rest is None:
            return [face]
        if face not in self._rests:
            self._rests[face] = self.rest.rest_of(self.structure, face)
        return self._rests[face]

    def _judge_sag(self) -> None:
        """Lying still on its base: does gravity match the resting shape's normal better than the
        gravity-free one's (`sags`)?"""
        assert self.down is not None
        if self.rest is not None:
            free, resting = self.normals[self.base] @ self.down, self.rest.normals[self.base] @ self.down
            if max(free, resting) > math.cos(self.config.landed_angle):
                self.sags = bool(resting > free)

    def set_step_shape(self, shape: np.ndarray | None) -> None:
        """The policy's shape (N, 3) for the step in progress, body frame; None after it."""
        self.step_normals = None if shape is None else face_normals(self.structure, shape)

    def _cosines(self) -> np.ndarray:
        """(F,) per face the largest cosine between gravity and its normals (every shape's)."""
        assert self.down is not None
        cosine = self.normals @ self.down
        for normals in (None if self.rest is None else self.rest.normals, self.step_normals):
            if normals is not None:
                cosine = np.maximum(cosine, normals @ self.down)
        return cosine

    def _nearest_face(self) -> tuple[int, float]:
        """(face, cosine) of the face whose normal (any shape's) is closest to gravity; the base for
        a face that is one rest with it."""
        cosine = self._cosines()
        face = int(np.argmax(cosine))
        return (self.base if self.same_rest(self.base, face) else face), float(cosine[face])

    def reset_base(self, base: int) -> None:
        self.base = base
        self.rolled = []
        self.peak_tilt = 0.0
        self.armed_landing = False
        self.tipping = False
        self.tip_since = None

    def align_to_base(self) -> None:
        """Start the gravity estimate on the current base instead of the first accelerometer
        sample (for a robot known to rest on it)."""
        self.down = (self.normals if self.rest is None else self.rest.normals)[self.base].copy()

    def update(self, samples: list[ImuSample], now: float) -> DetectorOutput:
        c = self.config
        strike = False
        rate = 0.0
        landed = None
        for sample in samples:
            dt = 0.0 if self.last_time is None else max(0.0, sample.time - self.last_time)
            self.last_time = sample.time
            omega = np.asarray(sample.gyro, float)
            accel = np.asarray(sample.accel, float)
            rate = float(np.linalg.norm(omega))
            if self.down is None:
                self.down = -accel / max(float(np.linalg.norm(accel)), 1e-9)
            self.down = self.down - dt * np.cross(omega, self.down)
            magnitude = float(np.linalg.norm(accel))
            if abs(magnitude - GRAVITY) < c.static_accel and rate < c.static_gyro and magnitude > 0:
                self.down = self.down + min(1.0, c.gain * dt) * (-accel / magnitude - self.down)
            self.down /= np.linalg.norm(self.down)
            tilt = self._tilt()
            face, cosine = self._nearest_face()
            angle = math.acos(min(1.0, cosine))
            self._passing(face)
            self.peak_tilt = max(self.peak_tilt, tilt) if self.armed_landing else 0.0
            moving = rate > c.tip_gyro or tilt > c.tip_tilt
            if moving:
                self.tip_since = sample.time if self.tip_since is None else self.tip_since
                if sample.time - self.tip_since >= c.tip_debounce:
                    self.tipping = True
                    self.armed_landing = True
            else:
                self.tip_since = None
            if magnitude > c.strike_accel and sample.time - self.last_strike > c.strike_refractory:
                self.last_strike = sample.time
                strike = True
                self.armed_landing = True
            blend = dt / (c.rest_filter + dt) if dt > 0 else 1.0
            self.accel_error += blend * (abs(magnitude - GRAVITY) - self.accel_error)
            self.rate_filtered += blend * (rate - self.rate_filtered)
            resting = self.accel_error < c.rest_accel and self.rate_filtered < c.rest_gyro
            self.rest_since = (self.rest_since if self.rest_since is not None else sample.time) if resting else None
            still = self.rest_since is not None and sample.time - self.rest_since >= c.landed_rest
            if still and not self.armed_landing:
                self._judge_sag()
            if still or self._steady(face, angle, sample.time):
                # back on the base only after it really left it (not the slow start of a tip)
                left = self.armed_landing and (face != self.base or self.peak_tilt >= c.tip_tilt)
                rolled = still and face != self.base and tilt >= angle + c.slow_roll
                if angle < c.landed_angle and (left or rolled):
                    landed = face
                    self.armed_landing = False
                    self.tipping = False
                    self.peak_tilt = 0.0
            if self.rest_since is not None and sample.time - self.rest_since >= c.landed_rest and landed is None \
                    and max(tilt, self.peak_tilt) < c.tip_tilt:  # at rest on its base, never left it: no tip now
                self.tipping = self.armed_landing = False
        at_rest = self.rest_since is not None and self.last_time is not None and (
            self.last_time - self.rest_since >= c.rest_time
        )
        stale = self.last_time is None or now - self.last_time > c.stale_after
        return DetectorOutput(self._tilt(), rate, self.tipping, strike, at_rest, landed, stale)

    def _steady(self, face: int, angle: float, time: float) -> bool:
        """Gravity has stayed within `settle_angle` of `face`'s normal, the robot rocking slower than
        `settle_rate`, for `settle_hold` s (`angle` rad off it now, at `time` s)."""
        c = self.config
        if angle >= c.settle_angle or self.rate_filtered >= c.settle_rate:
            self.steady_face = None
        elif self.steady_face != face:
            self.steady_face, self.steady_since = face, time
        return self.steady_face is not None and time - self.steady_since >= c.settle_hold

    def _passing(self, face: int) -> None:
        """Gravity is nearest to `face` now: extend `rolled` (or cut it back to a face passed before)."""
        passed = [self.base, *self.rolled]
        if face in passed:
            del self.rolled[passed.index(face):]
        else:
            self.rolled.append(face)

    def resting_face(self) -> int | None:
        """The face whose normal the gravity estimate matches within `landed_angle`, if any."""
        if self.down is None:
            return None
        face, cosine = self._nearest_face()
        close = math.acos(min(1.0, cosine)) < self.config.landed_angle
        return face if close else None

    def _tilt(self) -> float:
        """rad from the base's normal: the nearest of the shape's, the resting shape's and, during a
        step, the policy's, of the base and the faces one rest with it (a deformed or sagging robot
        lying still on its base is not tilted)."""
        if self.down is None:
            return 0.0
        return math.acos(max(-1.0, min(1.0, float(self._cosines()[self._rest_of(self.base)].max()))))

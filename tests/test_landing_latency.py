"""A landed twelve-rod swaying on its still base is a landing (issue 13, item 6: landing recognised
within 0.3 s of the robot coming to rest). In the dynamic world the twelve-rod's base nodes stop
while the rest of it sways on them at nearly constant cable lengths: its body frame (the IMU's)
swings 4–8° off the base face's normal in every shape the detector knows (gravity-free, resting,
the policy's), at 0.3–0.7 rad/s filtered, for seconds. Gravity 5–7.7° off the normal held the 5°
steady-gravity rule back: three landings were recognised 0.31–0.55 s after the world's rest."""

from __future__ import annotations

import math

import numpy as np
from tensegrity_roll.hal.interfaces import ImuSample
from tensegrity_roll.onboard.autonomy.imu_detect import GRAVITY, DetectorConfig, TipStrikeDetector
from tensegrity_roll.onboard.physics import pose
from test_rest_support import RATE, _detector  # faces far from gravity but the base and one other, apart about x

AXIS = np.array([1.0, 0, 0])  # the roll and the sway turn about body x (as `_detector` places the other face)


def _tip(detector: TipStrikeDetector, start: np.ndarray, angle: float, rate: float) -> float:
    """Gravity turns `angle` rad about x from body direction `start` at `rate` rad/s (a tip), without
    settling; returns the time s at its end. No landing on the way."""
    t = 0.0
    for k in range(int(angle / rate * RATE) + 1):
        t = min(k / RATE, angle / rate)
        down = pose.rotation(AXIS, rate * t) @ start
        assert detector.update([ImuSample(t, -GRAVITY * down, -rate * AXIS)], t).landed_face is None
    return t


def _sway(detector: TipStrikeDetector, normal: np.ndarray, start: float, offset: float, amplitude: float,
          frequency: float, seconds: float) -> list[int]:
    """The robot on the face of `normal` from `start` s: gravity `offset` ± `amplitude` rad off it
    at `frequency` Hz for `seconds` (the IMU's frame swaying over a still base). The faces reported
    landed on (the base then reset to it, as the controller does)."""
    landed = []
    for k in range(1, int(seconds * RATE)):
        t = start + k / RATE
        phase = 2 * math.pi * frequency * (t - start)
        down = pose.rotation(AXIS, offset + amplitude * math.sin(phase)) @ normal
        gyro = -amplitude * 2 * math.pi * frequency * math.cos(phase) * AXIS
        out = detector.update([ImuSample(t, -GRAVITY * down, gyro)], t)
        if out.landed_face is not None:
            landed.append(out.landed_face)
            detector.reset_base(out.landed_face)
    return landed


def test_a_twelve_rod_swaying_on_its_still_base_has_landed(twelve_rod):
    """Measured (twelve-rod default, dynamic world, step 8 onto [0, 6, 4, 2]): at the world's rest
    gravity was 7.4–7.7° off the face's normal, the filtered |ω| 0.35–0.47 rad/s. Synthetic: a tip
    at 1.5 rad/s onto a face 35° away, 6.5° past its normal, then 1.5 s of sway 6.5° ± 1° off its normal at 5 Hz
    (|ω| up to 0.55 rad/s, filtered above the 0.3 rad/s of rest): never within 5° of the normal,
    never still; within 8° and slower than `settle_rate` throughout — landed there, once."""
    base, other, apart = 0, 1, math.radians(35)
    detector, normals = _detector(twelve_rod, base, other, apart)
    offset = math.radians(6.5)
    end = _tip(detector, normals[base], apart + offset, 1.5)  # onto the face, 6.5° past its normal
    assert _sway(detector, normals[other], end, offset, math.radians(1.0), 5.0, 1.5) == [other]


def test_a_sway_beyond_the_settle_angle_is_no_steady_landing(twelve_rod):
    """The same sway 10° ± 1° off the face's normal (past `settle_angle`, inside `landed_angle`) is
    no landing while it goes on: the rule is an angle, not a wait."""
    assert DetectorConfig().settle_angle < math.radians(9) < math.radians(11) < DetectorConfig().landed_angle
    base, other, apart = 0, 1, math.radians(35)
    detector, normals = _detector(twelve_rod, base, other, apart)
    offset = math.radians(10.0)
    end = _tip(detector, normals[base], apart + offset, 1.5)
    assert _sway(detector, normals[other], end, offset, math.radians(1.0), 5.0, 1.5) == []

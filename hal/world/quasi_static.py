"""The simulated robot behind the simulated HAL and the device emulators.

`SimulatedRobot` is a quasi-static model, advanced by `advance(dt)` on a simulated clock:

* actuators move toward their targets at a finite speed (a jammed one does not move);
* the shape is relaxed (warm-started) whenever the actual lengths have changed, without the
  broken cables;
* the robot rests on its base polygon — a non-planar quadrilateral on the facet that holds its
  centre-of-mass projection (`stability.resting`); the pose keeps the base on the ground (no sliding);
* when the GCoM (projected along gravity) leaves the base polygon over an edge, the robot tips
  about that edge as a rigid pendulum (θ̈ = g·r·sin(α)/(r² + k²), r the CoM distance from the edge,
  k the radius of gyration) until the next node lands (`onboard.stability.landing`);
* IMU samples at `imu_rate`: specific force (gravity in the body frame), angular rate during the
  tip, an impact spike on the strike, Gaussian noise and bias;
* tension estimates from the relaxed tensions plus noise (zero for a broken cable).

Faults are injected with `break_cable`, `jam`, `imu_dropout` and `imu_noise_burst`. Ground: flat,
or an incline (`incline` rad about the horizontal axis at `incline_direction` rad) only when asked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.hal.world.plant import ImuReading, ground_normal, project_to_ground
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose, stability
from tensegrity_roll.onboard.physics.relax import RelaxSettings, relax

GRAVITY = 9.80665


@dataclass(frozen=True)
class SimConfig:
    """Physical and sensor parameters of the simulation (SI)."""

    actuator_speed: float = 0.05  # m/s
    relax_threshold: float = 2e-3  # m of actuator motion before the shape is relaxed again
    imu_rate: float = 200.0  # Hz
    accel_noise: float = 0.05  # m/s² (1 σ)
    gyro_noise: float = 0.005  # rad/s (1 σ)
    accel_bias: tuple[float, float, float] = (0.02, -0.01, 0.015)  # m/s²
    gyro_bias: tuple[float, float, float] = (0.002, -0.001, 0.001)  # rad/s
    impact_accel: float = 4.0 * GRAVITY  # m/s², peak specific force added on the strike
    impact_duration: float = 0.03  # s
    settle_time: float = 0.3  # s of residual motion after the strike
    tension_noise: float = 0.2  # N (1 σ)
    incline: float = 0.0  # rad
    incline_direction: float = 0.0  # rad, direction of steepest ascent in the ground plane
    seed: int = 0


@dataclass
class Tip:
    """A tip in progress about an edge of the base."""

    row: int
    landing_face: int
    landing_angle: float  # rad
    axis_world: np.ndarray  # unit vector, rotation axis (right-handed, positive angle tips)
    pivot_world: np.ndarray
    lever: float  # m, CoM distance from the edge
    gyration_sq: float  # m²
    alpha0: float  # rad, initial CoM angle beyond the vertical over the edge
    angle: float = 0.0
    rate: float = 0.0
    start_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    start_translation: np.ndarray = field(default_factory=lambda: np.zeros(3))


def rotation_vector(turn: np.ndarray) -> np.ndarray:
    """Axis × angle (rad) of a rotation matrix."""
    angle = math.acos(min(1.0, max(-1.0, (turn[0, 0] + turn[1, 1] + turn[2, 2] - 1) / 2)))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array([turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]])
    return angle * axis / max(math.sqrt(axis @ axis), 1e-300)


class SimulatedRobot:
    """A robot on the ground, advanced on a simulated clock; see the module docstring."""

    def __init__(self, structure: Structure, base_face: int | None = None, config: SimConfig | None = None,
                 position: tuple[float, float] = (0.0, 0.0)) -> None:  # fmt: skip
        self.structure = structure
        self.config = config or SimConfig()
        self.rng = np.random.default_rng(self.config.seed)
        self.time = 0.0
        self.lengths = structure.d_neutral.astype(float).copy()
        self.targets = self.lengths.copy()
        self.broken: set[int] = set()
        self.jammed: set[int] = set()
        self.shape = relax(structure).positions[0]
        self._shape_version = 0  # counts relaxations: the tip check is skipped while shape and base stay
        self._no_tip: tuple[int, int] | None = None  # (shape version, base) found stable
        self._relaxed_lengths = self.lengths.copy()
        self.tensions = np.zeros(structure.n_cables)
        self._relax_shape()
        table = stability.step_table(structure)
        kinds = [s.base for s in structure.step_types] or [structure.faces[0].kind]
        self.base = base_face if base_face is not None else int(next(
            f for f in range(len(structure.faces)) if structure.faces[f].kind == kinds[0]))  # fmt: skip
        self._base_rows = {f: np.nonzero(table.base == f)[0] for f in range(len(structure.faces))}
        self.rotation = np.eye(3)
        self.translation = np.zeros(3)
        self._seat(np.array([*position, 0.0]))
        self.tip: Tip | None = None
        self.landings = 0
        self.last_landing_time = -np.inf
        self.angular_velocity = np.zeros(3)  # world frame, rad/s
        self._settling_rate = np.zeros(3)  # world frame, rad/s: re-seating after a shape change
        self._next_imu = 0.0
        self._imu_buffer: list = []
        self._dropout_until = -1.0
        self._burst_until = -1.0
        self.history: list[dict] = []

    # ground ----------------------------------------------------------------------------------
    @property
    def ground_normal(self) -> np.ndarray:
        """World up-normal of the ground plane."""
        return ground_normal(self.config.incline, self.config.incline_direction)

    def world_positions(self) -> np.ndarray:
        """(N, 3) m: node positions in the world frame."""
        return self.shape @ self.rotation.T + self.translation

    def gcom_world(self) -> np.ndarray:
        """(3,) m: the centre of mass projected along gravity onto the ground plane."""
        com = stability.centre_of_mass(self.structure, self.world_positions()[None])[0]
        return project_to_ground(com, self.ground_normal, self.translation_ground_point())

    def translation_ground_point(self) -> np.ndarray:
        return self.world_positions()[list(self.structure.faces[self.base].nodes)].mean(axis=0)

    def _seat(self, keep: np.ndarray | None = None) -> None:
        """Pose the shape so that the base polygon rests on the ground (no sliding of its centroid)."""
        keep = self.translation_ground_point() if keep is None else keep
        self.rotation, self.translation = pose.seat(self.structure, self.shape, self.base, self.rotation, keep,
                                                    self.ground_normal)  # fmt: skip

    # actuators -------------------------------------------------------------------------------
    def set_targets(self, targets: dict[int, float]) -> None:
        for cable, value in targets.items():
            self.targets[int(cable)] = float(value)

    def hold(self) -> None:
        self.targets = self.lengths.copy()

    def break_cable(self, cable: int) -> None:
        self.broken.add(int(cable))
        self._relax_shape()

    def jam(self, cable: int) -> None:
        self.jammed.add(int(cable))

    def imu_dropout(self, duration: float) -> None:
        self._dropout_until = self.time + duration

    def imu_noise_burst(self, duration: float) -> None:
        self._burst_until = self.time + duration

    def _relax_shape(self) -> None:
        result = relax(self.structure, self.lengths, start=self.shape, broken=sorted(self.broken),
                       settings=RelaxSettings(tol=1e-5))  # fmt: skip
        if result.status[0] in ("converged", "cap") and np.all(np.isfinite(result.positions)):
            self.shape = pose.align_shape(result.positions[0], self.shape)  # no rigid drift of the body frame
            self._shape_version += 1
        self.tensions = np.where([c in self.broken for c in range(self.structure.n_cables)], 0.0, result.tensions[0])
        self._relaxed_lengths = self.lengths.copy()

    # time ------------------------------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Advance the simulated clock by dt seconds (internally in steps of at most 5 ms)."""
        steps = max(1, int(np.ceil(dt / 0.005)))
        for _ in range(steps):
            self._step(dt / steps)

    def _step(self, dt: float) -> None:
        moving = np.array([c not in self.jammed for c in range(self.structure.n_cables)])
        move = np.clip(self.targets - self.lengths, -self.config.actuator_speed * dt, self.config.actuator_speed * dt)
        self.lengths = np.clip(self.lengths + move * moving, self.structure.d_min, self.structure.d_max)
        if self.tip is None:
            if np.abs(self.lengths - self._relaxed_lengths).max() > self.config.relax_threshold or (
                np.any(self.lengths != self._relaxed_lengths) and np.all(self.lengths == self.targets)
            ):
                before = self.rotation.copy()
                self._relax_shape()
                self._seat()
                self._settling_rate = rotation_vector(self.rotation @ before.T) / dt  # the gyro sees it
            self._check_tip()
        else:
            self._advance_tip(dt)
        self.time += dt
        self._imu(dt)
        self._settling_rate = np.zeros(3)

    def _gravity_body(self) -> np.ndarray:
        return self.rotation.T @ np.array([0.0, 0.0, -1.0])

    def _check_tip(self) -> None:
        if self.time - self.last_landing_time < self.config.settle_time:
            return
        if self._no_tip == (self._shape_version, self.base):  # nothing changed since it was found stable
            return
        rows = self._base_rows[self.base]
        # flat ground: each edge is judged on its own supporting triangle, as the searches do;
        # on an incline, along the true gravity of the seated pose
        gravity = self._gravity_body()[None] if self.config.incline else None
        h = stability.heuristic(self.structure, self.shape[None], rows, gravity)[0]
        # only the edges of the facet it rests on can be tipped over (seated on it by `_seat`)
        h = np.where(stability.resting(self.structure, self.shape[None], rows).margin[0] >= 0, h, np.inf)
        k = int(np.argmin(h))
        if h[k] >= 0:
            self._no_tip = (self._shape_version, self.base)
            return
        row = int(rows[k])
        landed = stability.landing(self.structure, self.shape[None], np.array([row]))
        angle = float(landed.angle[0, 0])
        a, axis = pose.tip_axis(self.structure, self.world_positions(), row, int(landed.node[0, 0]), angle,
                                self.ground_normal)  # fmt: skip
        com = stability.centre_of_mass(self.structure, self.world_positions()[None])[0]
        offset = com - a
        radial = offset - (offset @ axis) * axis
        lever = float(np.linalg.norm(radial))
        centred = self.shape - stability.centre_of_mass(self.structure, self.shape[None])[0]
        gyration = float(np.average(np.sum(centred**2, axis=1), weights=self.structure.masses))
        self.tip = Tip(row=row, landing_face=int(landed.face[0, 0]), landing_angle=angle, axis_world=axis,
                       pivot_world=a, lever=lever, gyration_sq=gyration, alpha0=max(-h[k] / max(lever, 1e-9), 0.02),
                       start_rotation=self.rotation.copy(), start_translation=self.translation.copy())  # fmt: skip

    def _advance_tip(self, dt: float) -> None:
        tip = self.tip
        assert tip is not None
        accel = GRAVITY * tip.lever * np.sin(tip.alpha0 + tip.angle) / (tip.lever**2 + tip.gyration_sq)
        tip.rate += accel * dt
        tip.angle = min(tip.angle + tip.rate * dt, tip.landing_angle)
        turn = pose.rotation(tip.axis_world, tip.angle)
        self.rotation = turn @ tip.start_rotation
        self.translation = turn @ (tip.start_translation - tip.pivot_world) + tip.pivot_world
        self.angular_velocity = tip.rate * tip.axis_world
        if tip.angle >= tip.landing_angle:
            self.impact_rate = tip.rate
            self.base = tip.landing_face if tip.landing_face >= 0 else self.base
            self.tip = None
            self.angular_velocity = np.zeros(3)
            self.landings += 1
            self.last_landing_time = self.time
            before = self.rotation.copy()
            self._relax_shape()
            self._seat()
            self._settling_rate = rotation_vector(self.rotation @ before.T) / dt  # the gyro sees it
            self.history.append({"time": self.time, "base": self.base, "gcom": self.gcom_world()[:2].tolist(),
                                 "rested": self.time})  # fmt: skip

    # sensors ---------------------------------------------------------------------------------
    def _imu(self, dt: float) -> None:
        c = self.config
        period = 1.0 / c.imu_rate
        while self._next_imu <= self.time:
            t = self._next_imu
            self._next_imu += period
            if t < self._dropout_until:
                continue
            noise_scale = 10.0 if t < self._burst_until else 1.0
            force = self.rotation.T @ np.array([0.0, 0.0, GRAVITY])
            since = t - self.last_landing_time
            if 0 <= since < c.impact_duration:
                up = self.rotation.T @ self.ground_normal
                force = force + c.impact_accel * np.sin(np.pi * since / c.impact_duration) * up
            gyro = self.rotation.T @ (self.angular_velocity + self._settling_rate)
            accel = force + np.array(c.accel_bias) + self.rng.normal(0, c.accel_noise * noise_scale, 3)
            gyro = gyro + np.array(c.gyro_bias) + self.rng.normal(0, c.gyro_noise * noise_scale, 3)
            self._imu_buffer.append((t, accel, gyro))

    def take_imu(self) -> list[ImuReading]:
        """IMU samples (time s, accel m/s², gyro rad/s in the body frame) since the last call."""
        samples, self._imu_buffer = self._imu_buffer, []
        return samples

    def measured_tensions(self) -> np.ndarray:
        """(C,) N: tension estimates as a motor-current sensor would give them."""
        noisy = self.tensions + self.rng.normal(0, self.config.tension_noise, self.structure.n_cables)
        return np.maximum(noisy, 0.0)

    @property
    def at_rest(self) -> bool:
        return self.tip is None and self.time - self.last_landing_time >= self.config.settle_time

"""The dynamic world: the robot as MuJoCo rigid bodies and tendons behind the `Plant` interface.

Built from the robot file (`model_xml`), so any robot the format describes runs:

* each rod is a rigid body on a free joint carrying its two nodes' masses at the nodes (inertia of
  the two point masses, plus a thin-cylinder term of the rod's radius); a node that ends no rod
  is a small body with its mass;
* each cable is a spatial tendon between its two node sites. n springs (k, l0) in series with the
  actuator length d is one spring of stiffness k/n whose rest length is d + n·l0; it is
  tension-only through MuJoCo's spring dead band [0, d + n·l0]. Damping `cable_damping` (N·s/m)
  acts on a taut cable only (switched every step). A broken cable's stiffness and damping are
  zeroed: it carries nothing;
* the actuators move toward their targets at `actuator_speed` (m/s), clamped to [d_min, d_max];
  a jammed one does not move. Every physics step the rest lengths follow them;
* the ground is a plane with friction `friction`, tilted only when the config has an incline.
  The rods touch it at their ends (a `foot_radius` sphere at each node); they touch each other,
  as capsules of the rod diameter, only when the robot file's `rod_contact` is on;
* the IMU is a site fixed at the middle of rod 0: its accelerometer (specific force; impacts are
  what the contact produces, not a template) and the angular rate, both expressed in the robot's
  body frame — the least-squares rigid fit of the nodes to the starting shape, which is the model
  frame the controller uses. (A rod here spins freely about its own axis, since the cables attach
  on the axis; the hardware's off-axis attachments hold that spin, so the rod's own frame is not
  the sensor frame.) Then the quasi-static world's bias and noise model (`SimConfig`), at `imu_rate`;
* tensions are the tendon forces (spring plus damping, ≥ 0) plus the tension noise;
* a rod's spin about its own axis follows the robot's rotation (every physics step the rod's
  axial angular velocity is set to the robot's: its angular momentum about the centre of mass
  over its inertia there). The cables attach on the axis, so nothing in the model would hold that spin; the
  hardware's off-axis attachments do. Left free, a rod touching the ground is a roller on its
  foot sphere: the robot glided 0.09 m/s for tens of seconds after a landing and never came to
  rest;
* structural damping: each rod's velocity and angular velocity apart from the robot's rigid-body
  motion (the mean velocity and the rotation W above) are damped at `structural_damping` s⁻¹
  (forces −γ·m·u, torques −γ·I·(ω − W)). The cables' damping acts on
  their length rates only; the twelve-rod sways on its base at nearly constant cable lengths
  (measured: ±3 cm of the centre of mass at ~1 Hz, not decaying in 4 s), a motion the hardware's
  joint friction damps. Rigid rolling and tipping are untouched; the net force and torque are zero. Nodes
  that end no rod are not damped so.

At construction the robot is placed in its relaxed neutral shape on its base, then left to settle
for up to `presettle` s (gravity sag, contact; cable damping at least `PRESETTLE_DAMPING`) before
the clock is reset to 0. `base` is the face it last settled on, judged whenever the nodes of the
face it lies on (the one whose normal points most nearly into the ground) stop (each slower than
`land_speed` for `land_hold`: the actuators may go on deforming the rest of it, as the controller's
return to the neutral does, while a rolling or rocking robot moves its base nodes), unless every
node of the old base still touches the ground (a sagging robot lying on the nodes of two faces at
once: which one points most nearly down swaps as it sags, it has not moved); each landing in
`history` lists the nodes touching the ground (`contact`); `at_rest`
(and `settle`) wait for every node to be that slow, the shape included.
Settings and their reasons: docs/dynamic-world.md. Needs the optional `mujoco` package (extra
`dynamic`); the onboard path never imports this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.hal.world.plant import ImuReading, ground_normal, project_to_ground
from tensegrity_roll.hal.world.quasi_static import GRAVITY, SimConfig, rotation_vector
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.structure import Structure
from tensegrity_roll.onboard.physics import pose, stability
from tensegrity_roll.onboard.physics.relax import relax

try:
    import mujoco
except ImportError:  # pragma: no cover - exercised only without the extra
    mujoco = None


PRESETTLE_DAMPING = 30.0  # N·s/m, cable damping while the robot settles at construction
HOLD_REFRESH = 5  # physics steps between recomputing the robot's rotation and the structural damping


@dataclass(frozen=True)
class DynamicConfig(SimConfig):
    """`SimConfig` (actuator speed, IMU and tension sensor models, incline, seed) plus the physics (SI)."""

    timestep: float = 0.002  # s, physics step (docs/dynamic-world.md)
    friction: float = 0.8  # sliding friction coefficient, rod on ground
    cable_damping: float = 10.0  # N·s/m along a taut cable
    body_damping: float = 0.0  # N·s/m and N·m·s/rad on every free joint (air drag; 0 in a normal run)
    structural_damping: float = 20.0  # s⁻¹ on the rods' motion apart from the robot's rigid-body motion
    gravity: bool = True
    ground: bool = True
    contact_time: float = 0.01  # s, contact time constant (MuJoCo solref)
    stiffness_scale: tuple[float, ...] = ()  # per cable factor on k (empty: 1)
    mass_scale: tuple[float, ...] = ()  # per node factor on the mass (empty: 1)
    foot_radius: float = 0.002  # m, the contact sphere at each node that touches the ground
    presettle: float = 4.0  # s allowed to settle at construction
    rest_speed: float = 0.02  # m/s: every node slower than this counts as at rest
    rest_hold: float = 0.3  # s the robot must stay that slow to be at rest
    # a resting face is judged once the nodes of the face it lies on have stayed below `land_speed`
    # m/s for `land_hold` s (a landed robot rocks at a few cm/s; its other nodes move while the
    # controller returns its cables to the neutral)
    land_speed: float = 0.05
    land_hold: float = 0.1
    default_radius: float = 0.005  # m, contact radius of a rod when the robot file gives no diameter
    start_yaw: float = 0.0  # rad about the vertical: the robot's heading on its base at the start
    start_shape: tuple = field(default=(), repr=False)  # (N, 3) model-frame shape to start from (default relaxed)


def require_mujoco() -> None:
    if mujoco is None:
        raise TensegrityError("the dynamic world needs MuJoCo: pip install 'tensegrity-roll[dynamic]'")


def _scales(values: tuple[float, ...], count: int, what: str) -> np.ndarray:
    if not values:
        return np.ones(count)
    array = np.asarray(values, dtype=float)
    if array.shape != (count,) or not np.all(np.isfinite(array)) or np.any(array <= 0):
        raise TensegrityError(f"dynamic world: {what} needs {count} positive factors")
    return array


def _quat(matrix: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(matrix, dtype=float).ravel())
    return quat


def _solve_symmetric(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """x with `matrix` x = `vector` for a regular symmetric 3 × 3 matrix, by its adjugate (in plain
    floats: once per physics step, where numpy's solver costs more than the rest of the step)."""
    (a, b, c), (_, e, f), (_, _, i) = matrix.tolist()
    u, v, w = vector.tolist()
    c00, c01, c02 = e * i - f * f, c * f - b * i, b * f - c * e  # the adjugate's entries (symmetric)
    c11, c12, c22 = a * i - c * c, b * c - a * f, a * e - b * b
    det = a * c00 + b * c01 + c * c02
    return np.array([c00 * u + c01 * v + c02 * w, c01 * u + c11 * v + c12 * w, c02 * u + c12 * v + c22 * w]) / det


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 3): the row-wise cross products of (n, 3) arrays (numpy's `cross` costs ~50× more here)."""
    return a[:, [1, 2, 0]] * b[:, [2, 0, 1]] - a[:, [2, 0, 1]] * b[:, [1, 2, 0]]


def _numbers(values: np.ndarray) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def _rod_frame(ends: np.ndarray) -> np.ndarray:
    """3 × 3 rotation (body → world) whose x axis runs along the rod from its first end to its second."""
    axis = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
    other = np.array([0.0, 0, 1]) if abs(axis[2]) < 0.9 else np.array([1.0, 0, 0])
    second = np.cross(other, axis)
    second /= np.linalg.norm(second)
    return np.column_stack([axis, second, np.cross(axis, second)])


def _rod_inertia(local: np.ndarray, masses: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(centre of mass (3,), diagonal inertia (3,) about it, mass) of a rod along the body x axis whose
    end nodes at `local` (2, 3) carry `masses` (2,); a thin-cylinder term keeps it regular."""
    mass = float(masses.sum())
    com = masses @ local / mass
    offsets = local[:, 0] - com[0]
    across = float(masses @ offsets**2) + 0.25 * mass * radius**2
    return com, np.array([0.5 * mass * radius**2, across, across]), mass


def model_xml(structure: Structure, world: np.ndarray, config: DynamicConfig) -> str:
    """MJCF of the robot with its nodes at `world` (N, 3) m. See the module docstring for what is modelled."""
    c = config
    radius = structure.rod_diameter / 2 if structure.rod_diameter > 0 else c.default_radius
    masses = structure.masses * _scales(c.mass_scale, structure.n_nodes, "mass_scale")
    stiffness = structure.effective_stiffness * _scales(c.stiffness_scale, structure.n_cables, "stiffness_scale")
    gravity = f"0 0 {-GRAVITY}" if c.gravity else "0 0 0"
    lines = [f'<mujoco model="{structure.name}">',
             f'<option timestep="{c.timestep}" integrator="implicitfast" gravity="{gravity}"/>',
             f'<default><geom condim="3" friction="{c.friction} 0.005 0.0001" solref="{c.contact_time} 1"/>'
             f'<joint damping="{c.body_damping}"/></default>', "<worldbody>"]  # fmt: skip
    if c.ground:
        normal = ground_normal(c.incline, c.incline_direction)
        lines.append(f'<geom name="ground" type="plane" size="0 0 1" contype="0" conaffinity="1" '
                     f'quat="{_numbers(_quat(pose.align(np.array([0.0, 0, 1]), normal)))}"/>')  # fmt: skip
    feet = f'contype="1" conaffinity="0" size="{c.foot_radius:.9g}" mass="0"'  # ground contact at the node
    on_rod = {int(n) for pair in structure.rods for n in pair}
    for r, (a, b) in enumerate(structure.rods):
        ends = world[[a, b]]
        frame = _rod_frame(ends)
        centre = ends.mean(axis=0)
        local = (ends - centre) @ frame
        com, inertia, mass = _rod_inertia(local, masses[[a, b]], radius)
        lines += [f'<body name="rod{r}" pos="{_numbers(centre)}" quat="{_numbers(_quat(frame))}">',
                  f'<joint name="rod{r}" type="free"/>',
                  f'<inertial pos="{_numbers(com)}" mass="{mass:.9g}" diaginertia="{_numbers(inertia)}"/>']
        if structure.rod_contact:
            lines.append(f'<geom type="capsule" fromto="{_numbers(local)}" size="{radius:.9g}" mass="0" '
                         'contype="2" conaffinity="2"/>')  # fmt: skip
        for node, point in zip((a, b), local, strict=True):
            lines += [f'<site name="n{node}" pos="{_numbers(point)}"/>',
                      f'<geom type="sphere" pos="{_numbers(point)}" {feet}/>']
        if r == 0:
            lines.append('<site name="imu" pos="0 0 0"/>')
        lines.append("</body>")
    for n in range(structure.n_nodes):
        if n not in on_rod:
            lines += [f'<body name="node{n}" pos="{_numbers(world[n])}"><joint type="free"/>',
                      f'<inertial pos="0 0 0" mass="{max(masses[n], 1e-6):.9g}" diaginertia="1e-7 1e-7 1e-7"/>',
                      f'<geom type="sphere" {feet}/><site name="n{n}"/></body>']
    lines += ["</worldbody>", "<tendon>"]
    for cable, (i, j) in enumerate(structure.cables):
        rest = structure.d_neutral[cable] + structure.springs_per_cable[cable] * structure.rest_length[cable]
        lines.append(f'<spatial name="c{cable}" stiffness="{stiffness[cable]:.9g}" springlength="0 {rest:.9g}">'
                     f'<site site="n{i}"/><site site="n{j}"/></spatial>')  # fmt: skip
    lines += ["</tendon>", '<sensor><accelerometer name="accel" site="imu"/></sensor>',
              "</mujoco>"]  # fmt: skip
    return "\n".join(lines)


class DynamicRobot:
    """A robot on the ground in MuJoCo, advanced on a simulated clock; see the module docstring."""

    def __init__(self, structure: Structure, base_face: int | None = None, config: DynamicConfig | None = None,
                 position: tuple[float, float] = (0.0, 0.0)) -> None:  # fmt: skip
        require_mujoco()
        self.structure = structure
        self.config = c = config or DynamicConfig()
        self.rng = np.random.default_rng(c.seed)
        self.normal = ground_normal(c.incline, c.incline_direction)
        shape = np.asarray(c.start_shape, float) if len(c.start_shape) else relax(structure).positions[0]
        self.shape0 = shape
        kinds = [s.base for s in structure.step_types] or [structure.faces[0].kind]
        self.base = base_face if base_face is not None else int(
            next(f for f, face in enumerate(structure.faces) if face.kind == kinds[0]))  # fmt: skip
        heading = pose.rotation(np.array([0.0, 0, 1]), c.start_yaw) if c.start_yaw else np.eye(3)
        rotation, translation = pose.seat(structure, shape, self.base, heading, np.array([*position, 0.0]),
                                          self.normal)  # fmt: skip
        world = shape @ rotation.T + translation + (c.foot_radius if c.ground else 0.0) * self.normal
        self.model = mujoco.MjModel.from_xml_string(model_xml(structure, world, c))
        self.data = mujoco.MjData(self.model)
        self._sites = np.array([mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"n{n}")
                                for n in range(structure.n_nodes)])  # fmt: skip
        # rod r is body r + 1 with dofs 6r … 6r + 5 (linear in the world, then angular in the body
        # frame, whose x axis is the rod's): the order `model_xml` writes them in
        self._rods = len(structure.rods)
        self._rod_mass = self.model.body_mass[1:self._rods + 1].copy()  # kg
        self._rod_across_inertia = self.model.body_inertia[1:self._rods + 1, 1].copy()  # kg·m², about b (= c)
        self._rod_axial_extra = self.model.body_inertia[1:self._rods + 1, 0] - self._rod_across_inertia  # I_a − I_t
        self._spin, self._hold_count = np.zeros(3), 0
        table = stability.step_table(structure)
        self._face_rows = np.array([table.find(f, *face.nodes[:2]) for f, face in enumerate(structure.faces)])
        self._extra = structure.springs_per_cable * structure.rest_length  # rest length = d + n·l0
        self._intact = np.ones(structure.n_cables)
        self._moving = np.ones(structure.n_cables)
        self.lengths = structure.d_neutral.astype(float).copy()
        self.targets = self.lengths.copy()
        self.broken: set[int] = set()
        self.jammed: set[int] = set()
        self.landings = 0
        self.history: list[dict] = []
        self._imu_buffer: list[ImuReading] = []
        self._next_imu = 0.0
        self._dropout_until = -1.0
        self._burst_until = -1.0
        self._last_positions = self.world_positions()
        self._last_check = 0.0
        self._slow_since: float | None = 0.0  # s: every node slow since
        self._still_since: float | None = 0.0  # s: the nodes of the face it lies on slow since
        self._judged = False  # the resting face has been judged since those nodes stopped
        self._offset = 0.0  # s of presettling taken off the clock
        self._imu_site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "imu")
        self._centred_shape = shape - shape.mean(axis=0)
        self._damping = max(c.cable_damping, PRESETTLE_DAMPING)
        self._accel_bias, self._gyro_bias = np.array(c.accel_bias, float), np.array(c.gyro_bias, float)
        self._rest = self.lengths + self._extra
        self._tracking, self._until = False, 0.0
        self._apply_actuators()
        mujoco.mj_forward(self.model, self.data)
        self._last_rotation, self._last_imu_time = self.body_rotation(), 0.0
        rested = self.settle(c.presettle)
        self._damping = c.cable_damping
        self._offset = self.data.time
        self._next_imu, self._imu_buffer, self._last_check, self._last_imu_time, self._until = 0.0, [], 0.0, 0.0, 0.0
        self._slow_since = self._still_since = -c.rest_hold if rested else None
        self.history.clear()
        self.landings = 0

    # state -----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time - self._offset)

    def world_positions(self) -> np.ndarray:
        return self.data.site_xpos[self._sites].copy()

    def gcom_world(self) -> np.ndarray:
        com = stability.centre_of_mass(self.structure, self.world_positions()[None])[0]
        return project_to_ground(com, self.normal, self.config.foot_radius * self.normal)

    def body_rotation(self) -> np.ndarray:
        """3 × 3 rotation, model frame → world: the least-squares rigid fit (Kabsch) of the node
        positions to the starting shape — the robot's body frame, in which the IMU reports."""
        cross = self.data.site_xpos[self._sites].T @ self._centred_shape  # M (the shape is centred); R = M (MᵀM)^-½
        (a, b, c), (d, e, f), (g, h, i) = cross.tolist()
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        values, vectors, quat = np.zeros(3), np.zeros(9), np.zeros(4)
        if det > 0:
            mujoco.mju_eig3(values, vectors, quat, (cross.T @ cross).ravel())
        if det <= 0 or values.min() <= 1e-12 * values.max():  # reflected or (nearly) flat: the SVD solution
            u, _, vt = np.linalg.svd(cross.T)
            u[:, -1] *= np.sign(np.linalg.det(u @ vt)) or 1.0
            return (u @ vt).T
        vectors = vectors.reshape(3, 3)
        return cross @ (vectors / np.sqrt(values)) @ vectors.T

    def cable_lengths(self) -> np.ndarray:
        """(C,) m: node-to-node cable lengths."""
        world = self.world_positions()
        return np.linalg.norm(world[self.structure.cables[:, 1]] - world[self.structure.cables[:, 0]], axis=1)

    def cable_forces(self) -> np.ndarray:
        """(C,) N: tendon forces (spring plus damping), zero when slack or broken."""
        d, m = self.data, self.model
        stretch = d.ten_length - m.tendon_lengthspring[:, 1]
        force = m.tendon_stiffness * stretch + m.tendon_damping * d.ten_velocity
        return np.where(stretch > 0, np.maximum(force, 0.0), 0.0)

    def resting_face(self) -> int:
        """The face whose outward normal points most nearly into the ground now."""
        downs = stability.support(self.structure, self.world_positions()[None], self._face_rows).down[0]
        return int(np.argmax(downs @ -self.normal))

    def touching(self, tolerance: float = 3e-3) -> np.ndarray:
        """(N,) bool: nodes within `tolerance` m of contact with the ground."""
        height = (self.world_positions() @ self.normal) - self.config.foot_radius
        return height < tolerance

    @property
    def at_rest(self) -> bool:
        return self._slow_since is not None and self.time - self._slow_since >= self.config.rest_hold

    # actuators and faults --------------------------------------------------------------------
    def set_targets(self, targets: dict[int, float]) -> None:
        for cable, value in targets.items():
            self.targets[int(cable)] = float(value)
        self._tracking = True

    def hold(self) -> None:
        self.targets = self.lengths.copy()

    def break_cable(self, cable: int) -> None:
        self.broken.add(int(cable))
        self._intact[int(cable)] = 0.0
        self.model.tendon_stiffness[int(cable)] = 0.0

    def jam(self, cable: int) -> None:
        self.jammed.add(int(cable))
        self._moving[int(cable)] = 0.0

    def imu_dropout(self, duration: float) -> None:
        self._dropout_until = self.time + duration

    def imu_noise_burst(self, duration: float) -> None:
        self._burst_until = self.time + duration

    # time ------------------------------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Advance the simulated clock by dt s (whole physics steps; the remainder carries over)."""
        self._until += dt
        for _ in range(round((self._until - self.time) / self.config.timestep)):
            self._step()

    def settle(self, limit: float) -> bool:
        """Run with the actuators as they are until at rest (True) or `limit` s have passed."""
        for _ in range(round(limit / self.config.timestep)):
            self._step()
            if self.at_rest:
                self._until = self.time
                return True
        self._until = self.time
        return False

    def _apply_actuators(self) -> None:
        """Actuators one step toward their targets, rest lengths after them, damping on taut cables."""
        if self._tracking:
            step = self.config.actuator_speed * self.config.timestep
            gap = self.targets - self.lengths
            self.lengths += np.minimum(np.maximum(gap, -step), step) * self._moving
            np.minimum(np.maximum(self.lengths, self.structure.d_min), self.structure.d_max, out=self.lengths)
            self._rest = self.lengths + self._extra
            self.model.tendon_lengthspring[:, 1] = self._rest
            self._tracking = bool(np.any(np.abs(gap) * self._moving > step))
        self.model.tendon_damping[:] = (self.data.ten_length > self._rest) * self._damping * self._intact

    def _hold_rods(self) -> None:
        """Each rod's spin about its own axis set to the robot's rotation W; every `HOLD_REFRESH`
        steps W and the structural damping forces are recomputed (module docstring)."""
        d, rods = self.data, slice(1, self._rods + 1)
        self._hold_count = (self._hold_count + 1) % HOLD_REFRESH
        if self._hold_count == 1 or HOLD_REFRESH == 1:
            self._refresh_hold()
        d.qvel[3:6 * self._rods:6] = d.xmat[rods, 0::3] @ self._spin

    def _refresh_hold(self) -> None:
        """The robot's rigid-body motion — mean velocity V and angular velocity W = I⁻¹L (L its
        angular momentum about the centre of mass, I its inertia there, rods' own inertia
        included) — and the damping of every rod's motion apart from it: forces −γ·m·u and
        torques −γ·I_rod·(ω − W), held until the next refresh. The residual motion has no momentum
        and no angular momentum, so the damping exerts no net force or torque."""
        d, rods = self.data, slice(1, self._rods + 1)
        frames = d.xmat[rods].reshape(-1, 3, 3)
        axes = frames[:, :, 0]  # (R, 3): the rod axes in the world
        velocity = d.qvel[:6 * self._rods].reshape(-1, 6)
        omega = np.einsum("nij,nj->ni", frames, velocity[:, 3:])  # (R, 3), world
        centres = d.xipos[rods]
        linear = velocity[:, :3] + _cross_rows(omega, centres - d.xpos[rods])  # (R, 3): at each rod's centre of mass
        mass, across, extra = self._rod_mass, self._rod_across_inertia, self._rod_axial_extra
        arm = centres - mass @ centres / mass.sum()
        axial = np.einsum("ni,ni->n", axes, omega)  # rad/s, each rod's spin
        momentum = mass @ _cross_rows(arm, linear) + across @ omega + (extra * axial) @ axes
        weighted = (mass[:, None] * arm).T
        inertia = ((weighted.ravel() @ arm.T.ravel()) + across.sum()) * np.eye(3) - weighted @ arm
        inertia += (extra[:, None] * axes).T @ axes
        self._spin = spin = _solve_symmetric(inertia, momentum)
        gain = -self.config.structural_damping
        if gain == 0:
            return
        omega += axes * (axes @ spin - axial)[:, None]  # the spin as `_hold_rods` sets it
        x, y, z = spin.tolist()
        residual = linear - mass @ linear / mass.sum() - arm @ np.array([[0.0, z, -y], [-z, 0.0, x], [y, -x, 0.0]])
        d.xfrc_applied[rods, :3] = gain * mass[:, None] * residual
        d.xfrc_applied[rods, 3:] = gain * across[:, None] * (omega - spin)

    def _step(self) -> None:
        self._apply_actuators()
        self._hold_rods()
        mujoco.mj_step(self.model, self.data)
        now = self.data.time - self._offset
        if now + 1e-12 >= self._next_imu:
            self._imu(now)
        if now - self._last_check >= 0.02:
            self._watch_rest()

    def _watch_rest(self) -> None:
        """Every node's speed and the speed of the nodes of the face it lies on since the last
        check; a new resting face once those have stopped for `land_hold`."""
        positions, last = self.world_positions(), self._last_positions
        elapsed = self.time - self._last_check
        speed = np.linalg.norm(positions - last, axis=1).max() / elapsed
        face = self.resting_face()
        base = list(self.structure.faces[face].nodes)
        rolling = np.linalg.norm(positions[base] - last[base], axis=1).max() / elapsed
        self._last_positions, self._last_check = positions, self.time
        slow = self.config.rest_speed
        self._slow_since = None if speed >= slow else self.time if self._slow_since is None else self._slow_since
        if rolling >= self.config.land_speed:
            self._still_since, self._judged = None, False
            return
        self._still_since = self.time if self._still_since is None else self._still_since
        if self.time - self._still_since >= self.config.land_hold and self.config.ground and not self._judged:
            self._judged = True
            touching = self.touching()
            # a new face only if the old one left the ground: a sagging robot on the nodes of two
            # faces at once swaps which one points most nearly down without moving
            if face != self.base and not touching[list(self.structure.faces[self.base].nodes)].all():
                self.base = face
                self.landings += 1
                self.history.append({"time": self.time, "base": face, "gcom": self.gcom_world()[:2].tolist(),
                                     "rested": self._still_since,
                                     "contact": [int(n) for n in np.flatnonzero(touching)]})  # fmt: skip

    # sensors ---------------------------------------------------------------------------------
    def _imu(self, t: float) -> None:
        c = self.config
        self._next_imu += 1.0 / c.imu_rate
        rotation = self.body_rotation()
        force = rotation.T @ (self.data.site_xmat[self._imu_site].reshape(3, 3) @ self.data.sensordata[0:3])
        elapsed = t - self._last_imu_time
        turn = rotation_vector(rotation @ self._last_rotation.T)
        rate = rotation.T @ turn / elapsed if elapsed > 0 else np.zeros(3)
        self._last_rotation, self._last_imu_time = rotation, t
        if t < self._dropout_until:
            return
        scale = 10.0 if t < self._burst_until else 1.0
        noise = self.rng.standard_normal(6) * scale
        self._imu_buffer.append((t, force + self._accel_bias + c.accel_noise * noise[:3],
                                 rate + self._gyro_bias + c.gyro_noise * noise[3:]))  # fmt: skip

    def take_imu(self) -> list[ImuReading]:
        samples, self._imu_buffer = self._imu_buffer, []
        return samples

    def measured_tensions(self) -> np.ndarray:
        noisy = self.cable_forces() + self.rng.normal(0, self.config.tension_noise, self.structure.n_cables)
        return np.maximum(noisy, 0.0) * self._intact

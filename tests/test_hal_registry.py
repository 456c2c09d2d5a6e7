"""The HAL backend registry: one vocabulary for run, bench and the coming emulate and hw."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from tensegrity_roll.hal.backends.can_backend import CanActuators
from tensegrity_roll.hal.backends.registry import ACTUATORS, IMUS, actuators_from_config, imu_from_config, parse
from tensegrity_roll.hal.backends.serial_backend import SerialActuators
from tensegrity_roll.hal.backends.sim_hal import SimActuators, SimImu
from tensegrity_roll.hal.interfaces import Lifecycle
from tensegrity_roll.hal.rig import KINDS, SETUPS
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot
from tensegrity_roll.onboard.core.errors import TensegrityError

ROOT = Path(__file__).resolve().parent.parent


def test_options_get_their_defaults_and_types():
    backend, options = parse({"kind": "can", "bitrate": 500_000}, ACTUATORS, "hal")
    assert backend.kind == "can" and options == {"interface": "socketcan", "channel": "can0", "bitrate": 500_000,
                                                 "options": {}, "max_speed": 0.05}  # fmt: skip
    _, options = parse({"port": "/dev/ttyUSB0", "kind": "serial"}, IMUS, "imu")
    assert options == {"port": "/dev/ttyUSB0", "baudrate": 921_600}
    _, options = parse({"port": "loop://"}, IMUS, "imu", default_kind="serial")
    assert options["port"] == "loop://"


@pytest.mark.parametrize("spec, words", [
    ({"kind": "sim"}, "hal.kind must be 'serial' or 'can', got 'sim'"),  # no plant outside the bench
    ({}, "hal.kind must be 'serial' or 'can'"),
    ({"kind": "serial"}, "hal.port is required for a serial HAL"),
    ({"kind": "can", "bitrate": "fast"}, "hal.bitrate must be a whole number ≥ 1, got 'fast'"),
    ({"kind": "serial", "port": "/dev/x", "max_speed": 3}, r"hal.max_speed must be in \(0, 1\] m/s"),
    ({"kind": "can", "options": [1]}, "hal.options must be a mapping"),
    ({"kind": "can", "colour": "red"}, "hal: unknown key 'colour'"),
    ("can", "hal must be a mapping"),
])  # fmt: skip
def test_bad_configs_name_the_key(spec, words, six_rod):
    with pytest.raises(TensegrityError, match=words):
        actuators_from_config(spec, six_rod, lambda: 0.0)


def test_every_backend_is_built_unconfigured_from_its_config(six_rod):
    robot = SimulatedRobot(six_rod)
    can = actuators_from_config({"kind": "can", "interface": "virtual", "channel": f"registry-{id(robot)}"}, six_rod,
                                lambda: robot.time)  # fmt: skip
    serial = actuators_from_config({"kind": "serial", "port": "loop://", "channel": "ignored"}, six_rod, lambda: 0.0)
    sim = actuators_from_config({"kind": "sim"}, six_rod, lambda: robot.time, robot)
    assert isinstance(can, CanActuators) and can.interface == "virtual" and isinstance(serial, SerialActuators)
    assert isinstance(sim, SimActuators) and sim.robot is robot
    assert all(a.state is Lifecycle.UNCONFIGURED for a in (can, serial, sim))
    assert isinstance(imu_from_config({"kind": "sim"}, robot), SimImu)
    assert set(KINDS) == set(SETUPS) == {"sim", "can-virtual", "serial-pty"}
    assert SETUPS["sim"](robot).hal["kind"] in ACTUATORS


def test_run_reports_a_bad_hal_option_in_one_line(tmp_path):
    config = tmp_path / "robot.yaml"
    config.write_text(f"robot: six-rod\nstart: [0, 4, 8]\nhal: {{kind: can, bitrate: fast}}\nlog: {tmp_path}\n")
    process = subprocess.run([sys.executable, "-m", "tensegrity_roll.onboard", "run", "--config", str(config)],
                             cwd=ROOT, capture_output=True, text=True, timeout=60)  # fmt: skip
    assert process.returncode == 2 and "run config: hal.bitrate must be a whole number" in process.stderr
    assert "Traceback" not in process.stderr

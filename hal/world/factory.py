"""Choosing a world by name: `make_world("quasi-static" | "dynamic", structure, ...)` returns a `Plant`.

The dynamic world (MuJoCo) is imported only when asked for, so the quasi-static path — and the
onboard code — never needs the `mujoco` package.
"""

from __future__ import annotations

from dataclasses import asdict

from tensegrity_roll.hal.world import WORLDS
from tensegrity_roll.hal.world.plant import Plant
from tensegrity_roll.hal.world.quasi_static import SimConfig, SimulatedRobot
from tensegrity_roll.onboard.core.errors import TensegrityError
from tensegrity_roll.onboard.model.structure import Structure


def make_world(kind: str, structure: Structure, base: int | None = None, config: SimConfig | None = None,
               position: tuple[float, float] = (0.0, 0.0)) -> Plant:  # fmt: skip
    """A simulated robot of `kind` resting on face `base` (default: the first face of the first step
    type's base kind) at ground `position` (m). A plain `SimConfig` is carried over into the dynamic
    world's `DynamicConfig` (its physics settings at their defaults)."""
    if kind == "quasi-static":
        return SimulatedRobot(structure, base, config, position)
    if kind == "dynamic":
        from tensegrity_roll.hal.world.dynamic import DynamicConfig, DynamicRobot

        if config is not None and not isinstance(config, DynamicConfig):
            config = DynamicConfig(**asdict(config))
        return DynamicRobot(structure, base, config, position)
    raise TensegrityError(f"unknown world {kind!r}: choose one of {', '.join(WORLDS)}")

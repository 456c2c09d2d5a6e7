"""Shared fixtures: the shipped robots and their relaxed neutral shapes."""

from __future__ import annotations

import copy

import pytest
import yaml
from tensegrity_roll.onboard.model.robot_files import load_robot, robot_path
from tensegrity_roll.onboard.physics.relax import relax


@pytest.fixture(scope="session")
def six_rod():
    return load_robot("six-rod")


@pytest.fixture(scope="session")
def twelve_rod():
    return load_robot("twelve-rod")


@pytest.fixture(scope="session")
def six_neutral(six_rod):
    return relax(six_rod)


@pytest.fixture(scope="session")
def twelve_neutral(twelve_rod):
    return relax(twelve_rod)


@pytest.fixture()
def six_rod_dict():
    """A fresh, mutable copy of the six-rod robot file."""
    return copy.deepcopy(yaml.safe_load(robot_path("six-rod").read_text()))

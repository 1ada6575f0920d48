import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def robot_config():
    from quadmanip_gym.config import load_robot_config

    return load_robot_config()


@pytest.fixture(scope="session")
def robot(robot_config):
    from quadmanip_gym.robot import build_robot

    return build_robot(robot_config)

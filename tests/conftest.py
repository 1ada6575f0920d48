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


@pytest.fixture(scope="session")
def controller_params():
    from controllers.params import ControllerParams
    from quadmanip_gym.config import load

    return load(ControllerParams, "controller")


@pytest.fixture(scope="session")
def nominal_impedance():
    from controllers.params import ImpedanceParams

    return ImpedanceParams.critically_damped(base_mass=92, base_stiffness=1000, ee_mass=4, ee_stiffness=500)


@pytest.fixture
def stand_state(robot):
    from controllers.state import mujoco_to_pinocchio

    return mujoco_to_pinocchio(*robot.stand_state())

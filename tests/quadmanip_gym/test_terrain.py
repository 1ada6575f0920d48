"""Terrain: the specs and their errors, the generated ground, the keyframe posed on it, and a trot on it."""

import json

import mujoco
import numpy as np
import pytest

from controllers.gait import GaitParams
from controllers.params import ImpedanceParams
from quadmanip_gym.errors import ConfigError
from quadmanip_gym.sim.closed_loop import ClosedLoop
from quadmanip_gym.sim.simulation import Simulation
from quadmanip_gym.sim.terrain_model import PATCH_PROUD_M, START_PAD_M, Ground, terrain_model
from quadmanip_gym.terrain import KINDS, Flat, Rough, Slippery, Slope, Steps, parse_terrain, sample_terrain


def test_a_terrain_is_read_from_a_name_a_dict_or_json_and_bad_values_name_their_range():
    assert parse_terrain(None) == Flat() and parse_terrain("flat") == Flat()
    assert parse_terrain("slope") == Slope(angle_deg=15.0)  # a name: the top of its range
    assert parse_terrain({"kind": "rough", "amplitude_m": 0.02}) == Rough(amplitude_m=0.02)
    assert parse_terrain(json.dumps({"kind": "steps", "height_m": 0.05, "seed": 3})) == Steps(height_m=0.05, seed=3)
    with pytest.raises(ConfigError, match="'ice' is not one of flat, slope, steps, rough, slippery"):
        parse_terrain("ice")
    with pytest.raises(ConfigError, match="angle_deg"):
        parse_terrain({"kind": "slope", "angle_deg": 20})
    with pytest.raises(ConfigError, match="height_m"):
        parse_terrain({"kind": "steps", "height_m": 0.1})
    with pytest.raises(ConfigError, match="amplitude"):
        parse_terrain({"kind": "slope", "amplitude_m": 0.01})  # another kind's field


def test_flat_is_the_robots_own_model(robot):
    assert terrain_model(robot, Flat()) is robot.mj_model


def test_a_rough_field_stays_in_its_range_and_follows_its_seed():
    terrain = Rough(amplitude_m=0.03, seed=2)
    ground = Ground(terrain, 0.8)
    assert ground.grid.max() <= 0.03 + 1e-12 and ground.grid.min() >= -0.03 - 1e-12
    assert ground.grid.max() - ground.grid.min() > 0.5 * 0.03
    np.testing.assert_array_equal(Ground(terrain, 0.8).grid, ground.grid)
    assert not np.array_equal(Ground(terrain.model_copy(update={"seed": 9}), 0.8).grid, ground.grid)


def test_steps_are_boxes_on_the_floor_in_range_off_the_start_pad_and_follow_their_seed():
    terrain = Steps(height_m=0.06, cell_m=0.5, seed=1)
    ground = Ground(terrain, 0.8)
    x0, x1, y0, y1, top, mu = ground.boxes.T
    assert ground.grid is None and top.max() <= 0.06 and top.min() >= 0.0 and np.ptp(top) > 0.5 * 0.06
    np.testing.assert_allclose(np.union1d(x1 - x0, y1 - y0), [0.5])  # whole cells over the field
    assert ((np.maximum(abs(x0), abs(x1)) > START_PAD_M) | (np.maximum(abs(y0), abs(y1)) > START_PAD_M)).all()
    np.testing.assert_array_equal(mu, 0.8)
    x = np.linspace(-START_PAD_M, START_PAD_M, 11) * 0.999  # the start pad is the floor (its edges: steps)
    np.testing.assert_array_equal(ground.height(x[:, None], x[None, :]), 0.0)
    np.testing.assert_array_equal(Ground(terrain, 0.8).boxes, ground.boxes)
    assert not np.array_equal(Ground(terrain.model_copy(update={"seed": 9}), 0.8).boxes, ground.boxes)
    # The height is the top of the box a point is over (looked up cell by cell), the floor's 0 elsewhere.
    points = np.random.default_rng(1).uniform([-5.0, -5.0], [23.0, 5.0], (2000, 2))
    over = ((points[:, :1] >= x0) & (points[:, :1] <= x1) & (points[:, 1:] >= y0) & (points[:, 1:] <= y1))
    tops = np.where(over, top, 0.0).max(axis=1)
    np.testing.assert_array_equal(ground.height(points[:, 0], points[:, 1]), tops)
    assert [ground.height(x, y) for x, y in points[:50]] == tops[:50].tolist()


@pytest.mark.parametrize("terrain", [Steps(seed=3), Rough(seed=3), Slope(angle_deg=10, heading_deg=30)],
                         ids=["steps", "rough", "slope"])
def test_the_height_a_fall_is_measured_from_is_the_simulated_grounds(robot, terrain):
    """A ray cast down onto the compiled model meets the ground at `Ground.height` (the robot's geoms aside)."""
    sim = Simulation(robot, terrain)
    mujoco.mj_forward(sim.model, sim.data)
    geom = np.zeros(1, dtype=np.int32)
    points = np.random.default_rng(0).uniform([-3.0, -3.0], [8.0, 3.0], (300, 2))
    for x, y in points:
        distance = mujoco.mj_ray(sim.model, sim.data, np.array([x, y, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1,
                                 -1, geom)
        if sim.model.geom_bodyid[geom[0]] == 0:
            assert 1.0 - distance == pytest.approx(sim.ground_height(np.array([x, y, 0.0])), abs=1e-3)


def test_a_foot_against_a_steps_face_is_not_standing(robot):
    """A foot sphere touching a step's vertical face, in the air, has a contact but no support."""
    sim = Simulation(robot, Steps(seed=0))
    ground = sim.ground
    below = ground.height(ground.boxes[:, 0] - 0.1, ground.boxes[:, 2:4].mean(axis=1))  # the ground before each face
    k = int(np.argmax(ground.boxes[:, 4] - below))  # the highest face
    x0, _, y0, y1, top, _ = ground.boxes[k]
    assert top - below[k] > 3 * robot.foot_radius
    mujoco.mj_forward(sim.model, sim.data)
    target = np.array([x0 - robot.foot_radius + 0.002, (y0 + y1) / 2, below[k] + 1.5 * robot.foot_radius])
    sim.data.qpos[:3] += target - sim.foot_centres()[0]  # the whole robot moved: lf's sphere 2 mm into the face
    mujoco.mj_forward(sim.model, sim.data)
    names = {sim.model.geom(g).name for pair in sim.data.contact.geom[: sim.data.ncon] for g in pair}
    assert robot.foot_sites[0] in names and any(n.startswith("step_") for n in names)
    assert not sim.foot_contacts()[0]


@pytest.mark.parametrize("kind", [k for k in KINDS if k != "flat"])
def test_the_keyframe_stands_every_foot_on_its_ground(robot, kind):
    sim = Simulation(robot, parse_terrain(kind))
    mujoco.mj_forward(sim.model, sim.data)
    feet, ground = sim.foot_centres(), sim.ground
    # The sphere's centre r / n_z above the ground (n: the plane's normal; 1 on level ground), within a millimetre
    # (a heightfield's triangles against bilinear heights).
    gap = feet[:, 2] - ground.height(feet[:, 0], feet[:, 1]) - robot.foot_radius
    slack = robot.foot_radius * (1 / np.cos(np.radians(15.0)) - 1) if kind == "slope" else 0.0
    np.testing.assert_allclose(gap, slack, atol=1e-3)
    base = sim.base_position()
    assert abs(base[0]) < 1e-9 and abs(base[1]) < 1e-9  # the centre of mass stays over the feet


def test_a_slippery_patch_sets_the_contacts_friction(robot, controller_params):
    loop = ClosedLoop(robot, controller_params, ImpedanceParams.paper_nominal(), settle=0.3,
                      terrain=Slippery(patch_friction=(0.35, 0.35), coverage=0.8, seed=4))
    loop.reset()  # standing under the controller
    sim, ground = loop.sim, loop.sim.ground
    model, data = sim.model, sim.data
    on_patch = 0
    for i in range(data.ncon):
        c = data.contact[i]
        ground_geom = c.geom1 if model.geom_bodyid[c.geom1] == 0 else c.geom2
        # A foot on a patch has the patch's friction, not the larger of the two (MuJoCo's geom priority).
        assert c.friction[0] == pytest.approx(model.geom_friction[ground_geom, 0])
        on_patch += model.geom(ground_geom).name.startswith("patch_")
    assert on_patch and 0.35 in [ground.friction(x, y) for x, y, _ in sim.foot_centres()]
    assert all(ground.height((x0 + x1) / 2, (y0 + y1) / 2) == PATCH_PROUD_M for x0, x1, y0, y1, *_ in ground.boxes)


def test_terrains_drawn_for_episodes_follow_the_generator():
    draws = [sample_terrain(np.random.default_rng(7)) for _ in range(2)]
    assert draws[0] == draws[1]
    kinds = {sample_terrain(np.random.default_rng(s)).kind for s in range(40)}
    assert kinds == set(KINDS)
    assert {sample_terrain(np.random.default_rng(s), 0.0) for s in range(20)} == {Flat()}
    mixed = [sample_terrain(np.random.default_rng(s), 0.3) == Flat() for s in range(200)]
    assert 0.66 < np.mean(mixed) < 0.86  # 0.7 flat, and flat is one of the 5 kinds drawn for the other 0.3: 0.76
    choices = (Slope(angle_deg=10.0), Steps(height_m=0.02))  # a list of specs: their values, a fresh layout each
    listed = [sample_terrain(np.random.default_rng(s), 1.0, choices) for s in range(20)]
    assert {t.kind for t in listed} == {"slope", "steps"}
    assert {t.angle_deg for t in listed if t.kind == "slope"} == {10.0}
    steps = [t for t in listed if t.kind == "steps"]
    assert {t.height_m for t in steps} == {0.02} and len({t.seed for t in steps}) == len(steps)


def test_an_env_draws_terrain_for_its_share_of_episodes_and_refuses_a_share_outside_0_1():
    import gymnasium as gym

    from quadmanip_gym.errors import ConfigError

    env = gym.make("QuadManip-Stance-v0", terrain="random", terrain_share=0.0, episode_duration=0.5)
    assert {env.reset(seed=s)[1]["terrain"]["kind"] for s in range(3)} == {"flat"}
    env.close()
    with pytest.raises(ConfigError, match="terrain_share"):
        gym.make("QuadManip-Stance-v0", terrain="random", terrain_share=1.5)


def test_an_env_draws_from_a_list_of_terrains_and_refuses_an_empty_one():
    import gymnasium as gym

    from quadmanip_gym.errors import ConfigError

    env = gym.make("QuadManip-Stance-v0", terrain=[{"kind": "slope", "angle_deg": 10.0}, "slippery"],
                   terrain_share=0.5, episode_duration=0.5)
    kinds = [env.reset(seed=s)[1]["terrain"]["kind"] for s in range(8)]
    assert set(kinds) <= {"flat", "slope", "slippery"} and "flat" in kinds and len(set(kinds)) > 1
    env.close()
    with pytest.raises(ConfigError, match="at least one"):
        gym.make("QuadManip-Stance-v0", terrain=[])


def test_a_trot_walks_down_a_slope_without_a_fall(robot, controller_params):
    """Downhill, the base ends far below its start: a fall is measured from the ground under it, not from z = 0."""
    loop = ClosedLoop(robot, controller_params, ImpedanceParams.paper_nominal(), settle=0.3,
                      gait=GaitParams(duty_factor=0.65, step_frequency=1.4),  # GP2
                      terrain=Slope(angle_deg=15.0, heading_deg=180.0))
    loop.set_command((0.3, 0.0))
    loop.reset()
    start = loop.sim.base_position()
    loop.run(4000)
    assert not loop.events.fell, loop.events.fall_reason
    assert loop.events.qp_failures == 0
    drop = start[2] - loop.sim.base_position()[2]
    assert drop == pytest.approx(np.tan(np.radians(15.0)) * 1.2, rel=0.25)  # 1.2 m walked downhill
    assert loop.ground is not None  # `auto`: off the flat floor the controller reads the ground from its feet
    assert loop.gait.placement == controller_params.terrain_foot_placement  # ... and lets contact end each step


def test_a_trot_anchored_mid_stride_reads_even_ground_from_where_its_swinging_feet_last_stood(robot, controller_params):
    """After a warm-up t = 0 falls mid-trot: the feet in the air count where they lifted off, so a slope reads as
    even (apex at its base) and the plane is the ground's, not raised by the lifted feet."""
    loop = ClosedLoop(robot, controller_params, ImpedanceParams.paper_nominal(), settle=0.3, warmup=0.5,
                      gait=GaitParams(duty_factor=0.65, step_frequency=1.8), terrain=Slope(angle_deg=10.0))
    loop.reset()
    assert not all(loop.stance)  # anchored with a pair in the air
    est = loop.ground.estimate
    assert est.unevenness < 2e-3  # (with the lifted feet's points: ~half their 7 cm lift)
    x, y = loop.feet_at_start[:, :2].mean(axis=0)
    assert est.height(x, y) == pytest.approx(loop.sim.ground_height(np.array([x, y, 0.0])), abs=5e-3)
    loop.run(600)  # every lift-off over the slope keeps the base apex
    assert loop.gait.apex == pytest.approx(controller_params.terrain_foot_placement.swing_height, abs=5e-3)


def test_on_the_flat_floor_auto_is_the_flat_controller(robot, controller_params):
    loop = ClosedLoop(robot, controller_params, ImpedanceParams.paper_nominal(),
                      gait=GaitParams(duty_factor=0.65, step_frequency=1.8))
    loop.reset()
    assert loop.ground is None and loop.gait.ground is None
    assert loop.gait.placement == controller_params.foot_placement != controller_params.terrain_foot_placement


def test_an_env_takes_its_terrain_from_its_config_or_a_reset_option_and_reports_it():
    import gymnasium as gym

    from quadmanip_gym.errors import OptionError

    env = gym.make("QuadManip-Trot-v0", terrain={"kind": "rough", "amplitude_m": 0.01})
    _, info = env.reset(seed=0)
    assert info["terrain"] == Rough(amplitude_m=0.01).model_dump()
    _, info = env.reset(seed=0, options={"terrain": {"kind": "slope", "angle_deg": 5}})
    assert info["terrain"]["kind"] == "slope" and env.unwrapped.loop.sim.terrain == Slope(angle_deg=5)
    _, reward, terminated, _, _ = env.step(np.zeros(env.action_space.shape))
    assert np.isfinite(reward) and not terminated
    with pytest.raises(OptionError, match="bad terrain option.*angle_deg"):
        env.reset(options={"terrain": {"kind": "slope", "angle_deg": 40}})
    env.close()


def test_the_observation_holds_the_controllers_ground_mode_and_what_the_feet_found():
    import gymnasium as gym

    from quadmanip_gym.envs.layout import GROUND_SCALE, OBSERVATION

    env = gym.make("QuadManip-Stance-v0", episode_duration=0.5)
    flat = OBSERVATION.read(env.reset(seed=0)[0], "ground")
    sloped = OBSERVATION.read(env.reset(seed=0, options={"terrain": {"kind": "slope", "angle_deg": 10.0}})[0], "ground")
    assert flat[0] == 0.0 and sloped[0] == 1.0  # the operator's switch (ground_model auto), as the robot knows it
    assert flat[1] / GROUND_SCALE[0] < 5e-4 and abs(flat[2]) < 0.005  # standing feet: level and even within mm
    assert sloped[2] / GROUND_SCALE[1] == pytest.approx(np.radians(10.0), abs=0.01)  # the slope, from the feet
    env.close()


def test_a_random_terrain_env_draws_the_same_terrains_for_the_same_seeds_and_keeps_its_plant():
    import gymnasium as gym

    env = gym.make("QuadManip-Stance-v0", terrain="random", episode_duration=0.5, plant="realistic")
    kinds = [[env.reset(seed=s)[1]["terrain"] for s in (3, 4)] for _ in range(2)]
    assert kinds[0] == kinds[1] and kinds[0][0] != kinds[0][1]
    assert env.unwrapped.loop.plant is not None  # the plant is set on the loop of the episode's terrain
    env.close()


def test_the_cli_reads_terrain_lists_for_robustness_only():
    from quadmanip_gym.errors import UserError
    from quadmanip_gym.tools.cli import build_parser
    from quadmanip_gym.tools.commands import _terrain, env_kwargs, terrains

    parser = build_parser()[0]
    args = parser.parse_args(["robustness", "--terrain", "slope,steps,rough,slippery"])
    assert [t.kind for t in terrains(args)] == ["slope", "steps", "rough", "slippery"]
    args = parser.parse_args(["--terrain", "slope,rough", "reproduce"])
    with pytest.raises(UserError, match="one terrain"):
        _terrain(args)
    args = parser.parse_args(["safety", "--terrain", '{"kind": "slope", "angle_deg": 5}'])
    assert env_kwargs(args)["terrain"] == Slope(angle_deg=5).model_dump()
    assert "terrain" not in env_kwargs(parser.parse_args(["safety"]))
    with pytest.raises(UserError, match="'ice' is not one of"):
        terrains(parser.parse_args(["demo", "--terrain", "ice"]))


def test_steps_whose_cells_do_not_divide_the_field_are_the_floor_beyond_it():
    """0.3 m cells: the field's edge cuts its last cells; beyond the field the height is the floor's, as the boxes."""
    ground = Ground(Steps(cell_m=0.3, height_m=0.05, seed=3), 0.8)
    x0, x1, y0, y1, top, _ = ground.boxes.T
    points = np.random.default_rng(2).uniform([-5.0, -5.0], [23.0, 5.0], (3000, 2))
    over = ((points[:, :1] >= x0) & (points[:, :1] <= x1) & (points[:, 1:] >= y0) & (points[:, 1:] <= y1))
    np.testing.assert_array_equal(ground.height(points[:, 0], points[:, 1]), np.where(over, top, 0.0).max(axis=1))
    assert ground.height(3.0, 4.1) == 0.0 and ground.height(22.1, 0.0) == 0.0

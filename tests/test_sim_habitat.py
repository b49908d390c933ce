"""The habitat-sim backend.

habitat-sim is not installable here (conda only), so most of these tests run the adapter against a
*fake* ``habitat_sim`` module (``FakeHabitatSim`` below, inserted into ``sys.modules``) that mimics the
parts of habitat-sim 0.3's API the adapter uses: configurations, an agent with sensors, ``step`` /
``act`` with a move filter, ``PathFinder.try_step(_no_sliding)`` / ``find_path`` / ``is_navigable`` in an
open room whose wall is the plane x = 1, ``add_sensor`` and the sensor bookkeeping habitat-lab's
InstanceImageGoalSensor removes. They check the adapter's logic, not habitat-sim itself.

The tests marked ``habitat`` at the end use the real habitat-sim and are skipped where it is absent
(see docs/habitat.md for running them by hand).
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
import types
from dataclasses import replace

import numpy as np
import pytest

from steps.agents import OracleAgent
from steps.datasets.iin import Episode, Goal, ImageGoal, ViewPoint
from steps.geometry import quat_from_yaw, quat_to_matrix, yaw_from_quat
from steps import config as cfg
from steps.sim.interface import Action
from steps.sim.params import simulator_params
from steps.navigation.runner import run_episode

HAS_HABITAT = importlib.util.find_spec("habitat_sim") is not None
WALL_X = 1.0  # the fake room: navigable where x <= 1 (and |x|, |z| <= 5)


# ----------------------------------------------------------------------------- the fake module

class _Attrs:
    def __init__(self, **kwargs):
        self.__dict__.update(kwargs)


def _navigable(p) -> bool:
    return -5.0 <= p[0] <= WALL_X and -5.0 <= p[2] <= 5.0


class FakePathFinder:
    is_loaded = True

    def __init__(self):
        self.find_path_calls = 0

    def try_step_no_sliding(self, start, end):
        start, end = np.asarray(start, np.float64), np.asarray(end, np.float64)
        if _navigable(end):
            return end.astype(np.float32)
        # Stop where the segment crosses the wall (as Detour's moveAlongSurface without sliding).
        t = (WALL_X - start[0]) / (end[0] - start[0]) if end[0] != start[0] else 0.0
        return (start + max(0.0, min(1.0, t)) * (end - start)).astype(np.float32)

    def try_step(self, start, end):
        end = np.asarray(end, np.float64).copy()
        end[0] = min(end[0], WALL_X)
        return end.astype(np.float32)

    def is_navigable(self, p):
        return _navigable(p)

    def find_path(self, path):
        self.find_path_calls += 1
        ends = np.asarray(path.requested_ends, np.float64)
        path.geodesic_distance = float(np.linalg.norm(ends - np.asarray(path.requested_start, np.float64), axis=1).min())
        return True


class FakeSensor:
    def __init__(self, spec, agent):
        self.spec, self.agent, self.drawn_pose = spec, agent, None

    def draw_observation(self):
        self.drawn_pose = self.agent.sensor_pose(self.spec.uuid)

    def get_observation(self):
        h, w = self.spec.resolution
        return np.full((h, w, 4), 200, np.uint8)


class FakeAgent:
    def __init__(self, config):
        self.agent_config = config
        self.scene_node = object()
        self.position = np.zeros(3)
        self.rotation = np.array([0.0, 0.0, 0.0, 1.0])
        self._sensors = {}
        self._fixed_sensor_poses = {}

    def sensor_pose(self, uuid):
        if uuid in self._fixed_sensor_poses:
            return self._fixed_sensor_poses[uuid]
        spec = next(s for s in self.agent_config.sensor_specifications if s.uuid == uuid)
        offset = quat_to_matrix(self.rotation) @ np.asarray(spec.position, np.float64)
        return _Attrs(position=self.position + offset, rotation=self.rotation.copy())

    def get_state(self):
        return _Attrs(position=self.position.copy(), rotation=self.rotation.copy(),
                      sensor_states={u: self.sensor_pose(u) for u in self._sensors})

    def set_state(self, state, reset_sensors=True, infer_sensor_states=True):
        self.position = np.asarray(state.position, np.float64).copy()
        self.rotation = np.asarray(state.rotation, np.float64).copy()
        self._fixed_sensor_poses = {} if infer_sensor_states else {
            u: _Attrs(position=np.asarray(p.position, np.float64), rotation=np.asarray(p.rotation, np.float64))
            for u, p in state.sensor_states.items()}

    def act(self, name):
        amount = self.agent_config.action_space[name].actuation.amount
        yaw = yaw_from_quat(self.rotation)
        if name == "move_forward":
            target = self.position + amount * np.array([-math.sin(yaw), 0.0, -math.cos(yaw)])
            end = np.asarray(self.sim.pathfinder_filter(self.position, target), np.float64)
            collided = np.linalg.norm(end - self.position) + 1e-5 < np.linalg.norm(target - self.position)
            self.position = end
            return collided
        sign = 1.0 if name == "turn_left" else -1.0
        self.rotation = quat_from_yaw(yaw + sign * math.radians(amount))
        return False


class FakeSimulator:
    def __init__(self, cfg):
        self.config = cfg
        self.pathfinder = FakePathFinder()
        agent_cfg = cfg.agents[0]
        self.agent = FakeAgent(agent_cfg)
        self.agent.sim = self
        self._sensors = {}
        for spec in agent_cfg.sensor_specifications:
            self._sensors[spec.uuid] = self.agent._sensors[spec.uuid] = FakeSensor(spec, self.agent)
        self.previous_step_collided = False
        self.closed = False
        self.semantic_scene = _Attrs(objects=[
            _Attrs(semantic_id=7, category=_Attrs(name=lambda: "chair"),
                   aabb=_Attrs(center=lambda: [1.0, 0.5, 2.0], size=lambda: [0.5, 1.0, 0.5])),
            _Attrs(semantic_id=9, category=_Attrs(name=lambda: "sofa"),
                   aabb=_Attrs(center=np.array([0.0, 0.4, -1.0]), sizes=np.array([2.0, 0.8, 1.0]))),  # pre-0.3.3 AABB
        ])

    def pathfinder_filter(self, start, end):
        pf = self.pathfinder
        step = pf.try_step if self.config.sim_cfg.allow_sliding else pf.try_step_no_sliding
        return step(start, end)

    def get_agent(self, index):
        assert index == 0
        return self.agent

    def reset(self):
        pass

    def step(self, name):
        self.previous_step_collided = self.agent.act(name)
        return self.get_sensor_observations()

    def get_sensor_observations(self):
        out = {}
        for uuid, sensor in self.agent._sensors.items():
            h, w = sensor.spec.resolution
            kind = sensor.spec.sensor_type
            if kind == "COLOR":
                out[uuid] = np.full((h, w, 4), 100, np.uint8)
            elif kind == "DEPTH":
                out[uuid] = np.linspace(0.0, 6.0, h * w, dtype=np.float32).reshape(h, w)
            else:
                out[uuid] = np.full((h, w), 7, np.uint32)
        return out

    def add_sensor(self, spec):
        sensor = FakeSensor(spec, self.agent)
        self._sensors[spec.uuid] = self.agent._sensors[spec.uuid] = sensor
        self.agent.agent_config.sensor_specifications.append(spec)
        self.last_added = sensor

    def recompute_navmesh(self, pathfinder, settings):
        self.recomputed = settings

    def close(self):
        self.closed = True


class FakeMultiGoalShortestPath:
    def __init__(self):
        self.requested_start = None
        self.requested_ends = None
        self.geodesic_distance = math.inf


def make_fake_habitat_sim() -> dict[str, types.ModuleType]:
    hs = types.ModuleType("habitat_sim")
    hs.SimulatorConfiguration = lambda: _Attrs(scene_dataset_config_file="default")
    hs.CameraSensorSpec = lambda: _Attrs(position=[0.0, 0.0, 0.0])
    hs.SensorType = _Attrs(COLOR="COLOR", DEPTH="DEPTH", SEMANTIC="SEMANTIC")
    hs.SensorSubType = _Attrs(PINHOLE="PINHOLE")
    hs.Configuration = lambda sim_cfg, agents: _Attrs(sim_cfg=sim_cfg, agents=agents)
    hs.Simulator = FakeSimulator
    hs.MultiGoalShortestPath = FakeMultiGoalShortestPath
    hs.NavMeshSettings = lambda: _Attrs(set_defaults=lambda: None)
    agent = types.ModuleType("habitat_sim.agent")
    agent.AgentConfiguration = lambda: _Attrs()
    agent.ActionSpec = lambda name, actuation: _Attrs(name=name, actuation=actuation)
    agent.ActuationSpec = lambda amount: _Attrs(amount=amount)
    agent.AgentState = lambda position=None, rotation=None, sensor_states=None: _Attrs(
        position=position, rotation=rotation, sensor_states=sensor_states or {})
    agent.SixDOFPose = lambda position, rotation: _Attrs(position=position, rotation=rotation)
    hs.agent = agent
    deleted = []
    bindings = types.ModuleType("habitat_sim.bindings")
    bindings.SensorFactory = _Attrs(delete_subtree_sensor=lambda node, uuid: deleted.append(uuid))
    bindings.deleted = deleted
    hs.bindings = bindings
    utils = types.ModuleType("habitat_sim.utils")
    common = types.ModuleType("habitat_sim.utils.common")
    common.quat_from_coeffs = lambda c: np.asarray(c, np.float64).copy()  # numpy-quaternion stand-in
    common.quat_to_coeffs = lambda q: np.asarray(q, np.float64).copy()
    utils.common = common
    hs.utils = utils
    return {"habitat_sim": hs, "habitat_sim.agent": agent, "habitat_sim.bindings": bindings,
            "habitat_sim.utils": utils, "habitat_sim.utils.common": common}


@pytest.fixture
def fake_habitat(monkeypatch):
    modules = make_fake_habitat_sim()
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    return modules["habitat_sim"]


PARAMS = replace(simulator_params(cfg.validate({})), backend="habitat_sim")


def _episode(start=(0.0, 0.0, 0.0), yaw=0.0, view_points=((0.0, 0.0, -2.0),)) -> Episode:
    goal = Goal([0.0, 0.5, -2.5], 7, "chair_7", "chair", 1.0,
                [ViewPoint(list(v), [0, 0, 0, 1], 1.0) for v in view_points],
                [ImageGoal([0.3, 1.2, -1.0], list(quat_from_yaw(0.2)), 0.3, 0.9, 75, [512, 384])])
    return Episode("0", "hm3d_v0.2/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb", "hm3d.scene_dataset_config.json",
                   list(start), list(quat_from_yaw(yaw)), 2.0, 2.0, "chair", "7", 0, goal=goal)


# ----------------------------------------------------------------------------- adapter logic (fake module)

def test_missing_habitat_sim_names_the_install_route(monkeypatch):
    from steps.sim.habitat import HabitatSimulator

    monkeypatch.setitem(sys.modules, "habitat_sim", None)  # import habitat_sim -> ImportError
    with pytest.raises(ImportError, match=r"conda.*aihabitat"):
        HabitatSimulator(PARAMS, "scene.glb")


def test_configuration_is_the_stretch_agent_of_iin_v3(fake_habitat):
    from steps.sim.habitat import HabitatSimulator

    sim = HabitatSimulator.for_episode(replace(PARAMS, habitat=replace(PARAMS.habitat, scenes_dir="/data/scenes")), _episode())
    cfg = sim.sim.config
    assert cfg.sim_cfg.scene_id == "/data/scenes/hm3d_v0.2/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"
    assert cfg.sim_cfg.scene_dataset_config_file == "hm3d.scene_dataset_config.json"
    assert cfg.sim_cfg.allow_sliding is False and cfg.sim_cfg.enable_physics is False
    agent = cfg.agents[0]
    assert (agent.height, agent.radius) == (1.41, 0.17)
    specs = {s.uuid: s for s in agent.sensor_specifications}
    assert set(specs) == {"rgb", "depth", "semantic"}
    for s in specs.values():
        assert s.resolution == [640, 480] and s.hfov == 42.0 and s.position == [0.0, 1.31, 0.0]
        assert s.sensor_subtype == "PINHOLE"
    assert (specs["rgb"].sensor_type, specs["depth"].sensor_type, specs["semantic"].sensor_type) == ("COLOR", "DEPTH", "SEMANTIC")
    amounts = {k: v.actuation.amount for k, v in agent.action_space.items()}
    assert amounts == {"move_forward": 0.25, "turn_left": 30.0, "turn_right": 30.0}
    assert not hasattr(sim.sim, "recomputed")
    sim.close()
    assert sim.sim is None


def test_navmesh_is_recomputed_for_the_agent_on_request(fake_habitat):
    from steps.sim.habitat import HabitatSimulator

    sim = HabitatSimulator(replace(PARAMS, habitat=replace(PARAMS.habitat, recompute_navmesh=True)), "s.glb")
    assert (sim.sim.recomputed.agent_radius, sim.sim.recomputed.agent_height) == (0.17, 1.41)


def test_reset_observation_and_goal_image(fake_habitat):
    from steps.sim.habitat import GOAL_SENSOR_UUID, HabitatSimulator

    sim = HabitatSimulator(PARAMS, "s.glb")
    e = _episode(start=(0.5, 0.1, 0.2), yaw=1.0)
    obs = sim.reset(e)
    np.testing.assert_allclose(obs.state.position, [0.5, 0.1, 0.2], atol=1e-6)
    assert yaw_from_quat(obs.state.rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(obs.camera_pose[:3, 3], [0.5, 1.41, 0.2], atol=1e-6)
    assert obs.rgb.shape == (640, 480, 3) and obs.rgb.dtype == np.uint8
    assert obs.depth.dtype == np.float32 and obs.depth.min() == 0.5 and obs.depth.max() == 5.0  # clipped
    assert obs.semantic.dtype == np.int32 and (obs.semantic == 7).all()
    # The goal image: a temporary camera at the goal's absolute pose, then removed again.
    assert obs.goal_image.shape == (512, 384, 3) and obs.goal_image.dtype == np.uint8
    drawn = sim.sim.last_added.drawn_pose
    np.testing.assert_allclose(drawn.position, e.image_goal.position)
    np.testing.assert_allclose(drawn.rotation, e.image_goal.rotation)
    assert sim.sim.last_added.spec.resolution == [512, 384] and sim.sim.last_added.spec.hfov == 75
    assert GOAL_SENSOR_UUID not in sim.sim._sensors and GOAL_SENSOR_UUID not in sim.sim.agent._sensors
    assert [s.uuid for s in sim.sim.agent.agent_config.sensor_specifications] == ["rgb", "depth", "semantic"]
    assert fake_habitat.bindings.deleted == [GOAL_SENSOR_UUID]
    # The agent's own cameras are where they were.
    np.testing.assert_allclose(sim.observe().camera_pose, obs.camera_pose)


def test_steps_turns_and_collisions(fake_habitat):
    from steps.sim.habitat import HabitatSimulator

    sim = HabitatSimulator(PARAMS, "s.glb")
    sim.reset(_episode(start=(0.0, 0.0, 0.0), yaw=0.0))
    obs = sim.step(Action.MOVE_FORWARD)
    np.testing.assert_allclose(obs.state.position, [0, 0, -0.25], atol=1e-6)
    assert not obs.collided and obs.step == 1
    obs = sim.step("turn_right")
    assert yaw_from_quat(obs.state.rotation) == pytest.approx(-math.radians(30))
    for _ in range(2):
        obs = sim.step(Action.TURN_RIGHT, render=False)  # facing +x now, towards the wall
    assert obs.rgb is None
    positions = []
    for _ in range(6):
        predicted, predicted_collision = sim.try_action(sim.agent_state(), Action.MOVE_FORWARD)
        obs = sim.step(Action.MOVE_FORWARD)
        np.testing.assert_allclose(obs.state.position, predicted.position, atol=1e-6)
        assert obs.collided == predicted_collision
        positions.append(obs.state.position[0])
    assert positions[:4] == pytest.approx([0.25, 0.5, 0.75, 1.0], abs=1e-6)
    assert obs.collided and positions[-1] == pytest.approx(WALL_X)
    before = obs.state.position
    obs = sim.step(Action.STOP)
    assert np.array_equal(obs.state.position, before) and not obs.collided


def test_geodesics_are_cached_per_goal_set(fake_habitat):
    from steps.sim.habitat import HabitatSimulator

    sim = HabitatSimulator(PARAMS, "s.glb")
    goals = np.array([[0.0, 0.0, -2.0], [3.0, 0.0, 0.0]])
    assert sim.geodesic_distance(np.zeros(3), goals) == pytest.approx(2.0)
    assert sim.geodesic_distance(np.array([0.0, 0.0, -1.5]), goals) == pytest.approx(0.5)
    assert len(sim._paths) == 1 and sim.sim.pathfinder.find_path_calls == 2
    assert sim.is_navigable(np.zeros(3)) and not sim.is_navigable(np.array([2.0, 0.0, 0.0]))


def test_semantic_objects_handle_both_aabb_styles(fake_habitat):
    from steps.sim.habitat import HabitatSimulator

    objects = HabitatSimulator(PARAMS, "s.glb").semantic_objects()
    assert objects[7].category == "chair" and objects[9].category == "sofa"
    np.testing.assert_allclose(objects[7].center, [1.0, 0.5, 2.0])
    np.testing.assert_allclose(objects[9].size, [2.0, 0.8, 1.0])


def test_the_oracle_runs_on_the_habitat_backend(fake_habitat):
    from steps.sim.habitat import HabitatSimulator

    sim = HabitatSimulator(PARAMS, "s.glb")
    e = _episode(start=(-1.0, 0.0, 1.0), yaw=2.0, view_points=((0.8, 0.0, -2.0), (0.9, 0.0, -2.0)))
    result = run_episode(sim, OracleAgent(sim), e)
    assert result.metrics.success == 1.0 and result.metrics.spl > 0.85


def test_factory_picks_the_backend(fake_habitat):
    from steps.sim.factory import open_simulator
    from steps.sim.habitat import HabitatSimulator

    sim = open_simulator(PARAMS, _episode(), "/scenes")
    assert isinstance(sim, HabitatSimulator) and sim.scene_path.startswith("/scenes/hm3d_v0.2/")


# ----------------------------------------------------------------------------- the real habitat-sim

habitat = pytest.mark.skipif(not HAS_HABITAT, reason="habitat-sim is not installed")
TEST_SCENE = os.environ.get("HABITAT_TEST_SCENE", "data/scene_datasets/habitat-test-scenes/skokloster-castle.glb")


@pytest.fixture
def real_sim():
    from steps.sim.habitat import HabitatSimulator

    if not os.path.exists(TEST_SCENE):
        pytest.skip(f"habitat test scene {TEST_SCENE} is missing (set HABITAT_TEST_SCENE)")
    sim = HabitatSimulator(replace(PARAMS, habitat=replace(PARAMS.habitat, recompute_navmesh=True)), TEST_SCENE, None)
    yield sim
    sim.close()


def _real_episode(sim) -> Episode:
    start = np.array(sim.sim.pathfinder.get_random_navigable_point())
    goal = np.array(sim.sim.pathfinder.get_random_navigable_point())
    e = _episode(start=tuple(start), yaw=0.3, view_points=(tuple(goal),))
    e.goal.image_goals[0].position = list(start + [0.0, 1.2, 0.0])
    return e


@habitat
def test_real_actions_move_and_turn_as_configured(real_sim):
    obs = real_sim.reset(_real_episode(real_sim))
    assert obs.rgb.shape == (640, 480, 3) and obs.depth.shape == (640, 480) and obs.semantic.shape == (640, 480)
    yaw = yaw_from_quat(obs.state.rotation)
    turned = real_sim.step(Action.TURN_LEFT)
    assert math.remainder(yaw_from_quat(turned.state.rotation) - yaw - math.radians(30), 2 * math.pi) == pytest.approx(0, abs=1e-4)
    for _ in range(20):
        before = real_sim.agent_state()
        predicted, predicted_collision = real_sim.try_action(before, Action.MOVE_FORWARD)
        obs = real_sim.step(Action.MOVE_FORWARD)
        np.testing.assert_allclose(obs.state.position, predicted.position, atol=1e-4)
        assert obs.collided == predicted_collision
        if not obs.collided:
            assert np.linalg.norm((obs.state.position - before.position)[[0, 2]]) == pytest.approx(0.25, abs=1e-3)


@habitat
def test_real_goal_image_and_geodesics(real_sim):
    e = _real_episode(real_sim)
    obs = real_sim.reset(e)
    assert obs.goal_image.shape == (512, 384, 3)
    assert "instance_imagegoal_sensor" not in real_sim.sim._sensors
    goals = np.array([v.position for v in e.goal.view_points])
    d = real_sim.geodesic_distance(obs.state.position, goals)
    assert d == math.inf or d >= np.linalg.norm(goals[0] - obs.state.position) - 1e-3  # never below Euclidean


@habitat
def test_real_oracle_reaches_the_goal(real_sim):
    # Random start and goal can fall on different islands of the navmesh: draw until a pair is
    # connected (a scene where 20 draws never connect is a failure of its own).
    for _ in range(20):
        e = _real_episode(real_sim)
        real_sim.reset(e, render=False)
        d0 = real_sim.geodesic_distance(np.array(e.start_position), np.array([v.position for v in e.goal.view_points]))
        if math.isfinite(d0):
            break
    assert math.isfinite(d0), "20 random start/goal pairs of the test scene were never connected"
    assert run_episode(real_sim, OracleAgent(real_sim), e).metrics.success == 1.0


def test_a_wider_depth_camera_is_aligned_to_the_rgb_camera(fake_habitat):
    """IIN v3's depth camera (HFOV 58 against RGB 42): its spec gets its own HFOV, and the observation's
    depth is the raw depth resampled onto the RGB camera (steps.sim.habitat.align_depth)."""
    from steps.sim.habitat import HabitatSimulator, align_depth

    wide = replace(PARAMS, sensor=replace(PARAMS.sensor, depth_hfov=58.0))
    sim = HabitatSimulator(wide, "s.glb")
    specs = {s.uuid: s for s in sim.sim.config.agents[0].sensor_specifications}
    assert (specs["rgb"].hfov, specs["depth"].hfov, specs["semantic"].hfov) == (42.0, 58.0, 42.0)
    plain = HabitatSimulator(PARAMS, "s.glb").reset(_episode())  # the fake renders the same raw depth
    obs = sim.reset(_episode())
    np.testing.assert_array_equal(obs.depth, align_depth(plain.depth, 58.0, 42.0))
    assert obs.depth.shape == (640, 480) and not np.array_equal(obs.depth, plain.depth)

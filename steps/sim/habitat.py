"""The habitat-sim backend: the simulator interface on ``habitat_sim.Simulator`` with HM3D scenes.

Built against habitat-sim 0.3.x's documented Python API (the stable pair is habitat-sim 0.3.3 with
habitat-lab 0.3.3); habitat-sim is imported lazily, only when this backend is opened, and is not on
PyPI: install it with conda (see docs/habitat.md for the whole procedure).

Mirrors habitat-lab's IIN v3 task on the Stretch embodiment:
- one agent (cylinder ``agent_height`` x ``agent_radius``) with RGB, depth and semantic pinhole
  cameras at ``sensor_height``, ``sensor.width`` x ``sensor.height``, ``sensor.hfov``; actions
  ``move_forward`` / ``turn_left`` / ``turn_right`` with the configured amounts; ``allow_sliding``.
- depth clipped to ``[min_depth, max_depth]`` as habitat-lab's ``HabitatSimDepthSensor``.
- geodesics from the navmesh's ``PathFinder`` (``MultiGoalShortestPath`` to all view points, cached
  per goal set as habitat-lab caches it per episode).
- goal images rendered by a temporary camera added at the goal's absolute pose and removed again,
  as habitat-lab's ``InstanceImageGoalSensor`` does.
- ``try_action`` predicts a step with ``pathfinder.try_step_no_sliding`` / ``try_step`` (the move
  filter habitat-sim installs for ``allow_sliding`` false / true) and habitat-sim's collision rule
  (moved less than asked, by more than 1e-5 m).
"""

from __future__ import annotations

import importlib
import math
import os
from types import ModuleType

import numpy as np

from ..datasets.iin import Episode, ImageGoal
from ..geometry import pose_matrix, quat_from_yaw, yaw_from_quat
from .interface import Action, AgentState, Observation, SemanticObject, SimulatorParams, heading_vector

INSTALL_HINT = (
    "the habitat_sim backend needs habitat-sim, which is not on PyPI: install it with conda, "
    "`conda install -c conda-forge -c aihabitat habitat-sim=0.3.3 withbullet headless` (Python 3.9 builds), "
    "or build v0.3.3 from source for this Python (docs/habitat.md); or set simulator.backend: builtin"
)
RGB_UUID, DEPTH_UUID, SEMANTIC_UUID = "rgb", "depth", "semantic"
GOAL_SENSOR_UUID = "instance_imagegoal_sensor"  # habitat-lab's f"{cls_uuid}_sensor"
COLLISION_EPS = 1e-5  # metres, habitat-sim's ObjectControls tolerance


def import_habitat_sim() -> ModuleType:
    """The ``habitat_sim`` module, or an ImportError that says how to install it."""
    try:
        return importlib.import_module("habitat_sim")
    except ImportError as error:
        raise ImportError(f"{INSTALL_HINT} ({error})") from error


def _quat_utils():
    common = importlib.import_module("habitat_sim.utils.common")
    return common.quat_from_coeffs, common.quat_to_coeffs


def make_configuration(hs: ModuleType, params: SimulatorParams, scene_path: str, scene_dataset_config: str | None):
    """``habitat_sim.Configuration`` for one scene, the Stretch agent and its three cameras."""
    sim_cfg = hs.SimulatorConfiguration()
    sim_cfg.scene_id = scene_path
    if scene_dataset_config:
        sim_cfg.scene_dataset_config_file = scene_dataset_config
    sim_cfg.allow_sliding = params.allow_sliding
    sim_cfg.gpu_device_id = params.habitat.gpu_device_id
    sim_cfg.random_seed = 0
    sim_cfg.enable_physics = False
    s = params.sensor
    specs = []
    for uuid, kind in ((RGB_UUID, "COLOR"), (DEPTH_UUID, "DEPTH"), (SEMANTIC_UUID, "SEMANTIC")):
        spec = hs.CameraSensorSpec()
        spec.uuid = uuid
        spec.sensor_type = getattr(hs.SensorType, kind)
        spec.sensor_subtype = hs.SensorSubType.PINHOLE
        spec.resolution = [s.height, s.width]  # habitat: [H, W]
        spec.position = [0.0, params.sensor_height, 0.0]
        # The depth camera may have its own HFOV (IIN v3: 58 deg against RGB 42); it shares the RGB
        # camera's position, orientation and resolution, and its image is resampled onto the RGB camera
        # (align_depth) in observations(), so every stage sees aligned RGB-D.
        spec.hfov = s.depth_hfov if kind == "DEPTH" and s.depth_hfov is not None else s.hfov
        specs.append(spec)
    agent_cfg = hs.agent.AgentConfiguration()
    agent_cfg.height = params.agent_height
    agent_cfg.radius = params.agent_radius
    agent_cfg.sensor_specifications = specs
    agent_cfg.action_space = {
        name: hs.agent.ActionSpec(name, hs.agent.ActuationSpec(amount=amount))
        for name, amount in (("move_forward", params.forward_step), ("turn_left", params.turn_angle),
                             ("turn_right", params.turn_angle))
    }
    return hs.Configuration(sim_cfg, [agent_cfg])


def align_depth(depth: np.ndarray, depth_hfov: float, rgb_hfov: float) -> np.ndarray:
    """Planar depth [H, W] of a pinhole camera with HFOV ``depth_hfov`` -> the same image as seen by the
    RGB camera (HFOV ``rgb_hfov``) at the same pose and resolution (square pixels, centred principal
    points): each RGB pixel centre's ray is looked up in the depth image, nearest pixel (no blending
    across depth edges). Planar depth (camera z) is the same for both cameras, so values are copied.
    RGB pixels outside the depth camera's view (only when it is the narrower one) get 0 (invalid)."""
    h, w = depth.shape
    f_rgb = 0.5 * w / math.tan(math.radians(rgb_hfov) / 2)
    f_depth = 0.5 * w / math.tan(math.radians(depth_hfov) / 2)
    scale = f_depth / f_rgb
    cols = np.floor((np.arange(w) + 0.5 - 0.5 * w) * scale + 0.5 * w).astype(np.int64)  # depth pixel holding the ray
    rows = np.floor((np.arange(h) + 0.5 - 0.5 * h) * scale + 0.5 * h).astype(np.int64)
    inside = (rows[:, None] >= 0) & (rows[:, None] < h) & (cols[None, :] >= 0) & (cols[None, :] < w)
    out = depth[np.clip(rows, 0, h - 1)[:, None], np.clip(cols, 0, w - 1)[None, :]]
    return np.where(inside, out, 0.0).astype(depth.dtype)


def _aabb(aabb) -> tuple[np.ndarray, np.ndarray]:
    """(centre, size) of an AABB: habitat-sim >= 0.3.3 returns a magnum Range3D, older ones an object."""
    center = aabb.center() if callable(getattr(aabb, "center", None)) else aabb.center
    size = aabb.size() if callable(getattr(aabb, "size", None)) else aabb.sizes
    return np.array(center, np.float64), np.array(size, np.float64)


class HabitatSimulator:
    """``HabitatSimulator(params, scene_path, scene_dataset_config)``; see :meth:`for_episode`."""

    def __init__(self, params: SimulatorParams, scene_path: str, scene_dataset_config: str | None = None):
        self._hs = import_habitat_sim()
        self._quat_from_coeffs, self._quat_to_coeffs = _quat_utils()
        self.params = params
        self.scene_path = scene_path
        self.sim = self._hs.Simulator(make_configuration(self._hs, params, scene_path, scene_dataset_config))
        if params.habitat.recompute_navmesh or not self.sim.pathfinder.is_loaded:
            settings = self._hs.NavMeshSettings()
            settings.set_defaults()
            settings.agent_radius = params.agent_radius
            settings.agent_height = params.agent_height
            self.sim.recompute_navmesh(self.sim.pathfinder, settings)
        self._paths: dict[bytes, object] = {}  # MultiGoalShortestPath per goal set
        self._steps = 0
        self._goal_image: np.ndarray | None = None

    @classmethod
    def for_episode(cls, params: SimulatorParams, episode: Episode, scenes_dir: str | os.PathLike | None = None) -> "HabitatSimulator":
        """The episode's scene: ``scene_id`` under ``scenes_dir`` (default ``simulator.habitat.scenes_dir``)."""
        root = os.fspath(scenes_dir) if scenes_dir is not None else params.habitat.scenes_dir
        scene = episode.scene_id if os.path.isabs(episode.scene_id) else os.path.join(root, episode.scene_id)
        dataset_config = params.habitat.scene_dataset_config or episode.scene_dataset_config
        return cls(params, scene, dataset_config)

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    def __enter__(self) -> "HabitatSimulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- state ---------------------------------------------------------------------------------------
    def _agent(self):
        return self.sim.get_agent(0)

    def agent_state(self) -> AgentState:
        state = self._agent().get_state()
        return AgentState(np.array(state.position, np.float64), np.array(self._quat_to_coeffs(state.rotation), np.float64))

    def set_agent_state(self, state: AgentState) -> None:
        new = self._hs.agent.AgentState()
        new.position = np.asarray(state.position, np.float32)
        new.rotation = self._quat_from_coeffs(np.asarray(state.rotation, np.float64))
        self._agent().set_state(new, reset_sensors=True)

    # -- episode -----------------------------------------------------------------------------------------
    def reset(self, episode: Episode, render: bool = True) -> Observation:
        self.sim.reset()
        self.set_agent_state(AgentState(np.asarray(episode.start_position, np.float64),
                                        np.asarray(episode.start_rotation, np.float64)))
        self._steps = 0
        self._goal_image = self.render_goal_image(episode.image_goal) if render and episode.goal is not None else None
        return self._observation(self.sim.get_sensor_observations() if render else None, False)

    def step(self, action: Action | int | str, render: bool = True) -> Observation:
        action = Action.parse(action)
        self._steps += 1
        if action == Action.STOP:  # habitat-lab's StopAction only flags the task
            return self._observation(self.sim.get_sensor_observations() if render else None, False)
        if render:
            raw = self.sim.step(action.label)
            return self._observation(raw, bool(self.sim.previous_step_collided))
        collided = bool(self._agent().act(action.label))
        return self._observation(None, collided)

    def observe(self, render: bool = True) -> Observation:
        return self._observation(self.sim.get_sensor_observations() if render else None, False)

    def try_action(self, state: AgentState, action: Action | int | str) -> tuple[AgentState, bool]:
        action = Action.parse(action)
        position = np.array(state.position, np.float64)
        yaw = yaw_from_quat(np.asarray(state.rotation, np.float64))
        if action == Action.STOP:
            return AgentState(position, quat_from_yaw(yaw)), False
        if action in (Action.TURN_LEFT, Action.TURN_RIGHT):
            sign = 1.0 if action == Action.TURN_LEFT else -1.0
            return AgentState(position, quat_from_yaw(yaw + sign * math.radians(self.params.turn_angle))), False
        target = position + heading_vector(yaw) * self.params.forward_step
        pf = self.sim.pathfinder
        step = pf.try_step if self.params.allow_sliding else pf.try_step_no_sliding
        end = np.array(step(position.astype(np.float32), target.astype(np.float32)), np.float64)
        moved_before = float(np.linalg.norm(target - position))
        moved_after = float(np.linalg.norm(end - position))
        return AgentState(end, quat_from_yaw(yaw)), moved_after + COLLISION_EPS < moved_before

    # -- geodesics ---------------------------------------------------------------------------------------
    def geodesic_distance(self, start: np.ndarray, goals: np.ndarray) -> float:
        goals = np.ascontiguousarray(np.atleast_2d(goals), np.float32)
        key = goals.tobytes()
        path = self._paths.get(key)
        if path is None:
            path = self._hs.MultiGoalShortestPath()
            path.requested_ends = goals
            self._paths[key] = path
        path.requested_start = np.asarray(start, np.float32)
        self.sim.pathfinder.find_path(path)
        return float(path.geodesic_distance)

    def is_navigable(self, position: np.ndarray) -> bool:
        return bool(self.sim.pathfinder.is_navigable(np.asarray(position, np.float32)))

    # -- semantics ---------------------------------------------------------------------------------------
    def semantic_objects(self) -> dict[int, SemanticObject]:
        """The scene's annotated objects by semantic id (HM3D's .semantic.txt through the scene dataset)."""
        out = {}
        for obj in self.sim.semantic_scene.objects:
            if obj is None:
                continue
            center, size = _aabb(obj.aabb)
            out[int(obj.semantic_id)] = SemanticObject(int(obj.semantic_id), obj.category.name(), center, size)
        return out

    # -- sensors -------------------------------------------------------------------------------------------
    def render_goal_image(self, image_goal: ImageGoal) -> np.ndarray:
        """A temporary camera at the goal's absolute pose renders the image, then goes (InstanceImageGoalSensor)."""
        hs = self._hs
        spec = hs.CameraSensorSpec()
        spec.uuid = GOAL_SENSOR_UUID
        spec.sensor_type = hs.SensorType.COLOR
        spec.resolution = list(image_goal.image_dimensions)  # [H, W]
        spec.hfov = image_goal.hfov
        spec.sensor_subtype = hs.SensorSubType.PINHOLE
        self.sim.add_sensor(spec)
        agent = self._agent()
        try:
            state = agent.get_state()
            agent.set_state(
                hs.agent.AgentState(
                    position=state.position, rotation=state.rotation,
                    sensor_states={**state.sensor_states, GOAL_SENSOR_UUID: hs.agent.SixDOFPose(
                        position=np.array(image_goal.position),
                        rotation=self._quat_from_coeffs(np.array(image_goal.rotation)))},
                ),
                infer_sensor_states=False,
            )
            sensor = self.sim._sensors[GOAL_SENSOR_UUID]
            sensor.draw_observation()
            image = np.array(sensor.get_observation()[:, :, :3], np.uint8)
        finally:
            self._remove_goal_sensor(agent)
        return image

    def _remove_goal_sensor(self, agent) -> None:
        del self.sim._sensors[GOAL_SENSOR_UUID]
        bindings = importlib.import_module("habitat_sim.bindings")  # habitat-lab: `from habitat_sim import bindings`
        bindings.SensorFactory.delete_subtree_sensor(agent.scene_node, GOAL_SENSOR_UUID)
        del agent._sensors[GOAL_SENSOR_UUID]
        agent.agent_config.sensor_specifications = [
            s for s in agent.agent_config.sensor_specifications if s.uuid != GOAL_SENSOR_UUID
        ]

    def _observation(self, raw: dict | None, collided: bool) -> Observation:
        state = self.agent_state()
        sensor_state = self._agent().get_state().sensor_states[RGB_UUID]
        c2w = pose_matrix(np.array(sensor_state.position, np.float64), np.array(self._quat_to_coeffs(sensor_state.rotation)))
        rgb = depth = semantic = None
        if raw is not None:
            s = self.params.sensor
            rgb = np.ascontiguousarray(np.asarray(raw[RGB_UUID])[..., :3], np.uint8)
            depth = np.clip(np.asarray(raw[DEPTH_UUID], np.float32).reshape(s.height, s.width), s.min_depth, s.max_depth)
            if s.depth_hfov is not None and s.depth_hfov != s.hfov:
                depth = align_depth(depth, s.depth_hfov, s.hfov)
            semantic = np.asarray(raw[SEMANTIC_UUID]).astype(np.int32)
        return Observation(rgb, depth, semantic, c2w, state, collided, self._steps, self._goal_image)

"""The one simulator interface every later stage talks to, whichever backend runs the world.

Backends (selected by ``simulator.backend``):
- ``builtin``: the embedded default on the synthetic world (:mod:`steps.sim.builtin`): the
  NavGrid is the collision model and the geodesic metric, the OpenGL mesh renderer the camera.
- ``habitat_sim``: the same interface on ``habitat_sim.Simulator`` with HM3D
  (:mod:`steps.sim.habitat`), imported lazily.

Conventions are habitat's and are described once in :mod:`steps.geometry`: metres, +y up, the
agent and the camera look along -z at yaw 0, ``turn_left`` increases yaw, quaternions ``[x, y, z, w]``.
An *agent state* is the floor position of the agent's centre and its yaw-only rotation; the camera
sits ``sensor_height`` above it with the same rotation.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..datasets.iin import Episode, ImageGoal


class Action(enum.IntEnum):
    """The IIN action space, numbered as habitat-sim's ``HabitatSimActions`` (stop = 0)."""

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3

    @property
    def label(self) -> str:
        """habitat's action name (``"move_forward"``), used in tables and habitat-sim's action space."""
        return self.name.lower()

    @classmethod
    def parse(cls, value: "Action | int | str") -> "Action":
        """An Action from itself, its number or its name (``"turn_left"`` or ``"TURN_LEFT"``)."""
        if isinstance(value, Action):
            return value
        if isinstance(value, str):
            try:
                return cls[value.upper()]
            except KeyError:
                raise ValueError(f"unknown action {value!r}; actions are {[a.label for a in cls]}") from None
        return cls(int(value))


ACTIONS: tuple[Action, ...] = tuple(Action)  # the whole action space, in habitat's order


@dataclass(frozen=True)
class SensorParams:
    """The agent's RGB-D(-semantic) camera; IIN v3's Stretch camera by default."""

    width: int  # px (portrait: 480 wide ...)
    height: int  # px (... by 640 tall)
    hfov: float  # degrees, horizontal field of view
    min_depth: float  # metres; depth is clipped to [min_depth, max_depth] as habitat-lab does
    max_depth: float  # metres
    # degrees, habitat_sim only: the depth camera's own HFOV (IIN v3: 58), resampled onto the RGB camera;
    # None (the key absent) = hfov. The one parameter with a default here: the schema gives it none, so
    # that the embedded default's job configs, which never hold it, stay unchanged.
    depth_hfov: float | None = None


@dataclass(frozen=True)
class HabitatParams:
    """Where the habitat-sim backend finds HM3D (ignored by the built-in backend)."""

    scenes_dir: str  # an episode's scene_id is relative to this
    scene_dataset_config: str  # path of the *.scene_dataset_config.json; "" = the episode's own
    gpu_device_id: int  # CUDA/EGL device that renders
    recompute_navmesh: bool  # rebuild the navmesh for the agent's radius and height at load


@dataclass(frozen=True)
class SimulatorParams:
    """Hyper-parameters of the task's simulator (``simulator:`` and ``agent:`` config sections)."""

    backend: str  # "builtin" | "habitat_sim"
    turn_angle: float  # degrees per turn_left / turn_right (IIN benchmark; the paper's text says 25)
    forward_step: float  # metres per move_forward
    allow_sliding: bool  # habitat's allow_sliding: slide along obstacles instead of stopping
    success_distance: float  # metres; success = STOP with distance_to_goal below this
    max_steps: int  # actions per episode, STOP included
    agent_radius: float  # metres, the agent's cylinder (collisions)
    agent_height: float  # metres
    sensor_height: float  # metres, camera above the floor
    collision_substep: float  # metres; built-in backend: move_forward is checked every this far
    sensor: SensorParams
    habitat: HabitatParams

    def __post_init__(self) -> None:
        if self.backend not in ("builtin", "habitat_sim"):
            raise ValueError(f"simulator.backend must be 'builtin' or 'habitat_sim', got {self.backend!r}")
        if self.forward_step <= 0 or self.turn_angle <= 0 or self.collision_substep <= 0:
            raise ValueError("simulator.forward_step, turn_angle and collision_substep must be positive")
        if not 0 < self.sensor.min_depth < self.sensor.max_depth:
            raise ValueError("simulator.sensor needs 0 < min_depth < max_depth")


@dataclass
class AgentState:
    """Where the agent stands: floor position of its centre and yaw-only orientation."""

    position: np.ndarray  # float64 [3], metres (y = floor height)
    rotation: np.ndarray  # float64 [4], quaternion [x, y, z, w]

    def copy(self) -> "AgentState":
        return AgentState(np.array(self.position, np.float64), np.array(self.rotation, np.float64))


@dataclass
class Observation:
    """What the agent perceives after a reset or a step.

    Image fields are ``None`` when the step was taken with ``render=False`` (agents that only need
    poses, such as the oracle). ``goal_image`` is the episode's goal image on every observation (as
    habitat-lab's ``instance_imagegoal`` sensor), rendered once per reset.
    """

    rgb: np.ndarray | None  # uint8 [H, W, 3]
    depth: np.ndarray | None  # float32 [H, W], planar camera z in metres, clipped to [min_depth, max_depth]
    semantic: np.ndarray | None  # int32 [H, W], instance ids (the goals' object_id; 0 = none)
    camera_pose: np.ndarray  # float64 [4, 4], camera-to-world, habitat camera (looks along -z)
    state: AgentState  # the agent's pose
    collided: bool  # whether the action that led here was blocked (False after reset)
    step: int  # actions taken so far in the episode
    goal_image: np.ndarray | None = None  # uint8 [h, w, 3], the episode's goal image


@dataclass
class SemanticObject:
    """An annotated object of the scene (its semantic-camera id is the goals' ``object_id``)."""

    object_id: int
    category: str  # the annotation's category (synthetic world: the furniture family)
    center: np.ndarray  # float64 [3], metres, AABB centre
    size: np.ndarray  # float64 [3], metres, AABB extent


@runtime_checkable
class Simulator(Protocol):
    """One scene of the world, stepped with the IIN action space."""

    params: SimulatorParams

    def reset(self, episode: Episode, render: bool = True) -> Observation:
        """Place the agent at the episode's start pose and observe (also renders the goal image)."""

    def step(self, action: Action | int | str, render: bool = True) -> Observation:
        """Apply one action (STOP leaves the pose as it is) and observe."""

    def observe(self, render: bool = True) -> Observation:
        """Observe from the current pose without acting."""

    def agent_state(self) -> AgentState:
        """The agent's current pose (a copy)."""

    def set_agent_state(self, state: AgentState) -> None:
        """Teleport the agent (no collision check); the next observation is from there."""

    def try_action(self, state: AgentState, action: Action | int | str) -> tuple[AgentState, bool]:
        """Where ``action`` would take an agent at ``state``, and whether it would collide; changes nothing."""

    def render_goal_image(self, image_goal: ImageGoal) -> np.ndarray:
        """uint8 [h, w, 3] image from the goal's absolute camera pose, HFOV and size ([h, w])."""

    def geodesic_distance(self, start: np.ndarray, goals: np.ndarray) -> float:
        """Geodesic metres from ``start`` [3] to the nearest of ``goals`` [K, 3]; inf if unreachable."""

    def is_navigable(self, position: np.ndarray) -> bool:
        """Whether the agent's centre may stand at ``position`` [3]."""

    def semantic_objects(self) -> dict[int, SemanticObject]:
        """The scene's annotated objects by semantic id."""

    def close(self) -> None:
        """Release the renderer / simulator."""


@runtime_checkable
class Agent(Protocol):
    """Anything the episode runner can drive. An optional ``uses_observations`` attribute (default
    True) set to False lets the runner skip rendering."""

    def reset(self, episode: Episode, observation: Observation) -> None: ...

    def act(self, observation: Observation) -> Action | int | str: ...


def view_point_positions(episode: Episode) -> np.ndarray:
    """float64 [K, 3]: the positions of the episode goal's view points (what distance_to_goal measures to)."""
    if episode.goal is None or not episode.goal.view_points:
        raise ValueError(f"episode {episode.episode_id} of {episode.scene_name} has no goal view points")
    return np.array([v.position for v in episode.goal.view_points], np.float64)


def heading_vector(yaw: float) -> np.ndarray:
    """float64 [3]: the unit floor direction an agent at ``yaw`` looks along (yaw 0 = -z, +yaw = left)."""
    return np.array([-np.sin(yaw), 0.0, -np.cos(yaw)])

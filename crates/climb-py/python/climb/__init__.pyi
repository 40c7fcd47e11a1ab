"""Type stubs of the climb package (the native module ``climb._climb``)."""

from os import PathLike
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
LIMBS: list[str]
"""The limb slots in the order of every per-limb array: l_hand, r_hand, l_foot, r_foot. A
robot names its limbs in its climbing description (``World.limb_names``); every function taking
a limb takes either name."""

_Path = Union[str, PathLike[str]]
_F64 = npt.NDArray[np.float64]
_ArrayLike = Union[npt.NDArray[np.float64], Sequence[float], Sequence[Sequence[float]]]
_WorldLike = Union["World", "Scene", _Path]

class Error(Exception):
    """Base class of every error the workbench raises."""

class SceneError(Error):
    """A scene or trajectory that cannot be used (file, place and value in the message)."""

class ModelError(Error):
    """A URDF that cannot be loaded, or a kinematics query the model cannot answer."""

class RobotError(Error):
    """A model that is not a climbing robot, or a stance that cannot be solved."""

class WallError(Error):
    """A wall generator's arguments that make no wall."""

class PlanError(Error):
    """A planner input that cannot be used (statics, hold detection, planning)."""

class NoPlan(Error):
    """The planner found no route or no stance sequence on this wall."""

class SimError(Error):
    """The simulator cannot be built from its inputs, or the simulation blew up."""

class RenderError(Error):
    """No graphics adapter, or a frame that cannot be rendered."""

class OutputError(Error):
    """An output that cannot be encoded or written (files, video, plots)."""

class Model:
    """A robot model loaded from a URDF (immutable). Poses are 4x4 matrices, m."""

    @staticmethod
    def load(
        urdf_path: _Path, package_path: Optional[Sequence[_Path]] = None, lenient: bool = False
    ) -> Model: ...
    @property
    def name(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def link_names(self) -> list[str]: ...
    @property
    def total_mass_kg(self) -> float: ...
    @property
    def lower_rad(self) -> _F64:
        """Shape (dof,)."""
    @property
    def upper_rad(self) -> _F64:
        """Shape (dof,)."""
    @property
    def effort_nm(self) -> _F64:
        """Shape (dof,)."""
    @property
    def velocity_rad_s(self) -> _F64:
        """Shape (dof,)."""
    @property
    def warnings(self) -> list[str]: ...
    def zero_q(self) -> _F64:
        """Shape (dof,)."""
    def dof_index(self, joint: str) -> int:
        """KeyError for an unknown joint."""
    def link_poses(self, q_rad: _ArrayLike, root_pose: Optional[_ArrayLike] = None) -> _F64:
        """Shape (links, 4, 4)."""
    def link_pose(
        self, link: str, q_rad: _ArrayLike, root_pose: Optional[_ArrayLike] = None
    ) -> _F64:
        """Shape (4, 4); KeyError for an unknown link."""
    def center_of_mass(self, q_rad: _ArrayLike, root_pose: Optional[_ArrayLike] = None) -> _F64:
        """Shape (3,), m."""
    def jacobian(
        self,
        link: str,
        q_rad: _ArrayLike,
        point_in_link_m: Optional[_ArrayLike] = None,
        root_pose: Optional[_ArrayLike] = None,
    ) -> _F64:
        """Shape (6, dof): linear rows 0-2, angular rows 3-5."""
    def gravity_torques(
        self,
        q_rad: _ArrayLike,
        root_pose: Optional[_ArrayLike] = None,
        gravity_m_s2: Optional[_ArrayLike] = None,
    ) -> _F64:
        """Shape (dof,), N·m."""
    def limb_joints(self, limb_name: str) -> list[str]: ...
    def limb_ik(self, limb_name: str, target: _ArrayLike, yaw_rad: float = 0.0) -> _F64:
        """Shape (branches, limb joints): hands take a (3,) position, feet a (4, 4) pose."""
    def limb_fk(self, limb_name: str, angles_rad: _ArrayLike) -> _F64:
        """Shape (4, 4)."""

class Scene:
    """A scene as its TOML file says it (mm, degrees), editable."""

    @staticmethod
    def load(path: _Path) -> Scene: ...
    @staticmethod
    def from_toml(text: str, path: _Path = "<scene>.toml") -> Scene: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def save(self, path: _Path) -> None: ...
    def validate(self) -> World: ...
    def copy(self) -> Scene: ...
    @property
    def path(self) -> Path: ...
    name: str
    @property
    def holds(self) -> list[tuple[str, float, float]]:
        """(id, x_mm, y_mm) in wall coordinates, sorted by number."""
    @property
    def hold_kinds(self) -> dict[str, str]: ...
    def add_hold(
        self, x_mm: float, y_mm: float, id: Optional[str] = None, kind: str = "ring"
    ) -> str: ...
    def move_hold(self, id: str, x_mm: float, y_mm: float) -> None: ...
    def remove_hold(self, id: str) -> None: ...
    def get(self, key: str) -> Any: ...
    def set(self, key: str, value: Any) -> None: ...
    @staticmethod
    def perturbed_pegboard(
        base: Scene, p_move: float, max_holes: int, seed: int, urdf: Optional[_Path] = None
    ) -> Scene: ...
    @staticmethod
    def ladder(
        height_mm: float,
        row_spacing_mm: float,
        pattern: str,
        seed: int,
        urdf: _Path,
        spacing_mm: float = 70.0,
    ) -> Scene: ...
    @staticmethod
    def random_wall(
        seed: int,
        urdf: _Path,
        width_mm: float = 910.0,
        height_mm: float = 910.0,
        pitch_mm: float = 35.0,
        holds: tuple[int, int] = (30, 45),
        min_spacing_mm: float = 70.0,
        band_mm: tuple[float, float] = (300.0, 650.0),
    ) -> Scene: ...
    @staticmethod
    def from_holds(
        holds: list[Union[tuple[float, float], tuple[str, float, float]]],
        urdf: _Path,
        width_mm: float = 910.0,
        height_mm: float = 910.0,
        pitch_mm: float = 35.0,
    ) -> Scene: ...

class World:
    """A validated scene in SI units."""

    @staticmethod
    def load(path: _Path) -> World: ...
    @property
    def name(self) -> str: ...
    @property
    def scene_path(self) -> Path: ...
    @property
    def urdf_path(self) -> Path: ...
    @property
    def hold_ids(self) -> list[str]: ...
    @property
    def holds_world_m(self) -> _F64:
        """Shape (holds, 3)."""
    @property
    def holds_wall_mm(self) -> _F64:
        """Shape (holds, 2)."""
    @property
    def top_row(self) -> list[str]: ...
    @property
    def wall_size_m(self) -> tuple[float, float, float, float]:
        """(width, height, thickness, bottom) in m."""
    @property
    def dt_s(self) -> float: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def trace_rate_hz(self) -> float: ...
    @property
    def start_holds(self) -> list[tuple[str, str]]: ...
    @property
    def limb_names(self) -> list[str]:
        """The robot's names for its limbs, in LIMBS (slot) order."""
    def start_state(self) -> RobotState: ...
    def model(self) -> Model: ...
    def with_holds(self, holds: list[tuple[str, float, float]]) -> World: ...

class RobotState:
    """Root pose (4x4), joint angles (rad) and grips {limb: hold}."""

    def __init__(
        self,
        root_pose: _ArrayLike,
        q_rad: _ArrayLike,
        grips: Optional[dict[str, str]] = None,
        world: Optional[_WorldLike] = None,
    ) -> None: ...
    @property
    def root_pose(self) -> _F64: ...
    @property
    def q_rad(self) -> _F64: ...
    @property
    def grips(self) -> list[tuple[str, str]]: ...

class Trajectory:
    """A timed joint-space trajectory with grip and release events."""

    @staticmethod
    def load(path: _Path, world: Optional[_WorldLike] = None) -> Trajectory: ...
    @staticmethod
    def from_arrays(
        joints: list[str],
        t_s: _ArrayLike,
        q_rad: _ArrayLike,
        events: Optional[list[dict[str, Any]]] = None,
        interpolation: str = "cubic",
        world: Optional[_WorldLike] = None,
    ) -> Trajectory: ...
    @property
    def joints(self) -> list[str]: ...
    @property
    def t_s(self) -> _F64:
        """Shape (n,)."""
    @property
    def q_rad(self) -> _F64:
        """Shape (n, joints)."""
    @property
    def events(self) -> list[dict[str, Any]]: ...
    @property
    def end_time_s(self) -> float: ...
    def sample(self, t_s: float) -> _F64: ...
    def to_json(self) -> str: ...

class State:
    """The simulator's state after a step (SI, world frame)."""

    @property
    def t_s(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def q_rad(self) -> _F64:
        """Shape (dof,)."""
    @property
    def qd_rad_s(self) -> _F64:
        """Shape (dof,)."""
    @property
    def setpoints_rad(self) -> _F64:
        """Shape (dof,)."""
    @property
    def torques_nm(self) -> _F64:
        """Shape (dof,)."""
    @property
    def torque_fraction(self) -> _F64:
        """|applied| / available torque (<= 1), shape (dof,)."""
    @property
    def demand_fraction(self) -> _F64:
        """|commanded| / available torque before the clamp, shape (dof,)."""
    @property
    def root_pose(self) -> _F64:
        """Shape (4, 4)."""
    @property
    def root_position_m(self) -> _F64:
        """Shape (3,)."""
    @property
    def root_rpy_rad(self) -> _F64:
        """Shape (3,)."""
    @property
    def link_poses(self) -> _F64:
        """Shape (links, 4, 4)."""
    @property
    def cog_m(self) -> _F64:
        """Shape (3,)."""
    @property
    def grip_forces_n(self) -> _F64:
        """Shape (4, 3), rows in LIMBS order."""
    @property
    def limb_names(self) -> list[str]: ...
    @property
    def grips_active(self) -> npt.NDArray[np.bool_]:
        """Shape (4,)."""
    @property
    def grip_holds(self) -> list[Optional[str]]: ...
    @property
    def sensors(self) -> Optional[dict[str, _F64]]:
        """The scene's ``[sensors]`` readings, or None: encoders_rad (dof,), limb_force_n and
        limb_torque_nm (4, 3), imu_quat_wxyz (4,), imu_rate_rad_s (3,), imu_accel_m_s2 (3,)."""
    def robot_state(self) -> RobotState: ...

class Event:
    """A grip, missed grip, release, break, fall or replan."""

    @property
    def t_s(self) -> float: ...
    @property
    def kind(self) -> str: ...
    @property
    def limb(self) -> Optional[str]: ...
    @property
    def hold(self) -> Optional[str]: ...
    @property
    def detail(self) -> Optional[str]: ...
    def to_dict(self) -> dict[str, Any]: ...

class Simulator:
    """A running simulation of a world, stepped from Python."""

    def __init__(self, world: _WorldLike, start: Optional[RobotState] = None) -> None: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def time_s(self) -> float: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def limb_names(self) -> list[str]: ...
    @property
    def hold_ids(self) -> list[str]: ...
    def step(self, n: int = 1) -> State: ...
    @property
    def state(self) -> State: ...
    def set_targets(self, q_rad: _ArrayLike) -> None: ...
    def set_target(self, joint: str, q_rad: float) -> None: ...
    @property
    def targets_rad(self) -> _F64: ...
    def grip(self, limb_name: str, hold: str) -> bool: ...
    def release(self, limb_name: str) -> None: ...
    def set_load_share(self, limb_name: str, share: float) -> None: ...
    def gripping(self, limb_name: str) -> Optional[str]: ...
    def limb_point(self, limb_name: str) -> _F64: ...
    def take_events(self) -> list[Event]: ...

GRIP_KEEP: int
GRIP_GRIP: int
GRIP_RELEASE: int

class SimulatorBatch:
    """N worlds of one robot stepped together on every core (the GIL released)."""

    def __init__(
        self,
        worlds: Sequence[_WorldLike],
        starts: Optional[Sequence[Optional[RobotState]]] = None,
        threads: Optional[int] = None,
    ) -> None: ...
    def __len__(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def limits_rad(self) -> _F64: ...
    @property
    def max_speed_rad_s(self) -> _F64: ...
    @property
    def capture_radius_m(self) -> float: ...
    def hold_ids(self, i: int) -> list[str]: ...
    def holds_m(self, i: int) -> _F64: ...
    def top_row(self, i: int) -> list[str]: ...
    def step(
        self,
        targets_rad: Optional[_ArrayLike] = None,
        n: int = 1,
        grips: Optional[npt.ArrayLike] = None,
    ) -> dict[str, npt.NDArray[Any]]: ...
    def reset(
        self, indices: Optional[Sequence[int]] = None, starts: Optional[Sequence[RobotState]] = None
    ) -> None: ...
    def state(self, i: int) -> State: ...
    def events(self, i: int) -> list[Event]: ...
    def error(self, i: int) -> Optional[str]: ...
    def link_poses(self, i: int) -> npt.NDArray[np.float64]: ...

class RunResult:
    """A whole run: trace (trace.csv's columns), events and summary."""

    @property
    def trace(self) -> dict[str, npt.NDArray[Any]]: ...
    @property
    def events(self) -> list[Event]: ...
    @property
    def summary(self) -> dict[str, Any]: ...
    def __len__(self) -> int: ...
    def state(self, i: int) -> State: ...

class Plan:
    """A planned climb (plan.json)."""

    @property
    def planner(self) -> str: ...
    @property
    def route(self) -> list[str]: ...
    @property
    def stances(self) -> list[dict[str, str]]: ...
    @property
    def limb_moves(self) -> int: ...
    @property
    def start(self) -> RobotState: ...
    @property
    def trajectory(self) -> Trajectory: ...
    def to_dict(self) -> dict[str, Any]: ...
    def to_json(self) -> str: ...

class ClimbResult:
    """The result of run_climb."""

    @property
    def outcome(self) -> str:
        """done, no_plan, fell or missed_top."""
    @property
    def ok(self) -> bool: ...
    @property
    def message(self) -> Optional[str]: ...
    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def run(self) -> Optional[RunResult]: ...
    @property
    def plan(self) -> Optional[Plan]: ...
    @property
    def out_dir(self) -> Path: ...

def simulate(
    world: _WorldLike,
    start: Optional[RobotState] = None,
    trajectory: Optional[Trajectory] = None,
    duration_s: Optional[float] = None,
    trace_rate_hz: Optional[float] = None,
) -> RunResult: ...
def plan(world: _WorldLike, equilibrium: Optional[str] = None) -> Plan: ...
def statics(
    holds_m: _ArrayLike,
    phi_rad: _ArrayLike,
    mg_n: float,
    reach_m: Union[float, _ArrayLike],
    w: Optional[_ArrayLike] = None,
) -> dict[str, Any]: ...
def statics_file(path: _Path) -> dict[str, Any]: ...
def detect_holds(
    depth_mm: npt.NDArray[np.uint16],
    corners_px: _ArrayLike,
    width_mm: float = 910.0,
    height_mm: Optional[float] = None,
    method: str = "components",
    snap_pitch_mm: Optional[float] = None,
) -> list[dict[str, Any]]: ...
def render_frame(
    world: _WorldLike,
    state: Optional[Union[State, RobotState]] = None,
    width_px: Optional[int] = None,
    height_px: Optional[int] = None,
    cog: bool = False,
    forces: bool = False,
    msaa: int = 4,
    shadows: bool = True,
    backend: str = "auto",
) -> npt.NDArray[np.uint8]:
    """Shape (H, W, 3) RGB."""
def render_depth(
    world: _WorldLike, with_robot: bool = False, mirror: bool = True, backend: str = "auto"
) -> tuple[npt.NDArray[np.uint16], dict[str, Any]]:
    """Shape (H, W) mm, and the corners/intrinsics dict."""
def run_climb(
    world: _WorldLike,
    out_dir: _Path,
    trajectory: Optional[Trajectory] = None,
    duration_s: Optional[float] = None,
    no_frames: bool = False,
    no_video: bool = False,
    equilibrium: Optional[str] = None,
) -> ClimbResult: ...

"""Gymnasium environments over the workbench's simulator (``pip install climb[gym]``).

``import climb.gym`` registers:

- ``climb/Pegboard-v0``: the dissertation's pegboard (``scenes/pegboard.toml``), the robot at
  the contact planner's start stance;
- ``climb/Wall-v0``: a generated wall (``generator="perturbed_pegboard"`` or ``"random"``,
  ``wall_seed``) or any scene (``scene=``), the robot at its planned start (or the scene's own
  start holds).

Every env steps ``climb.SimulatorBatch`` (the Rust simulator, N worlds at once);
``ClimbEnv`` is its one-world case and ``ClimbVectorEnv`` (a ``gymnasium.vector.VectorEnv``)
its N-world case, both from the same code. One env step is ``control_dt_s`` of simulated time
(``round(control_dt_s / dt)`` simulator steps, the targets held meanwhile).

Actions (``Dict``): ``joints`` in [-1, 1]^dof, the change of each joint target as a fraction of
what its servo can move in one env step (no-load speed × control period), the targets clipped
to the joint limits; ``grip`` in {0, 1, 2}^4 per limb (``climb.LIMBS`` order): keep, grip the
nearest hold (engages within the capture radius), release (the limb unloads over 0.5 s, then
lets go). ``flat=True``: one ``Box`` [-1, 1]^(dof + 4), the last four read as grip (> 1/3),
release (< -1/3) or keep.

Observations (``Dict``, float32; ``flat=True``: the same flattened into one ``Box``):
``q_rad``, ``qd_rad_s``, ``targets_rad`` (dof,); ``chest_rotation`` (3, 3) world from chest and
``chest_rate_rad_s`` (3,) in the chest frame (the simulator's state, until an IMU model
exists); ``grips_active``, ``releasing`` (4,) 0/1; ``grip_forces_n`` (4, 3), world frame;
``nearest_holds_m`` (4, K, 3): the K nearest ring centres minus each limb's engagement point,
world frame, nearest first; ``cog_m`` (3,).

Reward per step: ``REWARD_HEIGHT_PER_M`` × the rise of the centre of gravity, minus
``PENALTY_FALL`` on a fall, ``PENALTY_BREAK`` per grip that broke, and ``PENALTY_TORQUE`` ×
Σ over joints of how far the step's largest torque fraction went past ``TORQUE_KNEE`` (0 at
the knee, 1 on the motor's torque-speed line); plus ``REWARD_TOP`` when a hand grips a
top-row hold. Terminated on a fall, a simulator failure or the top; truncated at
``max_episode_s``.
"""

from __future__ import annotations

import os
import pathlib

import gymnasium
import numpy as np
from gymnasium import spaces

from . import LIMBS, NoPlan, RobotState, Scene, World, plan, render_frame
from ._climb import GRIP_GRIP, GRIP_KEEP, GRIP_RELEASE, SimulatorBatch

__all__ = [
    "ClimbEnv",
    "ClimbVectorEnv",
    "WallEnv",
    "WallVectorEnv",
    "ReachEnv",
    "ReachVectorEnv",
    "REWARD_REACH_PER_M",
    "expert_actions",
    "load_world",
    "REWARD_HEIGHT_PER_M",
    "REWARD_TOP",
    "PENALTY_FALL",
    "PENALTY_BREAK",
    "PENALTY_TORQUE",
    "TORQUE_KNEE",
]

# Reward terms (documented in docs/python.md). Height: 10 a metre, so one 70 mm pegboard row
# is worth 0.7, the same order as one broken grip.
REWARD_HEIGHT_PER_M = 10.0
# Reaching the top: a hand on a top-row hold, worth about one board's climb.
REWARD_TOP = 10.0
# A fall ends the episode: as bad as the top is good.
PENALTY_FALL = 10.0
# Each grip that broke by itself (force limit, hook cone) during the step.
PENALTY_BREAK = 1.0
# Per joint and step, scaled from 0 at TORQUE_KNEE to 1 on the torque-speed line.
PENALTY_TORQUE = 0.01
# The torque fraction from which the servo counts as near its line (the planner keeps stances
# below about 0.6 of stall; 0.8 leaves the climb's own peaks unpenalised).
TORQUE_KNEE = 0.8
# The reach sub-task (climb/Reach-v0): 10 a metre the free limb comes nearer its target ring;
# REWARD_TOP when it grips it.
REWARD_REACH_PER_M = 10.0
# Flat actions: a grip channel above this grips, below its negative releases.
GRIP_THRESHOLD = 1.0 / 3.0
# The default control period, s: 10 simulator steps at the pegboard's dt = 5 ms.
CONTROL_DT_S = 0.05

_PLANS: dict = {}


def _repo_file(rel: str) -> pathlib.Path:
    """A file of the repository: under ``$CLIMB_ROOT``, or the current folder or a parent."""
    roots = [os.environ["CLIMB_ROOT"]] if os.environ.get("CLIMB_ROOT") else []
    here = pathlib.Path.cwd().resolve()
    roots += [str(p) for p in (here, *here.parents)]
    for r in roots:
        p = pathlib.Path(r) / rel
        if p.is_file():
            return p
    raise FileNotFoundError(
        f"{rel}: not found under $CLIMB_ROOT or the current folder and its parents "
        "(run from the repository, set CLIMB_ROOT, or pass scene=)"
    )


def load_world(scene=None, generator=None, wall_seed=0, p_move=0.3, max_holes=1):
    """The world an env climbs: ``scene`` (a ``World``, ``Scene`` or path), or a generated
    wall: ``generator="perturbed_pegboard"`` (``climb wall pegboard-perturbed`` on
    ``scenes/pegboard.toml`` with ``p_move``, ``max_holes``) or ``"random"`` (``climb wall
    random``), seeded by ``wall_seed``."""
    if scene is not None and generator is not None:
        raise ValueError("`scene` and `generator`: give one, not both")
    if generator is None:
        if scene is None:
            scene = _repo_file("scenes/pegboard.toml")
        if isinstance(scene, World):
            return scene
        if isinstance(scene, Scene):
            return scene.validate()
        if isinstance(scene, (str, os.PathLike)):
            return World.load(scene)
        raise ValueError(f"`scene` = {scene!r}: expected a climb.World, a climb.Scene or a scene path")
    if not isinstance(wall_seed, (int, np.integer)) or wall_seed < 0:
        raise ValueError(f"`wall_seed` = {wall_seed!r}: expected a non-negative integer")
    if generator == "perturbed_pegboard":
        base = Scene.load(_repo_file("scenes/pegboard.toml"))
        return Scene.perturbed_pegboard(base, p_move, max_holes, int(wall_seed)).validate()
    if generator == "random":
        urdf = _repo_file("urdf/khr3hv.urdf")
        return Scene.random_wall(int(wall_seed), urdf).validate()
    raise ValueError(f"`generator` = {generator!r}: use \"perturbed_pegboard\" or \"random\"")


def _plan_of(world):
    """The contact plan of a world, cached by scene text (planning takes seconds)."""
    key = (str(world.scene_path), world.name, tuple(map(tuple, world.holds_wall_mm)))
    if key not in _PLANS:
        _PLANS[key] = plan(world)
    return _PLANS[key]


def _start_of(world, start):
    """``start``: a ``RobotState``, ``"scene"`` (the scene's start holds) or ``"plan"`` (the
    planner's start stance); ``None``: the scene's when it names start holds, else the plan's."""
    if start is None:
        start = "scene" if world.start_holds else "plan"
    if start == "scene":
        return world.start_state()
    if start == "plan":
        try:
            return _plan_of(world).start
        except NoPlan as e:
            raise ValueError(f"`start` = \"plan\": the wall `{world.name}` has no plan ({e})") from e
    if hasattr(start, "q_rad") and hasattr(start, "grips"):
        return start
    raise ValueError(f"`start` = {start!r}: expected a climb.RobotState, \"scene\", \"plan\" or None")


def _box(shape, low=-np.inf, high=np.inf):
    return spaces.Box(low=low, high=high, shape=shape, dtype=np.float32)


class _Core:
    """The env logic over N worlds at once (numpy over the batch's stacked arrays)."""

    def __init__(self, worlds, starts, control_dt_s, max_episode_s, nearest_holds, reset_noise_rad, threads):
        if not (np.isfinite(control_dt_s) and control_dt_s > 0):
            raise ValueError(f"`control_dt_s` = {control_dt_s!r}: must be a positive number of seconds")
        if not (np.isfinite(max_episode_s) and max_episode_s > 0):
            raise ValueError(f"`max_episode_s` = {max_episode_s!r}: must be a positive number of seconds")
        if not (np.isfinite(reset_noise_rad) and reset_noise_rad >= 0):
            raise ValueError(f"`reset_noise_rad` = {reset_noise_rad!r}: must be a non-negative angle")
        self.worlds = worlds
        self.starts = starts
        self.batch = SimulatorBatch(worlds, starts, threads)
        self.n = len(worlds)
        dt = self.batch.dt_s
        self.substeps = max(1, int(round(control_dt_s / dt)))
        self.control_dt_s = self.substeps * dt
        self.max_episode_s = float(max_episode_s)
        self.reset_noise_rad = float(reset_noise_rad)
        lim = self.batch.limits_rad
        self.lo, self.hi = lim[:, 0], lim[:, 1]
        self.max_delta = self.batch.max_speed_rad_s * self.control_dt_s
        self.dof = len(self.lo)
        holds = [self.batch.holds_m(i) for i in range(self.n)]
        fewest = min(len(h) for h in holds)
        if not (isinstance(nearest_holds, (int, np.integer)) and 1 <= nearest_holds <= fewest):
            raise ValueError(f"`nearest_holds` = {nearest_holds!r}: use 1 to {fewest} (the holds of the smallest wall)")
        self.k = int(nearest_holds)
        most = max(len(h) for h in holds)
        # Holds padded with far points so that they are never among the nearest.
        self.holds = np.full((self.n, most, 3), 1e6)
        self.top = np.zeros((self.n, most + 1), bool)  # the last column: "no hold" (-1)
        for i, h in enumerate(holds):
            self.holds[i, : len(h)] = h
            ids = self.batch.hold_ids(i)
            for hid in self.batch.top_row(i):
                self.top[i, ids.index(hid)] = True
        self.targets = np.zeros((self.n, self.dof))
        self.h0 = np.zeros(self.n)
        self.h_prev = np.zeros(self.n)
        # The reach sub-task (``ReachEnv``): (limb index, target hold index) or None (climb).
        self.reach = None
        self.d_prev = np.zeros(self.n)
        self.out = None

    def spaces(self):
        d, k = self.dof, self.k
        obs = spaces.Dict(
            {
                "q_rad": _box((d,)),
                "qd_rad_s": _box((d,)),
                "targets_rad": _box((d,)),
                "chest_rotation": _box((3, 3), -1.0, 1.0),
                "chest_rate_rad_s": _box((3,)),
                "grips_active": _box((4,), 0.0, 1.0),
                "releasing": _box((4,), 0.0, 1.0),
                "grip_forces_n": _box((4, 3)),
                "nearest_holds_m": _box((4, k, 3)),
                "cog_m": _box((3,)),
            }
        )
        act = spaces.Dict(
            {
                "joints": spaces.Box(-1.0, 1.0, (d,), np.float32),
                "grip": spaces.MultiDiscrete([3, 3, 3, 3]),
            }
        )
        return obs, act

    def obs(self):
        o = self.out
        rel = self.holds[:, None, :, :] - o["limb_points_m"][:, :, None, :]  # (n, 4, H, 3)
        dist = np.linalg.norm(rel, axis=-1)
        order = np.argsort(dist, axis=-1, kind="stable")[:, :, : self.k]
        near = np.take_along_axis(rel, order[..., None], axis=2)
        f = np.float32
        return {
            "q_rad": o["q_rad"].astype(f),
            "qd_rad_s": o["qd_rad_s"].astype(f),
            "targets_rad": self.targets.astype(f),
            "chest_rotation": np.clip(o["chest_pose"][:, :3, :3], -1.0, 1.0).astype(f),
            "chest_rate_rad_s": o["chest_rate_rad_s"].astype(f),
            "grips_active": o["grips_active"].astype(f),
            "releasing": o["releasing"].astype(f),
            "grip_forces_n": o["grip_forces_n"].astype(f),
            "nearest_holds_m": near.astype(f),
            "cog_m": o["cog_m"].astype(f),
        }

    def reset(self, idx, rngs):
        """Reset worlds ``idx`` (a list); ``rngs[j]`` draws world ``idx[j]``'s target noise."""
        self.batch.reset(list(idx))
        self.out = self.batch.step(None, 0)
        for j, i in enumerate(idx):
            q = self.out["targets_rad"][i].copy()
            if self.reset_noise_rad > 0:
                q = q + rngs[j].uniform(-self.reset_noise_rad, self.reset_noise_rad, self.dof)
            self.targets[i] = np.clip(q, self.lo, self.hi)
            h = self.out["cog_m"][i, 2]
            self.h0[i] = self.h_prev[i] = h
            if self.reach is not None:
                self.d_prev[i] = self.reach_distance()[i]

    def reach_distance(self):
        """The reach limb's distance to its target ring, m: shape (n,)."""
        k, h = self.reach
        return np.linalg.norm(self.out["limb_points_m"][:, k] - self.holds[:, h], axis=-1)

    def step(self, joints, grips):
        """One env step of every world: ``joints`` (n, dof) in [-1, 1], ``grips`` (n, 4) ints."""
        a = np.clip(np.nan_to_num(np.asarray(joints, np.float64), nan=0.0), -1.0, 1.0)
        self.targets = np.clip(self.targets + a * self.max_delta, self.lo, self.hi)
        self.out = o = self.batch.step(self.targets, self.substeps, grips)
        h = o["cog_m"][:, 2]
        near_line = np.clip((o["max_torque_fraction"] - TORQUE_KNEE) / (1.0 - TORQUE_KNEE), 0.0, 1.0)
        hands = o["grip_hold"][:, :2]  # l_hand, r_hand; -1 indexes the "no hold" column
        on_top = np.take_along_axis(self.top, hands, axis=1).any(axis=1) & (~o["fell"])
        fell = o["fell"] | o["failed"]
        if self.reach is None:
            progress = REWARD_HEIGHT_PER_M * (h - self.h_prev)
        else:
            # The reach: progress toward the target ring, the goal its grip.
            k, hold = self.reach
            d = self.reach_distance()
            progress = REWARD_REACH_PER_M * (self.d_prev - d)
            self.d_prev = d
            on_top = (o["grip_hold"][:, k] == hold) & (~o["fell"])
        reward = (
            progress
            - PENALTY_FALL * fell
            - PENALTY_BREAK * o["breaks"]
            - PENALTY_TORQUE * near_line.sum(axis=1)
            + REWARD_TOP * on_top
        )
        self.h_prev = h.copy()
        terminated = fell | on_top
        truncated = (o["t_s"] >= self.max_episode_s - 0.5 * self.batch.dt_s) & ~terminated
        return reward, terminated, truncated, on_top

    def info(self, i, on_top=False):
        o = self.out
        err = self.batch.error(i)
        info = {
            "t_s": float(o["t_s"][i]),
            "height_gain_m": float(o["cog_m"][i, 2] - self.h0[i]),
            "fell": bool(o["fell"][i]),
            "reached_top": bool(on_top),
            "breaks": int(o["breaks"][i]),
            "grips_made": int(o["grips_made"][i]),
            "grips_missed": int(o["grips_missed"][i]),
        }
        if err is not None:
            info["error"] = err
        return info


def _flat_grip(g):
    g = np.asarray(g, np.float64)
    return np.where(g > GRIP_THRESHOLD, GRIP_GRIP, np.where(g < -GRIP_THRESHOLD, GRIP_RELEASE, GRIP_KEEP))


class ClimbEnv(gymnasium.Env):
    """One climbing robot on one wall (see the module's doc for the spaces and reward).

    ``scene``/``generator``/``wall_seed``: the wall (``load_world``); ``start``: a
    ``RobotState``, ``"scene"``, ``"plan"`` or ``None`` (the scene's start holds, else the
    plan's start); ``control_dt_s``: simulated time per env step; ``max_episode_s``: the
    truncation time; ``nearest_holds``: K; ``reset_noise_rad``: the half-width of a uniform
    offset of the initial joint targets, drawn from the reset's seed (0: every episode starts
    alike); ``flat``: Box spaces; ``render_mode``: ``"rgb_array"`` (climb-render, the scene's
    camera at ``render_width_px`` × ``render_height_px``)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        scene=None,
        generator=None,
        wall_seed=0,
        start=None,
        control_dt_s=CONTROL_DT_S,
        max_episode_s=120.0,
        nearest_holds=3,
        reset_noise_rad=0.0,
        flat=False,
        render_mode=None,
        render_width_px=320,
        render_height_px=240,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"`render_mode` = {render_mode!r}: use None or \"rgb_array\"")
        self.world = load_world(scene, generator, wall_seed)
        self.start_state = _start_of(self.world, start)
        self._core = _Core([self.world], [self.start_state], control_dt_s, max_episode_s, nearest_holds, reset_noise_rad, 1)
        self._dict_obs, self._dict_act = self._core.spaces()
        self.flat = bool(flat)
        if self.flat:
            self.observation_space = spaces.flatten_space(self._dict_obs)
            d = self._core.dof
            self.action_space = spaces.Box(-1.0, 1.0, (d + 4,), np.float32)
        else:
            self.observation_space = self._dict_obs
            self.action_space = self._dict_act
        self.render_mode = render_mode
        self._render_px = (int(render_width_px), int(render_height_px))
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self._core.control_dt_s)))

    @property
    def control_dt_s(self):
        """Simulated time of one env step, s."""
        return self._core.control_dt_s

    @property
    def joint_names(self):
        return self._core.batch.joint_names

    @property
    def batch(self):
        """The one-world ``SimulatorBatch`` underneath."""
        return self._core.batch

    def _obs(self):
        o = {k: v[0] for k, v in self._core.obs().items()}
        return spaces.flatten(self._dict_obs, o) if self.flat else o

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._core.reset([0], [self.np_random])
        return self._obs(), self._core.info(0)

    def step(self, action):
        if self._core.out is None:
            raise RuntimeError("call reset() before step()")
        if self.flat:
            a = np.asarray(action, np.float64).reshape(-1)
            if a.shape != (self._core.dof + 4,):
                raise ValueError(f"`action`: expected shape ({self._core.dof + 4},), got {a.shape}")
            joints, grip = a[: self._core.dof], _flat_grip(a[self._core.dof :])
        else:
            if not isinstance(action, dict) or set(action) != {"joints", "grip"}:
                raise ValueError(f"`action`: expected a dict with keys 'joints' and 'grip', got {action!r}")
            joints = np.asarray(action["joints"], np.float64)
            grip = np.asarray(action["grip"])
            if joints.shape != (self._core.dof,) or grip.shape != (4,):
                raise ValueError(
                    f"`action`: 'joints' must have shape ({self._core.dof},) and 'grip' (4,), got {joints.shape} and {grip.shape}"
                )
        reward, term, trunc, top = self._core.step(joints[None, :], np.asarray(grip)[None, :])
        return self._obs(), float(reward[0]), bool(term[0]), bool(trunc[0]), self._core.info(0, top[0])

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        w, h = self._render_px
        return render_frame(self.world, self._core.batch.state(0), width_px=w, height_px=h, cog=True, forces=True)


class ClimbVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` copies of ``ClimbEnv`` (same arguments) stepped together by one
    ``SimulatorBatch`` on every core (``threads``). Autoreset is Gymnasium's ``NEXT_STEP``
    mode: the step after a world ends resets it (its action ignored, reward 0)."""

    metadata = {"render_modes": [], "autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs, scene=None, generator=None, wall_seed=0, start=None,
                 control_dt_s=CONTROL_DT_S, max_episode_s=120.0, nearest_holds=3,
                 reset_noise_rad=0.0, flat=False, threads=None):
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"`num_envs` = {num_envs!r}: use a positive integer")
        self.num_envs = int(num_envs)
        self.world = load_world(scene, generator, wall_seed)
        self.start_state = _start_of(self.world, start)
        n = self.num_envs
        self._core = _Core([self.world] * n, [self.start_state] * n, control_dt_s, max_episode_s,
                           nearest_holds, reset_noise_rad, threads)
        self._dict_obs, self._dict_act = self._core.spaces()
        self.flat = bool(flat)
        d = self._core.dof
        if self.flat:
            self.single_observation_space = spaces.flatten_space(self._dict_obs)
            self.single_action_space = spaces.Box(-1.0, 1.0, (d + 4,), np.float32)
        else:
            self.single_observation_space = self._dict_obs
            self.single_action_space = self._dict_act
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, n)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, n)
        self._autoreset = np.zeros(n, bool)
        self._rngs = None

    @property
    def batch(self):
        return self._core.batch

    def _obs(self):
        o = self._core.obs()
        if not self.flat:
            return o
        return np.stack([spaces.flatten(self._dict_obs, {k: v[i] for k, v in o.items()}) for i in range(self.num_envs)])

    def _infos(self, top):
        return {
            "t_s": self._core.out["t_s"].copy(),
            "height_gain_m": self._core.out["cog_m"][:, 2] - self._core.h0,
            "fell": self._core.out["fell"].copy(),
            "reached_top": np.asarray(top, bool),
            "breaks": self._core.out["breaks"].copy(),
        }

    def reset(self, *, seed=None, options=None):
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"`seed`: {len(seeds)} seeds for {self.num_envs} envs")
        self._rngs = [np.random.default_rng(s) for s in seeds]
        self._core.reset(list(range(self.num_envs)), self._rngs)
        self._autoreset[:] = False
        return self._obs(), self._infos(np.zeros(self.num_envs, bool))

    def step(self, actions):
        if self._rngs is None:
            raise RuntimeError("call reset() before step()")
        n, d = self.num_envs, self._core.dof
        if self.flat:
            a = np.asarray(actions, np.float64)
            if a.shape != (n, d + 4):
                raise ValueError(f"`actions`: expected shape ({n}, {d + 4}), got {a.shape}")
            joints, grip = a[:, :d], _flat_grip(a[:, d:])
        else:
            joints = np.asarray(actions["joints"], np.float64)
            grip = np.asarray(actions["grip"])
            if joints.shape != (n, d) or grip.shape != (n, 4):
                raise ValueError(f"`actions`: 'joints' must have shape ({n}, {d}) and 'grip' ({n}, 4), got {joints.shape} and {grip.shape}")
        redo = np.flatnonzero(self._autoreset)
        if len(redo):
            joints = joints.copy()
            grip = grip.copy()
            joints[redo] = 0.0
            grip[redo] = GRIP_KEEP
        reward, term, trunc, top = self._core.step(joints, grip)
        if len(redo):
            # Worlds that ended last step start again now: their step is the reset.
            self._core.reset(list(redo), [self._rngs[i] for i in redo])
            reward[redo] = 0.0
            term[redo] = False
            trunc[redo] = False
            top[redo] = False
        self._autoreset = term | trunc
        return self._obs(), reward, term, trunc, self._infos(top)


def expert_actions(env, plan_=None, grip_lag_steps=1):
    """The env actions that replay a plan (default: the plan of the env's world) open loop: per
    env step the change of the targets to the trajectory's value at the step's end (clipped as
    the env clips, so the targets follow the plan), a grip command at the first env step
    ``grip_lag_steps`` after each grip event's time, a release command ``LOAD_RAMP_S`` before
    each release (the env unloads the limb that long before letting go). Returns a list of
    actions in the env's action format (``flat`` or ``Dict``)."""
    core = env.unwrapped._core
    if plan_ is None:
        plan_ = _plan_of(env.unwrapped.world)
    traj = plan_.trajectory
    names = core.batch.joint_names
    cols = {j: names.index(j) for j in traj.joints}
    dt = core.control_dt_s
    steps = int(np.ceil((traj.end_time_s + 1.0) / dt))
    q = np.asarray(plan_.start.q_rad, np.float64).copy()
    targets = np.clip(q, core.lo, core.hi)
    grips = np.zeros((steps, 4), np.int64)
    ramp = 0.5  # climb_sim::replay::LOAD_RAMP_S
    for e in traj.events:
        limb = _limb_index(env.unwrapped.world, e["limb"])
        if e["kind"] == "grip":
            k = int(np.ceil(e["t_s"] / dt - 1e-9)) + grip_lag_steps
            grips[min(k, steps - 1), limb] = GRIP_GRIP
        else:
            k = int(np.round((e["t_s"] - ramp) / dt))
            grips[max(0, min(k, steps - 1)), limb] = GRIP_RELEASE
    actions = []
    for i in range(steps):
        want = targets.copy()
        s = traj.sample(min((i + 1) * dt, traj.end_time_s))
        for j, d in cols.items():
            want[d] = s[traj.joints.index(j)]
        # float32 as the action space holds it, so the targets here follow the env's exactly.
        a = np.clip((want - targets) / core.max_delta, -1.0, 1.0).astype(np.float32)
        targets = np.clip(targets + a * core.max_delta, core.lo, core.hi)
        if env.unwrapped.flat:
            g = np.where(grips[i] == GRIP_GRIP, 1.0, np.where(grips[i] == GRIP_RELEASE, -1.0, 0.0))
            actions.append(np.concatenate([a, g]).astype(np.float32))
        else:
            actions.append({"joints": a, "grip": grips[i].copy()})
    return actions


def _limb_index(world, limb):
    """A limb's slot (its index in every per-limb array), by the robot's name or the slot's."""
    names = world.limb_names
    if limb in names:
        return names.index(limb)
    if limb in LIMBS:
        return LIMBS.index(limb)
    raise ValueError(f"`limb` = {limb!r}: use one of {', '.join(names)}")


def _reach_setup(world, limb, hold):
    """The reach sub-task's start (the world's start with ``limb`` free) and target hold."""
    limb = world.limb_names[_limb_index(world, limb)]
    st = world.start_state()
    grips = dict(st.grips)
    if limb not in grips:
        raise ValueError(f"`limb` = {limb!r}: the scene's start does not grip with it")
    ids = world.hold_ids
    pos = world.holds_world_m
    held = pos[ids.index(grips.pop(limb))]
    if hold is None:
        # The nearest other hold that the limb's IK (climb-model's analytic arm IK, from the
        # chest as the start holds it) reaches: a reach the arm alone can make.
        if not limb.endswith("hand"):
            raise ValueError(f"`hold`: name the target hold of {limb} (a default exists for hands only)")
        b = SimulatorBatch([world], [RobotState(st.root_pose, st.q_rad, grips, world=world)])
        chest = b.step(None, 0)["chest_pose"][0]
        model = world.model()
        local = (np.linalg.inv(chest) @ np.c_[pos, np.ones(len(pos))].T).T[:, :3]
        order = np.argsort(np.linalg.norm(pos - held, axis=1))
        reach = [i for i in order[1:] if len(model.limb_ik(limb, local[i])) > 0]
        if not reach:
            raise ValueError(f"`hold`: no hold within {limb}'s reach from the start; name one")
        hold = ids[reach[0]]
    elif hold not in ids:
        raise ValueError(f"`hold` = {hold!r}: not a hold of the wall ({len(ids)} holds)")
    return RobotState(st.root_pose, st.q_rad, grips, world=world), hold


def _reach_core(core, world, limb, hold):
    core.reach = (_limb_index(world, limb), core.batch.hold_ids(0).index(hold))


class ReachEnv(ClimbEnv):
    """``climb/Reach-v0``, a sub-task: from the scene's four-grip start with ``limb`` free (a
    three-limb stance; default ``scenes/hang.toml``, ``r_hand``), bring the free limb onto
    ``hold`` (default: the nearest other hold its IK reaches from the start's chest pose) and
    grip it. Reward
    ``REWARD_REACH_PER_M`` × the step's approach to the ring, the climb's penalties, and
    ``REWARD_TOP`` on the grip, which ends the episode (``info["reached_top"]``); truncated at
    ``max_episode_s`` (default 2 s)."""

    def __init__(self, scene=None, limb="r_hand", hold=None, max_episode_s=2.0, **kw):
        world = load_world(scene if scene is not None else _repo_file("scenes/hang.toml"))
        start, self.target_hold = _reach_setup(world, limb, hold)
        self.limb = limb
        super().__init__(scene=world, start=start, max_episode_s=max_episode_s, **kw)
        _reach_core(self._core, world, limb, self.target_hold)


class ReachVectorEnv(ClimbVectorEnv):
    """The vector form of ``climb/Reach-v0``."""

    def __init__(self, num_envs, scene=None, limb="r_hand", hold=None, max_episode_s=2.0, **kw):
        world = load_world(scene if scene is not None else _repo_file("scenes/hang.toml"))
        start, self.target_hold = _reach_setup(world, limb, hold)
        self.limb = limb
        super().__init__(num_envs, scene=world, start=start, max_episode_s=max_episode_s, **kw)
        _reach_core(self._core, world, limb, self.target_hold)


class WallEnv(ClimbEnv):
    """``climb/Wall-v0``: ``ClimbEnv`` on a generated wall (default ``generator=
    "perturbed_pegboard"``, ``wall_seed=0``) unless a ``scene`` is given."""

    def __init__(self, scene=None, generator=None, **kw):
        if scene is None and generator is None:
            generator = "perturbed_pegboard"
        super().__init__(scene=scene, generator=generator, **kw)


class WallVectorEnv(ClimbVectorEnv):
    """The vector form of ``climb/Wall-v0``."""

    def __init__(self, num_envs, scene=None, generator=None, **kw):
        if scene is None and generator is None:
            generator = "perturbed_pegboard"
        super().__init__(num_envs, scene=scene, generator=generator, **kw)


def _register():
    ids = gymnasium.registry
    if "climb/Pegboard-v0" not in ids:
        gymnasium.register("climb/Pegboard-v0", entry_point="climb.gym:ClimbEnv",
                           vector_entry_point="climb.gym:ClimbVectorEnv", kwargs={})
    if "climb/Wall-v0" not in ids:
        gymnasium.register("climb/Wall-v0", entry_point="climb.gym:WallEnv",
                           vector_entry_point="climb.gym:WallVectorEnv", kwargs={})
    if "climb/Reach-v0" not in ids:
        gymnasium.register("climb/Reach-v0", entry_point="climb.gym:ReachEnv",
                           vector_entry_point="climb.gym:ReachVectorEnv", kwargs={})


_register()

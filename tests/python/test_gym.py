"""climb.gym: the Gymnasium environments over SimulatorBatch (check_env, determinism, the
reward terms, bad arguments) and the planner as an expert replayed through the env."""

import os

import numpy as np
import pytest

from conftest import ROOT, STRICT

if STRICT:
    import gymnasium  # noqa: F401  (strict: a missing gymnasium is an error, not a skip)
gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import climb  # noqa: E402
import climb.gym as cg  # noqa: E402

os.environ.setdefault("CLIMB_ROOT", str(ROOT))
PEGBOARD = ROOT / "scenes/pegboard.toml"
HANG = ROOT / "scenes/hang.toml"


@pytest.fixture(scope="module")
def pegboard_plan():
    return cg._plan_of(climb.World.load(PEGBOARD))


def test_ids_registered():
    assert "climb/Pegboard-v0" in gymnasium.registry
    assert "climb/Wall-v0" in gymnasium.registry


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.parametrize("flat", [False, True])
def test_check_env_pegboard(flat, pegboard_plan):
    env = gymnasium.make("climb/Pegboard-v0", flat=flat, render_mode="rgb_array",
                         render_width_px=64, render_height_px=48)
    check_env(env.unwrapped)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8


@pytest.mark.filterwarnings("ignore:.*infinity")
def test_check_env_wall():
    # A perturbed pegboard (seed 0), planned for its start stance.
    env = gymnasium.make("climb/Wall-v0", wall_seed=0)
    assert "perturbed" in env.unwrapped.world.name
    check_env(env.unwrapped)


@pytest.mark.filterwarnings("ignore:.*infinity", "ignore:.*spec")
def test_check_env_hang_scene():
    # A scene with start holds starts there (no planning): the cheapest env.
    env = cg.ClimbEnv(scene=HANG, max_episode_s=1.0)
    assert env.start_state.grips == climb.World.load(HANG).start_state().grips
    check_env(env)


def test_reset_is_deterministic_and_seed_draws_the_noise():
    env = cg.ClimbEnv(scene=HANG, reset_noise_rad=0.02)
    a = env.reset(seed=7)[0]["targets_rad"]
    b = env.reset(seed=7)[0]["targets_rad"]
    c = env.reset(seed=8)[0]["targets_rad"]
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    act = {"joints": np.full(env.action_space["joints"].shape, 0.3, np.float32), "grip": np.zeros(4, np.int64)}
    env.reset(seed=7)
    r1 = [env.step(act)[0]["q_rad"] for _ in range(3)]
    env.reset(seed=7)
    r2 = [env.step(act)[0]["q_rad"] for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(r1, r2))


def test_observation_content():
    env = cg.ClimbEnv(scene=HANG)
    obs, _ = env.reset(seed=0)
    st = env.batch.state(0)
    assert np.allclose(obs["q_rad"], st.q_rad, atol=1e-6)
    assert obs["grips_active"].tolist() == [1, 1, 1, 1]
    # Each limb grips its nearest hold: the nearest ring is within the capture radius.
    near = np.linalg.norm(obs["nearest_holds_m"][:, 0], axis=-1)
    assert (near <= env.batch.capture_radius_m).all()
    d = np.linalg.norm(obs["nearest_holds_m"], axis=-1)
    assert (np.diff(d, axis=1) >= 0).all()
    R = obs["chest_rotation"].astype(np.float64)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-5)


def test_release_then_fall_terminates_with_the_penalty():
    env = cg.ClimbEnv(scene=HANG)
    env.reset(seed=0)
    zero = np.zeros(env.action_space["joints"].shape, np.float32)
    obs, r, term, trunc, info = env.step({"joints": zero, "grip": np.array([2, 2, 2, 0])})
    assert obs["releasing"].tolist() == [1, 1, 1, 0] and not term
    for _ in range(40):
        obs, r, term, trunc, info = env.step({"joints": zero, "grip": np.zeros(4, np.int64)})
        if term:
            break
    assert term and info["fell"] and not info["reached_top"]
    assert r <= -cg.PENALTY_FALL + 1.0


def test_truncation_on_time():
    env = cg.ClimbEnv(scene=HANG, max_episode_s=0.2, control_dt_s=0.05)
    env.reset(seed=0)
    act = {"joints": np.zeros(env.action_space["joints"].shape, np.float32), "grip": np.zeros(4, np.int64)}
    flags = [env.step(act)[3] for _ in range(4)]
    assert flags == [False, False, False, True]


def test_bad_arguments_name_the_value():
    with pytest.raises(ValueError, match="control_dt_s"):
        cg.ClimbEnv(scene=HANG, control_dt_s=-1)
    with pytest.raises(ValueError, match="render_mode"):
        cg.ClimbEnv(scene=HANG, render_mode="human")
    with pytest.raises(ValueError, match="nearest_holds"):
        cg.ClimbEnv(scene=HANG, nearest_holds=0)
    with pytest.raises(ValueError, match="generator"):
        cg.ClimbEnv(generator="spiral")
    with pytest.raises(ValueError, match="start"):
        cg.ClimbEnv(scene=HANG, start="somewhere")
    env = cg.ClimbEnv(scene=HANG)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step({"joints": np.zeros(3), "grip": np.zeros(4)})
    with pytest.raises(ValueError, match=r"grips\[0, 1\]` = 5"):
        env.step({"joints": np.zeros(22), "grip": np.array([0, 5, 0, 0])})


def test_expert_replay_reaches_the_top(pegboard_plan):
    # The whole planned pegboard climb (81 s simulated, 16 limb moves) through the env's
    # action space at its default control period (50 ms, 10 simulator steps): about 2 s.
    env = gymnasium.make("climb/Pegboard-v0")
    actions = cg.expert_actions(env, pegboard_plan)
    env.reset(seed=0)
    total = 0.0
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        total += r
        if term or trunc:
            break
    assert info["reached_top"] and not info["fell"], info
    assert term and not trunc
    assert info["height_gain_m"] > 0.2
    assert total > cg.REWARD_TOP


@pytest.mark.filterwarnings("ignore:.*infinity")
def test_reach_env():
    env = gymnasium.make("climb/Reach-v0")
    u = env.unwrapped
    assert u.limb == "r_hand" and u.target_hold == "H18"  # the nearest hold the arm's IK reaches
    assert dict(u.start_state.grips).keys() == {"l_hand", "l_foot", "r_foot"}
    check_env(u)
    with pytest.raises(ValueError, match="`limb` = 'tail'"):
        cg.ReachEnv(limb="tail")
    with pytest.raises(ValueError, match="`hold` = 'H99'"):
        cg.ReachEnv(hold="H99")

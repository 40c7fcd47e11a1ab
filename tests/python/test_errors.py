"""Every error path raises the documented exception, with the CLI's message."""

import numpy as np
import pytest

import climb
from conftest import ROOT, cli_error

URDF = ROOT / "urdf/khr3hv.urdf"
HANG = ROOT / "scenes/hang.toml"


def test_hierarchy():
    for cls in (
        climb.SceneError,
        climb.ModelError,
        climb.RobotError,
        climb.WallError,
        climb.PlanError,
        climb.NoPlan,
        climb.SimError,
        climb.RenderError,
        climb.OutputError,
    ):
        assert issubclass(cls, climb.Error) and issubclass(cls, Exception)
        assert cls.__module__ == "climb"


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def scene_text(**extra):
    text = (ROOT / "scenes/hang.toml").read_text().replace("../urdf/khr3hv.urdf", str(URDF))
    for k, v in extra.items():
        text = text.replace(k, v)
    return text


def test_scene_error_same_message_as_cli(tmp_path):
    bad = write(tmp_path, "bad.toml", scene_text(**{"dt_s = 0.005": "dt_s = -1"}))
    with pytest.raises(climb.SceneError) as e:
        climb.World.load(bad)
    assert str(e.value) == cli_error("check", bad)
    assert "dt_s" in str(e.value) and "bad.toml" in str(e.value)
    # Syntax errors and unknown keys name the line.
    bad2 = write(tmp_path, "bad2.toml", scene_text(**{"[wall]": "[wall]\nwidht_mm = 3"}))
    with pytest.raises(climb.SceneError) as e:
        climb.Scene.load(bad2)
    assert str(e.value) == cli_error("check", bad2)
    with pytest.raises(climb.SceneError) as e:
        climb.Scene.load(tmp_path / "missing.toml")
    assert str(e.value) == cli_error("check", tmp_path / "missing.toml")


def test_scene_set_and_validate_errors(tmp_path):
    s = climb.Scene.load(HANG)
    with pytest.raises(climb.SceneError):
        s.set("simulation.no_such_key", 1)
    with pytest.raises(climb.SceneError):
        s.set("simulation.dt_s", "fast")
    s.set("simulation.dt_s", 0.5)  # well-typed but out of range: validate() says so
    with pytest.raises(climb.SceneError, match="dt_s"):
        s.validate()
    with pytest.raises(KeyError, match="H999"):
        s.move_hold("H999", 0, 0)
    with pytest.raises(KeyError):
        s.remove_hold("nope")
    with pytest.raises(KeyError):
        s.get("wall.nope")
    with pytest.raises(ValueError):
        s.add_hold(float("nan"), 0)


def test_model_and_robot_errors(tmp_path):
    with pytest.raises(climb.ModelError) as e:
        climb.Model.load(tmp_path / "none.urdf")
    assert str(e.value) == cli_error("inspect", tmp_path / "none.urdf")
    broken = write(tmp_path, "broken.urdf", "<robot name='x'><link name='a'/><joint/></robot>")
    with pytest.raises(climb.ModelError) as e:
        climb.Model.load(broken)
    assert str(e.value) == cli_error("inspect", broken)
    # A valid URDF that is not a climbing robot (no hook frames).
    plain = write(
        tmp_path,
        "plain.urdf",
        "<robot name='plain'><link name='base'><inertial><mass value='1'/>"
        "<inertia ixx='1' iyy='1' izz='1' ixy='0' ixz='0' iyz='0'/></inertial></link></robot>",
    )
    m = climb.Model.load(plain)
    with pytest.raises(climb.RobotError, match="l_hand_hook"):
        m.limb_ik("r_hand", [0, 0, 0])


def test_bad_arguments_are_value_and_key_errors():
    m = climb.Model.load(URDF)
    with pytest.raises(ValueError, match=r"q_rad.*\(22,\)"):
        m.center_of_mass(np.zeros(3))
    with pytest.raises(ValueError, match="float64.*int64"):
        m.center_of_mass(np.zeros(22, dtype=np.int64))
    with pytest.raises(ValueError, match="q_rad"):
        m.center_of_mass("not numbers")
    with pytest.raises(ValueError, match="root_pose"):
        m.center_of_mass(np.zeros(22), root_pose=np.zeros((4, 4)))
    with pytest.raises(ValueError, match="root_pose"):
        m.center_of_mass(np.zeros(22), root_pose=np.eye(3))
    with pytest.raises(KeyError, match="no_link"):
        m.jacobian("no_link", np.zeros(22))
    with pytest.raises(KeyError, match="no_joint"):
        m.dof_index("no_joint")
    with pytest.raises(KeyError, match="left_hand"):
        m.limb_ik("left_hand", [0, 0, 0])
    sim = climb.Simulator(HANG)
    with pytest.raises(KeyError, match="no_joint"):
        sim.set_target("no_joint", 0.0)
    with pytest.raises(KeyError, match="H999"):
        sim.grip("r_hand", "H999")
    with pytest.raises(KeyError, match="r_paw"):
        sim.release("r_paw")
    with pytest.raises(ValueError, match=r"\(22,\)"):
        sim.set_targets(np.zeros((2, 11)))
    with pytest.raises(ValueError, match="not a finite"):
        sim.set_targets(np.full(22, np.nan))
    with pytest.raises(ValueError, match="uint16"):
        climb.detect_holds(np.zeros((4, 4), dtype=np.float32), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="corners_px"):
        climb.detect_holds(np.zeros((4, 4), dtype=np.uint16), np.zeros(3))
    with pytest.raises(ValueError, match="duration_s"):
        climb.simulate(HANG, duration_s=-1)
    with pytest.raises(ValueError, match="equilibrium"):
        climb.plan(HANG, equilibrium="sideways")
    with pytest.raises(ValueError, match="world"):
        climb.Simulator(42)
    with pytest.raises(ValueError, match="backend"):
        climb.render_frame(HANG, backend="metal")
    start = climb.World.load(HANG).start_state()
    with pytest.raises(ValueError, match="q_rad has 3"):
        climb.Simulator(HANG, start=climb.RobotState(start.root_pose, np.zeros(3)))
    with pytest.raises(KeyError, match="H999"):
        climb.Simulator(HANG, start=climb.RobotState(start.root_pose, start.q_rad, {"r_hand": "H999"}))
    with pytest.raises(ValueError, match="row_spacing_mm"):
        climb.Scene.ladder(1500, 100, "pairs", seed=1, urdf=URDF)
    with pytest.raises(ValueError, match="pattern"):
        climb.Scene.ladder(1500, 140, "zigzag", seed=1, urdf=URDF)


def test_plan_errors(tmp_path):
    bad = write(tmp_path, "statics.toml", "mg_n = 'heavy'\n")
    with pytest.raises(climb.PlanError) as e:
        climb.statics_file(bad)
    assert str(e.value) == cli_error("statics", bad)
    with pytest.raises(ValueError, match="limbs"):
        climb.statics(np.zeros((0, 2)), np.zeros(0), 10.0, 0.3)
    # A wall with nothing to climb: no plan (the CLI's exit 1), an exception of its own.
    s = climb.Scene.from_holds([(350, 175), (420, 175)], urdf=URDF)
    s.set("planning.planner", "rhsa")
    p = tmp_path / "bare.toml"
    s.save(p)
    with pytest.raises(climb.NoPlan) as e:
        climb.plan(p)
    # `climb run` ends with the planner's own words (exit 1).
    assert str(e.value) == cli_error("run", p, "--out", tmp_path / "o", "--no-video", "--no-frames")


def test_sim_error_on_bad_trajectory(tmp_path):
    t = climb.Trajectory.from_arrays(["no_such_joint"], [0.0, 1.0], [[0.0], [0.1]])
    with pytest.raises(climb.SimError, match="no_such_joint"):
        climb.simulate(HANG, trajectory=t)
    traj_file = tmp_path / "t.json"
    traj_file.write_text(t.to_json())
    with pytest.raises(climb.SimError) as e:
        climb.simulate(HANG, trajectory=climb.Trajectory.load(traj_file))
    # The CLI's message ends with the same text, after its context: `climb run `SCENE`: ` and
    # what happened to the output folder (simulate writes no folder).
    cli = cli_error("run", HANG, "--out", tmp_path / "o", "--trajectory", traj_file, "--no-video", "--no-frames")
    assert cli.startswith(f"climb run `{HANG}`: "), cli
    assert cli.endswith(f": {e.value}"), cli
    with pytest.raises(climb.SceneError):
        climb.Trajectory.from_arrays(["neck_yaw"], [1.0, 0.0], [[0.0], [0.1]])
    with pytest.raises(ValueError, match="q_rad"):
        climb.Trajectory.from_arrays(["neck_yaw"], [0.0, 1.0], [[0.0, 1.0]])


def test_render_error(tmp_path):
    bad = write(
        tmp_path,
        "cam.toml",
        scene_text() + "\n[camera]\neye_m = [0.4, -1, 0.4]\ntarget_m = [0.4, -1, 0.4]\n",
    )
    with pytest.raises((climb.RenderError, climb.SceneError)) as e:
        climb.render_frame(bad, width_px=32, height_px=24)
    assert str(e.value) in cli_error("render", bad, "--out", tmp_path / "f.png")


def test_output_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(climb.OutputError) as e:
        climb.run_climb(HANG, blocker / "out", duration_s=0.1, no_frames=True, no_video=True)
    assert str(e.value) in cli_error("run", HANG, "--out", blocker / "out", "--duration", "0.1", "--no-frames", "--no-video")

"""Arrays have the documented shapes and dtypes, and the values are the library's physics."""

import json

import numpy as np
import pytest

import climb
from conftest import ROOT, run_cli

URDF = ROOT / "urdf/khr3hv.urdf"
HANG = ROOT / "scenes/hang.toml"


@pytest.fixture(scope="module")
def model():
    return climb.Model.load(URDF)


def test_model_tables_match_inspect(model):
    info = json.loads(run_cli("inspect", URDF, "--json").stdout)
    assert model.dof == info["dof"] == 22
    assert model.total_mass_kg == pytest.approx(info["total_mass_kg"], abs=1e-12)
    movable = [j for j in info["joints"] if j["type"] != "fixed"]
    assert model.joint_names == [j["name"] for j in movable]
    for arr in (model.lower_rad, model.upper_rad, model.effort_nm, model.velocity_rad_s):
        assert arr.shape == (22,) and arr.dtype == np.float64
    assert np.allclose(model.lower_rad, [j["lower_rad"] for j in movable])
    assert np.allclose(model.effort_nm, [j["effort_nm"] for j in movable])
    assert np.allclose(model.effort_nm, 1.373, atol=1e-3)  # KRS-2552HV: 14 kgf·cm


def test_kinematics_shapes_and_physics(model):
    q = model.zero_q()
    assert q.shape == (22,) and q.dtype == np.float64
    poses = model.link_poses(q)
    assert poses.shape == (len(model.link_names), 4, 4) and poses.dtype == np.float64
    assert np.allclose(poses[0], np.eye(4))
    com = model.center_of_mass(q)
    assert com.shape == (3,)
    # A root pose moves the centre of mass rigidly with it.
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 0.3]
    c, s = np.cos(0.7), np.sin(0.7)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    assert np.allclose(model.center_of_mass(q, root_pose=T), T[:3, :3] @ com + T[:3, 3])
    # The Jacobian predicts the motion of a link point for a small joint step.
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.3, 0.3, 22)
    J = model.jacobian("r_hand_hook", q)
    assert J.shape == (6, 22)
    dq = rng.normal(size=22) * 1e-6
    p0 = model.link_pose("r_hand_hook", q)[:3, 3]
    p1 = model.link_pose("r_hand_hook", q + dq)[:3, 3]
    assert np.allclose(p1 - p0, J[:3] @ dq, atol=1e-10)
    # Gravity torques are the virtual work of the weights: tau = -J_com^T m g (numerically).
    tau = model.gravity_torques(q)
    assert tau.shape == (22,)
    m = model.total_mass_kg
    g = np.array([0, 0, -9.80665])
    eps = 1e-6
    for d in (model.dof_index("r_shoulder_pitch"), model.dof_index("l_knee_pitch")):
        e = np.zeros(22)
        e[d] = eps
        dcom = (model.center_of_mass(q + e) - model.center_of_mass(q - e)) / (2 * eps)
        assert tau[d] == pytest.approx(-m * g @ dcom, abs=1e-6)


def test_limb_ik_round_trip(model):
    for limb in ("r_hand", "l_hand"):
        joints = model.limb_joints(limb)
        assert len(joints) == 4
        q = np.array([0.6, 0.2, 0.0, -0.8])
        target = model.limb_fk(limb, q)[:3, 3]
        branches = model.limb_ik(limb, target, yaw_rad=0.0)
        assert branches.ndim == 2 and branches.shape[1] == 4 and len(branches) >= 1
        for b in branches:
            assert np.allclose(model.limb_fk(limb, b)[:3, 3], target, atol=1e-9)
    for limb in ("r_foot", "l_foot"):
        q = np.array([0.05, 0.1, -0.4, 0.7, -0.3, -0.1])
        target = model.limb_fk(limb, q)
        branches = model.limb_ik(limb, target)
        assert branches.shape[1] == 6 and len(branches) >= 1
        assert any(np.allclose(b, q, atol=1e-8) for b in branches)
        for b in branches:
            assert np.allclose(model.limb_fk(limb, b), target, atol=1e-9)


def test_world_and_scene_values():
    w = climb.World.load(HANG)
    ids = w.hold_ids
    assert w.holds_world_m.shape == (len(ids), 3)
    assert w.holds_wall_mm.shape == (len(ids), 2)
    # Wall coordinates (mm, top-left origin, y down) map to the world as the README says.
    x_mm, y_mm = w.holds_wall_mm[0]
    assert np.allclose(w.holds_world_m[0], [x_mm / 1000, -0.020, (910 - y_mm) / 1000])
    s = w.start_state()
    assert s.root_pose.shape == (4, 4) and s.q_rad.shape == (22,)
    assert dict(s.grips) == {"l_hand": "H8", "r_hand": "H13", "l_foot": "H27", "r_foot": "H29"}


def test_simulator_state_shapes_and_grip_forces_carry_the_weight():
    sim = climb.Simulator(HANG)
    st = sim.step(round(1.0 / sim.dt_s))
    assert st.t_s == pytest.approx(1.0)
    for name in ("q_rad", "qd_rad_s", "setpoints_rad", "torques_nm", "torque_fraction", "demand_fraction"):
        a = getattr(st, name)
        assert a.shape == (22,) and a.dtype == np.float64, name
    assert st.root_pose.shape == (4, 4)
    assert st.root_position_m.shape == (3,) and st.root_rpy_rad.shape == (3,)
    assert st.cog_m.shape == (3,)
    assert st.link_poses.shape[1:] == (4, 4)
    assert st.grip_forces_n.shape == (4, 3) and st.grip_forces_n.dtype == np.float64
    assert st.grips_active.shape == (4,) and st.grips_active.dtype == np.bool_
    assert st.grips_active.all()
    assert st.grip_holds == ["H8", "H13", "H27", "H29"]
    # Hanging still after a second: the holds carry the weight (vertical sum = m g).
    m = climb.Model.load(URDF).total_mass_kg
    assert st.grip_forces_n[:, 2].sum() == pytest.approx(m * 9.80665, rel=0.02)
    # The CoG the simulator reports is the model's at the simulated q and root pose.
    model = climb.Model.load(URDF)
    assert np.allclose(model.center_of_mass(st.q_rad, root_pose=st.root_pose), st.cog_m, atol=1e-9)


def test_sensor_readings_from_python():
    """A scene's [sensors] reach Python as numpy arrays: encoders within a count, force
    sensors carrying the weight, the IMU reading about g; a scene without them reads None."""
    assert climb.Simulator(HANG).step(1).sensors is None
    scene = climb.Scene.load(HANG)
    scene.set("sensors.seed", 5)
    st = climb.Simulator(scene).step(200)
    r = st.sensors
    count = np.radians(270 / 8000)
    assert r["encoders_rad"].shape == (22,)
    assert np.all(np.abs(r["encoders_rad"] - st.q_rad) <= count / 2 + 1e-12)
    assert r["limb_force_n"].shape == (4, 3) and r["limb_torque_nm"].shape == (4, 3)
    m = climb.Model.load(URDF).total_mass_kg
    # Each sensor has its own frame; their magnitudes sum to at least the weight they carry.
    assert np.linalg.norm(r["limb_force_n"], axis=1).sum() >= 0.98 * m * 9.80665
    assert r["imu_quat_wxyz"].shape == (4,)
    assert np.linalg.norm(r["imu_accel_m_s2"]) == pytest.approx(9.80665, abs=0.6)
    assert np.abs(r["imu_rate_rad_s"]).max() < 0.1


def test_release_grip_events():
    sim = climb.Simulator(HANG)
    sim.step(10)
    sim.take_events()
    sim.release("l_foot")
    assert sim.gripping("l_foot") is None
    st = sim.step(1)
    assert not st.grips_active[2] and np.all(st.grip_forces_n[2] == 0)
    assert sim.grip("l_foot", "H27") is True  # the foot is still at its ring
    # Gripping another hold lets go of the current one first; H1 is far away: grip_missed.
    assert sim.grip("l_hand", "H1") is False
    kinds = [(e.kind, e.limb, e.hold) for e in sim.take_events()]
    assert kinds == [
        ("release", "l_foot", "H27"),
        ("grip", "l_foot", "H27"),
        ("release", "l_hand", "H8"),
        ("grip_missed", "l_hand", "H1"),
    ]
    assert sim.take_events() == []


def test_set_targets_moves_the_servo():
    sim = climb.Simulator(HANG)
    d = sim.joint_names.index("neck_yaw")
    q = sim.targets_rad.copy()
    q[d] += 0.3
    sim.set_targets(q)
    st = sim.step(round(1.0 / sim.dt_s))
    assert st.setpoints_rad[d] == pytest.approx(q[d])
    assert st.q_rad[d] == pytest.approx(q[d], abs=0.02)
    sim.set_target("neck_yaw", 0.0)
    assert sim.targets_rad[d] == 0.0


def test_run_trace_columns():
    r = climb.simulate(HANG, duration_s=0.5)
    t = r.trace
    n = len(r)
    assert n == 51  # 100 Hz for 0.5 s plus the start
    assert all(v.shape == (n,) for v in t.values())
    assert t["t_s"][0] == 0.0 and t["t_s"][-1] == pytest.approx(0.5)
    assert "r_elbow_pitch_tau_nm" in t and "l_foot_fz_n" in t
    assert t["r_hand_active"].dtype == np.bool_
    assert r.summary["fell"] is False


def test_statics_equals_cli():
    cli = json.loads(run_cli("statics", ROOT / "scenes/statics_paper.toml", "--json").stdout)
    py = climb.statics_file(ROOT / "scenes/statics_paper.toml")
    assert py["forces_n"] == cli["forces_n"]
    assert py["equilibrium_x_m"] == cli["equilibrium_x_m"]
    # The array form: two hands pulling straight up share the weight equally.
    sol = climb.statics(np.array([[-0.1, 0.3], [0.1, 0.3]]), np.array([np.pi / 2] * 2), 10.0, 0.4)
    assert np.allclose(sol["forces_n"], [5.0, 5.0])
    assert sol["equilibrium_x_m"] == pytest.approx(0.0, abs=1e-12)


def test_scene_edit_validate_save(tmp_path):
    s = climb.Scene.load(HANG)
    n = len(s.holds)
    ids_before = [h[0] for h in s.holds]
    taken = {(x, y) for _, x, y in s.holds}
    free = next((35.0 * i, 35.0 * j) for j in range(2, 25) for i in range(2, 25) if (35.0 * i, 35.0 * j) not in taken)
    new = s.add_hold(*free)
    assert len(s.holds) == n + 1 and new not in ids_before
    assert [h[0] for h in s.holds if h[0] != new] == ids_before  # others keep their ids
    moved = next((35.0 * i, 35.0 * j) for j in range(2, 25) for i in range(2, 25) if (35.0 * i, 35.0 * j) not in taken | {free})
    s.move_hold(new, *moved)
    assert (new, *moved) in s.holds
    s.set("simulation.duration_s", 2.5)
    assert s.get("simulation.duration_s") == 2.5
    s.name = "edited"
    w = s.validate()
    assert w.duration_s == 2.5 and new in w.hold_ids
    p = tmp_path / "sub" / "edited.toml"
    p.parent.mkdir()
    s.save(p)
    back = climb.Scene.load(p)
    assert back.holds == s.holds and back.get("name") == "edited"
    # The saved scene finds its URDF from its new folder.
    assert climb.World.load(p).start_state().q_rad.shape == (22,)
    run_cli("check", p)
    s.remove_hold(new)
    assert len(s.holds) == n


def test_wall_generators(tmp_path):
    base = climb.Scene.load(ROOT / "scenes/pegboard_rhsa.toml")
    a = climb.Scene.perturbed_pegboard(base, 0.5, 2, seed=7)
    b = climb.Scene.perturbed_pegboard(base, 0.5, 2, seed=7)
    assert a.holds == b.holds and a.holds != base.holds
    lad = climb.Scene.ladder(1500, 140, "pairs", seed=1, urdf=URDF)
    assert len(lad.validate().hold_ids) > 10
    cli_out = tmp_path / "ladder.toml"
    run_cli("wall", "ladder", "--height-mm", 1500, "--row-mm", 140, "--pattern", "pairs", "--seed", 1, "--out", cli_out)
    assert climb.Scene.load(cli_out).holds == lad.holds
    # A ladder sized to the quadruped: one ring per side, 350 mm apart.
    q = climb.Scene.ladder(1500, 70, "pairs", seed=1, urdf=ROOT / "urdf/quadruped.urdf", spacing_mm=350)
    xs = sorted({h[1] for h in q.holds})
    assert len(xs) == 2 and xs[1] - xs[0] == 350
    fh = climb.Scene.from_holds([(350, 175), ("TOP", 420, 70)], urdf=URDF)
    assert "TOP" in fh.validate().hold_ids


def test_depth_render_and_detect():
    w = climb.World.load(ROOT / "scenes/pegboard_rhsa.toml")
    depth, info = climb.render_depth(w)
    assert depth.shape == (480, 640) and depth.dtype == np.uint16
    c = info["corners_px"]
    corners = np.array([c["A"], c["B"], c["C"], c["D"]], dtype=np.float64)
    holds = climb.detect_holds(depth, corners, width_mm=910.0, snap_pitch_mm=35.0)
    found = sorted((h["x_mm"], h["y_mm"]) for h in holds)
    truth = sorted(map(tuple, w.holds_wall_mm))
    assert len(found) == len(truth)
    assert np.allclose(found, truth, atol=0.5)


def test_render_frame():
    img = climb.render_frame(HANG, width_px=160, height_px=120, msaa=1)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 5  # a picture, not a blank
    sim = climb.Simulator(HANG)
    st = sim.step(20)
    img2 = climb.render_frame(HANG, st, width_px=160, height_px=120, msaa=1, cog=True, forces=True)
    assert img2.shape == (120, 160, 3)


def test_plan_pegboard():
    p = climb.plan(ROOT / "scenes/pegboard_rhsa.toml")
    assert p.planner == "rhsa"
    assert p.route[-1] == "H12"
    assert p.trajectory.q_rad.shape == (len(p.trajectory.t_s), len(p.trajectory.joints))
    assert p.start.q_rad.shape == (22,)


def test_the_quadruped_plans_and_climbs_through_the_same_api():
    """The second robot, from its scene: its own URDF, climbing description and servos."""
    w = climb.World.load(ROOT / "scenes/quadruped_wall.toml")
    assert w.model().dof == 12
    m = w.model()
    assert m.limb_joints("lf") == ["lf_hip_yaw", "lf_hip_pitch", "lf_knee_pitch"]
    assert m.limb_joints("l_hand") == m.limb_joints("lf")  # its slot's name
    tip = m.limb_fk("rh", [0.2, 0.4, -1.2])[:3, 3]
    assert np.allclose(m.limb_fk("rh", m.limb_ik("rh", tip)[0])[:3, 3], tip, atol=1e-6)
    with pytest.raises(KeyError, match="lf, rf, lh, rh"):
        m.limb_joints("l_wing")
    p = climb.plan(w)
    assert p.planner == "contact" and p.limb_moves >= 8
    assert p.start.q_rad.shape == (12,)
    r = climb.simulate(w, start=p.start, trajectory=p.trajectory)
    grips = r.summary["final_grips"]
    assert not r.summary["fell"] and len(grips) == 4
    assert {grips["lf"], grips["rf"]} & set(w.top_row), grips


def test_the_quadrupeds_limbs_go_by_its_names(tmp_path):
    """Its dicts, events, trace columns and plan name its limbs as its description does; its
    slots' names (climb.LIMBS) are accepted as well."""
    w = climb.World.load(ROOT / "scenes/quadruped_wall.toml")
    names = ["lf", "rf", "lh", "rh"]
    assert w.limb_names == names and climb.LIMBS == ["l_hand", "r_hand", "l_foot", "r_foot"]
    p = climb.plan(w)
    assert sorted(dict(p.start.grips)) == sorted(names)
    assert sorted(p.to_dict()["start_holds"]) == sorted(names)
    assert "l_hand" not in p.to_json() and '"lf"' in p.to_json()
    assert {e["limb"] for e in p.trajectory.events} <= set(names)
    path = tmp_path / "trajectory.json"
    path.write_text(p.trajectory.to_json())
    with pytest.raises(Exception, match="unknown limb `(lf|rf|lh|rh)`"):
        climb.Trajectory.load(path)
    again = climb.Trajectory.load(path, world=w)
    assert again.events == p.trajectory.events
    r = climb.simulate(w, start=p.start, trajectory=again, duration_s=4.0)
    assert "lf_active" in r.trace and "l_hand_active" not in r.trace
    assert {e.limb for e in r.events if e.limb} <= set(names)
    assert set(r.summary["final_grips"]) <= set(names)
    sim = climb.Simulator(w, start=p.start)
    assert sim.limb_names == names and sim.state.limb_names == names
    held = sim.gripping("lh")
    assert held is not None and sim.gripping("l_foot") == held
    st = climb.RobotState(p.start.root_pose, p.start.q_rad, dict(p.start.grips), world=w)
    assert dict(st.grips) == dict(p.start.grips)
    with pytest.raises(KeyError, match="unknown limb `lf`"):
        climb.RobotState(p.start.root_pose, p.start.q_rad, {"lf": held})


def test_release_gil_threads_run_in_parallel():
    """Two runs on two threads: the GIL is released, so both finish (and give equal traces)."""
    import threading

    out = [None, None]

    def job(k):
        out[k] = climb.simulate(HANG, duration_s=0.3).trace["cog_z_m"]

    ts = [threading.Thread(target=job, args=(k,)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert np.array_equal(out[0], out[1])


def test_stub_matches_the_module():
    """`__init__.pyi` names exactly what the module has (classes, their members, functions),
    and everything public has a docstring."""
    import ast
    import os

    stub = os.path.join(os.path.dirname(climb.__file__), "__init__.pyi")
    tree = ast.parse(open(stub).read())
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            cls = getattr(climb, node.name)
            assert cls.__doc__, node.name
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AnnAssign)):
                    name = item.name if isinstance(item, ast.FunctionDef) else item.target.id
                    assert hasattr(cls, name), f"{node.name}.{name}"
            public = {n for n in dir(cls) if not n.startswith("_")} - set(dir(Exception))
            stubbed = {
                (i.name if isinstance(i, ast.FunctionDef) else i.target.id)
                for i in node.body
                if isinstance(i, (ast.FunctionDef, ast.AnnAssign))
            }
            assert public <= stubbed, f"{node.name}: not in the stub: {public - stubbed}"
            for n in public:
                assert getattr(cls, n).__doc__, f"{node.name}.{n} has no docstring"
        elif isinstance(node, ast.FunctionDef):
            f = getattr(climb, node.name)
            assert f.__doc__, node.name
    names = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    names |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}
    assert set(climb.__all__) == names


def test_panels_from_python():
    # The pegboard's holds on a kicker: 350 mm of 120° overhang under 560 mm of vertical wall.
    s = climb.Scene.load(ROOT / "scenes/pegboard.toml")
    s.set("wall.panels", [{"height_mm": 350, "incline_deg": 120}, {"height_mm": 560}])
    w = s.validate()
    kicker = climb.World.load(ROOT / "scenes/kicker.toml")
    assert w.hold_ids == kicker.hold_ids
    np.testing.assert_array_equal(w.holds_world_m, kicker.holds_world_m)
    # The bottom rows stand off the overhang (out toward y < 0), the top rows off the headwall,
    # which starts at the lip, 175 mm out.
    ys = w.holds_world_m[:, 1]
    assert ys.min() < -0.175 and np.allclose(ys[w.holds_wall_mm[:, 1] < 560], -0.175 - 0.02)
    s.set("wall.panels", [{"height_mm": 350, "incline_deg": 120}, {"height_mm": 500}])
    with pytest.raises(climb.SceneError, match="wall.panels"):
        s.validate()


def test_hold_kinds_from_python():
    # The slab of jugs: every hold a jug, rubber hands; a peg added, a bad kind refused.
    s = climb.Scene.load(ROOT / "scenes/slab_jugs.toml")
    assert set(s.hold_kinds.values()) == {"jug"}
    hid = s.add_hold(455.0, 840.0, kind="peg")
    assert s.hold_kinds[hid] == "peg"
    with pytest.raises(ValueError, match="crimp"):
        s.add_hold(490.0, 840.0, kind="crimp")
    s.validate()
    s.set("robot.hands", "hooks")
    s.validate()  # the peg leaves the hooks a hold

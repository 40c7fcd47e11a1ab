"""The climb workbench (the KHR-3HV climbing humanoid) from Python.

Every call goes to the Rust library (climb-model, climb-robot, climb-scene, climb-plan,
climb-sim, climb-render, climb-pipeline): there is no second implementation here. Units are
SI and radians inside, with the unit in every name (``q_rad``, ``cog_m``, ``torques_nm``);
millimetres and degrees only where a scene file speaks them (``x_mm``, ``joints_deg``).

Quick start::

    import climb
    world = climb.World.load("scenes/pegboard_rhsa.toml")
    sim = climb.Simulator(world)
    state = sim.step(1000)             # one simulated second at dt = 1 ms
    print(state.cog_m, state.grip_forces_n)
    result = climb.run_climb(world, "out/pegboard", no_video=True)   # `climb run`

Long calls (``simulate``, ``run_climb``, ``plan``, rendering, ``Simulator.step(n)``) release
the GIL; Ctrl-C stops a run with ``KeyboardInterrupt``. Errors are subclasses of
``climb.Error`` carrying the CLI's messages; bad arguments are ``ValueError``/``KeyError``.
``SimulatorBatch`` steps many worlds at once on every core; ``climb.gym`` (with the
``gymnasium`` package: ``pip install climb[gym]``) registers Gymnasium environments over it.
"""

from ._climb import (  # noqa: F401
    LIMBS,
    ClimbResult,
    GRIP_GRIP,
    GRIP_KEEP,
    GRIP_RELEASE,
    Error,
    Event,
    Model,
    ModelError,
    NoPlan,
    OutputError,
    Plan,
    PlanError,
    RenderError,
    RobotError,
    RobotState,
    RunResult,
    Scene,
    SceneError,
    SimError,
    Simulator,
    SimulatorBatch,
    State,
    Trajectory,
    WallError,
    World,
    __version__,
    detect_holds,
    plan,
    render_depth,
    render_frame,
    run_climb,
    simulate,
    statics,
    statics_file,
)

__all__ = [
    "LIMBS",
    "ClimbResult",
    "GRIP_GRIP",
    "GRIP_KEEP",
    "GRIP_RELEASE",
    "Error",
    "Event",
    "Model",
    "ModelError",
    "NoPlan",
    "OutputError",
    "Plan",
    "PlanError",
    "RenderError",
    "RobotError",
    "RobotState",
    "RunResult",
    "Scene",
    "SceneError",
    "SimError",
    "Simulator",
    "SimulatorBatch",
    "State",
    "Trajectory",
    "WallError",
    "World",
    "__version__",
    "detect_holds",
    "plan",
    "render_depth",
    "render_frame",
    "run_climb",
    "simulate",
    "statics",
    "statics_file",
]

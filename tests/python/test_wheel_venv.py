"""The wheel installs and imports in a fresh virtual environment (no site packages)."""

import glob
import os
import subprocess
import sys

import pytest

from conftest import STRICT, ROOT


def find_wheel():
    explicit = os.environ.get("CLIMB_WHEEL")
    if explicit:
        return explicit
    found = sorted(glob.glob(str(ROOT / "target" / "wheels" / "climb-*.whl")), key=os.path.getmtime)
    return found[-1] if found else None


def test_wheel_imports_in_fresh_venv(tmp_path):
    wheel = find_wheel()
    if wheel is None:
        msg = "no wheel: set CLIMB_WHEEL or build one with `maturin build --release -m crates/climb-py/Cargo.toml`"
        if STRICT:
            pytest.fail(msg)
        pytest.skip(msg)
    assert "abi3" in os.path.basename(wheel), wheel
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    # Offline: the wheel alone (numpy is needed only for arrays, not to import or load a model).
    subprocess.run(
        [str(py), "-m", "pip", "install", "--no-index", "--no-deps", "-q", wheel], check=True
    )
    code = (
        "import climb, sys; "
        "m = climb.Model.load(sys.argv[1]); "
        "assert issubclass(climb.SceneError, climb.Error); "
        "print(m.dof, round(m.total_mass_kg, 3), climb.__file__)"
    )
    out = subprocess.run(
        [str(py), "-c", code, str(ROOT / "urdf/khr3hv.urdf")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    dof, mass, path = out.stdout.split()
    assert (dof, mass) == ("22", "1.51")
    assert str(venv) in path  # imported from the venv, not from the source tree
    stub = os.path.join(os.path.dirname(path), "__init__.pyi")
    assert os.path.exists(stub) and os.path.exists(os.path.join(os.path.dirname(path), "py.typed"))

"""The committed model files of ``plant/robots/`` are what the writer writes now, and they ship.

``python -m wavecosim.plant.robots.write`` writes six files (three robots, MJCF and URDF) from
SPEC 11's numbers; a file edited by hand, or a writer changed without rewriting the files, fails
here (byte-for-byte comparison, no tolerance: they are text).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from wavecosim.plant.robots import BUILTIN, FOLDER, write
from wavecosim.plant.spatial import SpatialRobot

ROOT = Path(__file__).resolve().parents[2]


def test_committed_files_equal_what_the_writer_writes_now():
    """Every model file equals the writer's text byte for byte, and the folder holds no other
    model file (no stale robot left behind)."""
    assert write.differences() == []
    for name, text in write.texts().items():
        assert (FOLDER / name).read_bytes() == text.encode("utf-8"), name
    on_disk = {p.name for p in FOLDER.iterdir() if p.suffix in (".xml", ".urdf")}
    assert on_disk == set(write.texts())
    assert write.main(["--check"]) == 0


def test_the_writer_writes_loadable_files_elsewhere(tmp_path):
    """Written into another folder, the files are the same and load (MJCF and URDF) as the
    committed ones do; ``--check`` against a changed file reports it (exit status 1)."""
    paths = write.write(tmp_path)
    assert sorted(p.name for p in paths) == sorted(write.texts())
    for path in paths:
        assert path.read_bytes() == (FOLDER / path.name).read_bytes()
    robot = SpatialRobot(str(tmp_path / "upper-body.urdf"))
    assert robot.n == 10
    (tmp_path / "arm7.xml").write_text("<mujoco/>", encoding="utf-8")
    assert write.differences(tmp_path) == ["arm7.xml"]
    assert write.main(["--check", "--folder", str(tmp_path)]) == 1


@pytest.mark.parametrize("name", list(BUILTIN))
def test_files_have_explicit_inertials_and_no_plant_extras(name):
    """MJCF: ``inertiafromgeom="false"`` and an ``<inertial>`` in every body (no tool infers an
    inertia from geometry); no damping, armature, springs, friction or actuators in either
    file (D_q is the controllers'); URDF: an ``<inertial>`` in every link with a joint."""
    mjcf = BUILTIN[name].mjcf.read_text(encoding="utf-8")
    urdf = BUILTIN[name].urdf.read_text(encoding="utf-8")
    assert 'inertiafromgeom="false"' in mjcf
    assert mjcf.count("<body ") == mjcf.count("<inertial ")
    for word in ("damping", "armature", "stiffness", "frictionloss", "<actuator", "<motor"):
        assert word not in mjcf and word not in urdf, word
    moving = urdf.count('type="revolute"') + urdf.count('type="prismatic"')
    assert urdf.count("<inertial>") == moving
    assert 'gravity="0 0 -9.81"' in mjcf


def test_the_model_files_ship_as_package_data():
    """pyproject.toml installs ``wavecosim.plant.robots`` with its ``*.xml`` and ``*.urdf``
    files (no download at run time), and declares MuJoCo (a dependency) and Pinocchio (the
    tests' oracle)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "wavecosim.plant.robots" in project["tool"]["setuptools"]["packages"]
    globs = project["tool"]["setuptools"]["package-data"]["wavecosim.plant.robots"]
    shipped = {p.name for g in globs for p in FOLDER.glob(g)}
    assert set(write.texts()) <= shipped
    assert any(d.replace(" ", "").startswith("mujoco>=4") for d in
               project["project"]["dependencies"])
    assert any(d.replace(" ", "").startswith("pin>=") for d in
               project["project"]["optional-dependencies"]["test"])

"""The FMUs of the spatial robots as the modules here use them (tests/fmus/test_spatial_fmus.py,
test_spatial_ssp.py): from the session's `robot_fmus` (tests/conftest.py), built once per test
session and shared with every other module that runs a spatial robot through FMUs."""

import pytest

MM = "mobile-manipulator"
MM_C2 = ("base_x", "base_y", "base_yaw")
UB = "upper-body"
UB_C2 = ("spine_yaw", "spine_pitch1", "spine_pitch2")


@pytest.fixture(scope="session")
def spatial_dirs(robot_fmus):
    """The mobile manipulator's FMUs of each flavour: {flavour: {kind: path}}."""
    from wavecosim.fmus.build import fmu_paths
    return {flavour: fmu_paths(robot_fmus(MM, flavour)) for flavour in ("python", "compiled")}


@pytest.fixture(scope="session")
def upper_body(robot_fmus):
    """The upper body's FMUs, compiled flavour: {kind: path}."""
    from wavecosim.fmus.build import fmu_paths
    return fmu_paths(robot_fmus(UB, "compiled"))

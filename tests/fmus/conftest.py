"""The FMUs of the spatial robots, built once per test session (about 10 s a flavour) and
shared by the modules that use them (tests/fmus/test_spatial_fmus.py, test_spatial_ssp.py)."""

import pytest

MM = "mobile-manipulator"
MM_C2 = ("base_x", "base_y", "base_yaw")
UB = "upper-body"
UB_C2 = ("spine_yaw", "spine_pitch1", "spine_pitch2")


@pytest.fixture(scope="session")
def spatial_dirs(tmp_path_factory):
    """The mobile manipulator's FMUs of each flavour: {flavour: {kind: path}}."""
    from wavecosim.fmus.build import build_fmus
    base = tmp_path_factory.mktemp("spatial_fmus")
    return {flavour: build_fmus(base / flavour, robot=MM, c2_joints=MM_C2, flavour=flavour)
            for flavour in ("python", "compiled")}


@pytest.fixture(scope="session")
def upper_body(tmp_path_factory):
    """The upper body's FMUs, compiled flavour: {kind: path}."""
    from wavecosim.fmus.build import build_fmus
    base = tmp_path_factory.mktemp("upper_body")
    return build_fmus(base, robot=UB, c2_joints=UB_C2, flavour="compiled")

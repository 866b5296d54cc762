"""Session-wide fixtures: the FMUs are built once per test session into a temporary folder."""

import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A folder with every FMU built from this source tree (`fmus.build.build_fmus`)."""
    from wavecosim.fmus.build import build_fmus
    folder = tmp_path_factory.mktemp("fmus")
    build_fmus(folder)
    return folder

"""Fixtures of the compiled flavour's tests: its FMUs, built once per session."""

import pytest


@pytest.fixture(scope="session")
def compiled_dir(tmp_path_factory):
    """A folder with every FMU of the compiled flavour (`fmus.compiled`), the paper's structure."""
    from wavecosim.fmus.build import build_fmus
    folder = tmp_path_factory.mktemp("compiled_fmus")
    build_fmus(folder, shell="compiled")
    return folder

"""The test layers: every test gets one of the markers unit, reference, process, build.

A test's layer is its folder's: tests/reference/ and tests/missions/ (flights of whole
missions) are ``reference``, tests/process/ is ``process``, tests/build/ is ``build``,
and every other folder (tests/sitl/..., tests/bridge/..., laid out as the package of
the module each file tests) is ``unit``. A layer marker written on a test or a module
(``pytestmark``) wins over the folder's, for the few tests of a module that need
processes, JSBSim or the compiled kernels. ``pytest -m unit`` runs the fast layer.

One marker is not a layer: ``ray`` (pyproject's markers) marks the tests that start a
real embedded Ray (tests/process/test_batch_ray.py, in the process layer):
``pytest -m "not ray"`` leaves them out. A test marked ``ray`` is never ``unit``.
"""

from pathlib import Path

import pytest

TESTS = Path(__file__).parent
LAYERS = ("unit", "reference", "process", "build")
RAY = "ray"  # a marker beside the layers: the tests that start a real Ray
FOLDER_LAYERS = {
    "reference": "reference",
    "missions": "reference",
    "process": "process",
    "build": "build",
}


def layer_of(item: pytest.Item) -> str:
    """The layer of a test: its own marker, else its folder's (unit by default)."""
    for layer in LAYERS:
        if item.get_closest_marker(layer) is not None:
            return layer
    folder = item.path.relative_to(TESTS).parts[0]
    layer = FOLDER_LAYERS.get(folder, "unit")
    if layer == "unit" and item.get_closest_marker(RAY) is not None:
        return "process"
    return layer


@pytest.hookimpl(tryfirst=True)  # before -m selects by marker
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test with its layer."""
    for item in items:
        item.add_marker(layer_of(item))

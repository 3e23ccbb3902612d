"""The kernels' on-disk cache is stamped by every file a kernel can depend on
(engine.kernel_cache): numba's own stamp covers the kernel's file only, so an edited callee
in another file (the loop's physics steps call engine.actuators.drive) kept running its old
compiled code from the cache."""
import shutil

import pytest

from haptic_sim import loop_kernels
from haptic_sim.controllers import impedance
from haptic_sim.engine import actuators
from haptic_sim.engine.kernel_cache import PACKAGE, KernelCache, kernel_sources, sources_stamp


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory):
    """The package's Python files, links resolved (controllers/), in a folder of their own."""
    root = tmp_path_factory.mktemp("pkg") / "haptic_sim"
    shutil.copytree(PACKAGE, root, ignore=lambda d, names: [n for n in names if n == "__pycache__" or (
        "." in n and not n.endswith(".py"))])
    return root


def _stamp_after_edit(root, relative: str) -> str:
    path = root / relative
    before = path.read_bytes()
    path.write_bytes(before + b"\n# edited\n")
    try:
        return sources_stamp.__wrapped__(root)
    finally:
        path.write_bytes(before)


@pytest.mark.parametrize("relative", [
    "engine/actuators.py",  # a kernel another file's kernel calls (loop_kernels._physics_inputs -> drive)
    "devices/haptic_interface/kernels.py",  # the kinematics the controllers' kernels call
    "controllers/impedance.py",  # behind the controllers/ link
    "engine/motors.py",  # no kernel: numbers imported by a kernel file (engine.actuators)
    "config/base.py",  # imported by a kernel file through the config modules (bench, the controllers' type hints)
])
def test_an_edit_a_kernel_can_depend_on_changes_the_stamp(package_copy, relative):
    assert _stamp_after_edit(package_copy, relative) != sources_stamp.__wrapped__(package_copy)


@pytest.mark.parametrize("relative", ["cli/commands.py", "outputs/figures.py", "batch/worker.py"])
def test_an_edit_no_kernel_file_reaches_keeps_the_cache(package_copy, relative):
    assert package_copy / relative not in kernel_sources(package_copy)
    assert _stamp_after_edit(package_copy, relative) == sources_stamp.__wrapped__(package_copy)


def test_the_copy_stamps_as_the_package(package_copy):
    """Paths are taken relative to the package: the stamp is the content's, wherever it lies."""
    assert sources_stamp.__wrapped__(package_copy) == sources_stamp()


@pytest.mark.parametrize("kernel", [loop_kernels.physics_steps, actuators.drive, impedance.sample_kernel])
def test_kernels_are_cached_under_the_package_stamp(kernel):
    """Each kernel's cache index carries the package stamp beside numba's stamp of its own file:
    numba discards an index whose stamp differs from the source's (numba.core.caching)."""
    assert isinstance(kernel._cache, KernelCache)
    own, package = kernel._cache._impl.locator.get_source_stamp()
    assert package == sources_stamp()

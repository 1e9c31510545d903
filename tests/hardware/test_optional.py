import pytest

from hardware.errors import DeviceError
from hardware.optional import MissingDependencyError, available, require


def test_require_returns_the_module():
    assert require("json", "the test").dumps([1]) == "[1]"
    assert available("json")


def test_missing_module_names_the_extra_and_purpose():
    with pytest.raises(MissingDependencyError, match=r"Franka arm driver.*pip install 'dexmove\[hardware\]'"):
        require("franky._definitely_missing_submodule_", "the Franka arm driver")
    with pytest.raises(DeviceError, match="pip install not_a_real_pkg_xyz"):
        require("not_a_real_pkg_xyz", "a test")
    assert not available("not_a_real_pkg_xyz")

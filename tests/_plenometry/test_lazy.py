"""_plenometry.lazy: a package's names imported from their modules on first use."""

from __future__ import annotations

import sys
import types

import pytest

from _plenometry.lazy import lazy_names


@pytest.fixture
def package():
    name = "plenometry_lazy_probe"
    pkg = types.ModuleType(name)
    pkg.__getattr__, pkg.__dir__ = lazy_names(name, {"dedent": "textwrap", "sqrt": "math"})
    sys.modules[name] = pkg
    yield pkg
    del sys.modules[name]


def test_a_name_is_its_modules_object_and_stays_on_the_package(package):
    import math
    import textwrap

    assert "dedent" not in vars(package)  # not imported before it is asked for
    assert package.dedent is textwrap.dedent
    assert vars(package)["dedent"] is textwrap.dedent  # kept: __getattr__ is not asked again
    assert package.sqrt(9.0) == math.sqrt(9.0)


def test_an_unknown_name_is_an_attribute_error_naming_package_and_name(package):
    with pytest.raises(AttributeError, match=r"'plenometry_lazy_probe' has no attribute 'cbrt'"):
        _ = package.cbrt


def test_dir_lists_the_names_not_yet_loaded(package):
    assert {"dedent", "sqrt"} <= set(dir(package))

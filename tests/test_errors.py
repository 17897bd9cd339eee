"""The error trees: every typed error carries its exit code as a class attribute, in one root
per layer (``formats``: FormatError and StreamError, ``hal``: HalError, ``mocapctl``:
MocapctlError), and an idea has one class (``MissingLibraryError``)."""

from __future__ import annotations

import importlib
import re

import pytest

from formats.errors import FormatError, MissingLibraryError
from formats.stream.codec import StreamError
from hal.errors import HalError
from mocapctl.errors import MocapctlError
from tests.support.cli import main_cli
from tests.support.paths import ROOT

CLASS = re.compile(r"^class (\w+)\(", re.M)
#: the roots a layer's errors may stand under (a mocapctl error that narrows a lower one:
#: ConvertError a FormatError, FilterError a StreamError)
ROOTS = {"formats": (FormatError, StreamError), "hal": (HalError, FormatError, StreamError),
         "mocapctl": (MocapctlError, FormatError, StreamError, HalError)}


def _defined_errors(layer: str):
    """Every class with an ``exit_code`` defined in the layer's modules: (module, class)."""
    for path in sorted((ROOT / layer).rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if "exit_code" not in text or not CLASS.search(text):
            continue
        module = importlib.import_module(".".join(path.relative_to(ROOT).with_suffix("").parts))
        for name in CLASS.findall(text):
            cls = getattr(module, name, None)
            if isinstance(cls, type) and issubclass(cls, BaseException) and "exit_code" in dir(cls):
                yield module.__name__, cls


@pytest.mark.parametrize("layer", list(ROOTS))
def test_every_error_that_carries_an_exit_code_stands_under_its_layer_s_root(layer):
    found = {f"{m}.{cls.__name__}": cls for m, cls in _defined_errors(layer)}
    outside = [name for name, cls in found.items() if not issubclass(cls, ROOTS[layer])]
    assert outside == [], f"errors outside the {layer} roots: {outside}"
    codes = {name: cls.exit_code for name, cls in found.items()}
    assert all(c in (1, 2) for c in codes.values()), codes  # a class attribute, 2 usage or input, 1 run time
    if layer == "mocapctl":
        assert {"mocapctl.raster.errors.RenderError", "mocapctl.batch.errors.BatchError",
                "mocapctl.serve.errors.ServeError", "mocapctl.files.OutputExistsError",
                "mocapctl.view.server.ViewError"} <= set(found)


def test_serve_s_errors_carry_their_exit_code_in_their_class():
    from mocapctl.serve import ServeError, ServeRuntimeError

    assert ServeError("bad --listen").exit_code == 2
    assert ServeRuntimeError("the port is taken").exit_code == 1
    assert issubclass(ServeRuntimeError, ServeError) and issubclass(ServeError, MocapctlError)
    with pytest.raises(TypeError):
        ServeError("no code by argument", exit_code=1)


def test_missing_library_error_is_defined_once():
    defined = [str(p.relative_to(ROOT)) for layer in ROOTS for p in sorted((ROOT / layer).rglob("*.py"))
               if re.search(r"^class MissingLibraryError\b", p.read_text(encoding="utf-8"), re.M)]
    assert defined == ["formats/errors.py"]


def test_a_driver_whose_library_is_missing_is_the_one_missing_library_error(monkeypatch, tmp_path):
    """Its exit is 1 (the installation is at fault), as a format's missing library."""
    import sys

    from hal import registry

    (tmp_path / "needs_lib_driver.py").write_text("import surely_not_installed_lib\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(registry.BUILTIN, "fancy", "needs_lib_driver:FancyDevice")
    try:
        with pytest.raises(MissingLibraryError, match="needs the Python package 'surely_not_installed_lib'"):
            registry.driver_class("fancy")
        r = main_cli("capture", "--device", "fancy:x")
    finally:
        sys.modules.pop("needs_lib_driver", None)
    assert r.returncode == 1
    assert r.stderr.decode() == ("mocapctl: error: fancy: the driver needs the Python package "
                                 "'surely_not_installed_lib', which is not installed "
                                 "(pip install surely_not_installed_lib)\n")

"""lightcheck: compares the local lighting model with the Mitsuba reference.

The Python API (:mod:`lightcheck.api`, documented in the README)::

    import lightcheck
    scene = lightcheck.load("scenes/spot_pawns.toml")
    image = lightcheck.render(scene)               # linear RGB (H, W, 3)
    result = lightcheck.compare(scene)             # a lightcheck.result.Comparison
    ladder = lightcheck.ablate(scene)              # the approximation ladder
    summary = lightcheck.report([path], "out/")    # the HTML report

Importing lightcheck imports nothing heavy and sets no Mitsuba variant: each
function sets it up on first use. ``compare``, ``ablate`` and ``report`` are
also the names of lightcheck's modules (``lightcheck.compare`` ...); those
modules are callable, and calling one calls the API function of its name, so
``lightcheck.compare(scene)`` works whether or not ``lightcheck.compare`` the
module was imported before. Their signatures are the functions'
(``inspect.signature(lightcheck.compare)``), and ``lightcheck.compare.function`` is the
plain function (``help(lightcheck.compare.function)``, or ``help(lightcheck.api.compare)``:
the numpydoc docstring). ``import lightcheck.compare`` and ``from lightcheck.compare import
compare_gated`` keep working: the names are the modules, made callable, not replaced.
"""

from __future__ import annotations

import importlib
import sys
import types

__version__ = "0.1.0"

__all__ = ["load", "render", "compare", "ablate", "report", "__version__"]

#: The API functions whose names are also modules of this package.
_CALLABLE_MODULES = ("compare", "ablate", "report")


class _CallableModule(types.ModuleType):
    """A submodule that, called, calls the API function of its name (``lightcheck.api``).

    ``inspect.signature(lightcheck.compare)`` is the function's (``__signature__``), and
    ``lightcheck.compare.function`` is the plain function itself (``help()`` on it shows its
    numpydoc docstring; ``help(lightcheck.compare)`` shows the module, whose docstring
    names the function first)."""

    @property
    def function(self):
        from . import api

        return getattr(api, self.__name__.rpartition(".")[2])

    @property
    def __signature__(self):
        import inspect

        return inspect.signature(self.function)

    def __call__(self, *args, **kwargs):
        return self.function(*args, **kwargs)


class _Package(types.ModuleType):
    """The ``lightcheck`` package: submodules named like an API function become callable when
    the import system binds them here."""

    def __setattr__(self, name, value):
        if name in _CALLABLE_MODULES and type(value) is types.ModuleType:
            value.__class__ = _CallableModule
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __getattr__(name):
    if name in _CALLABLE_MODULES:  # lightcheck.compare before anything imported it
        return importlib.import_module(f"{__name__}.{name}")
    if name in ("load", "render"):  # the plain functions of lightcheck.api, imported on first use
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

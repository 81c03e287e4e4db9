"""Learning methods behind one interface (``autopilot.methods.base``), chosen by ``IRL_METHOD``.

Built in: 0 the paper's IRL (:class:`~autopilot.methods.irl.IrlMethod`, Algorithm 1 or 2 by
``IRL_ALGO``), 1 output error on antithetic windows
(:class:`~autopilot.methods.output_error.OutputErrorMethod`). More are registered with
:func:`register`, from a module named on the command line (:func:`load_plugin`) or from the
``hfa_sitl.learning_methods`` entry points of installed packages (:func:`load_entry_points`);
``IRL_METHOD``'s range then grows to admit them (:func:`parameter_definitions`).
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Iterable
from importlib import metadata

from autopilot.methods.base import LearningMethod, SolveJob
from autopilot.methods.irl import IrlMethod
from autopilot.methods.output_error import OutputErrorMethod
from autopilot.parameters import PARAMETERS, ParamDef
from autopilot.settings import METHOD_IRL, METHOD_OE

ENTRY_POINT_GROUP = "hfa_sitl.learning_methods"
_REGISTRY: dict[int, LearningMethod] = {METHOD_IRL: IrlMethod(), METHOD_OE: OutputErrorMethod()}

__all__ = ["LearningMethod", "SolveJob", "method", "register", "unregister", "load_plugin",
           "load_entry_points", "parameter_definitions"]


def method(number: int) -> LearningMethod:
    """The method registered under ``IRL_METHOD`` = ``number`` (KeyError if none)."""
    return _REGISTRY[int(number)]


def register(number: int, m: LearningMethod) -> None:
    """Make ``m`` selectable as ``IRL_METHOD`` = ``number``. Refuses a number in use, a
    negative one, and an object that does not implement the interface."""
    number = int(number)
    if number < 0:
        raise ValueError(f"method number {number} is negative")
    if number in _REGISTRY and _REGISTRY[number] is not m:
        raise ValueError(f"IRL_METHOD {number} is already {_REGISTRY[number].name!r}")
    if isinstance(m, type) or not isinstance(m, LearningMethod):
        raise TypeError(f"{m!r} does not implement the learning method interface "
                        "(name, refusal, begin, record, exploration, job)")
    _REGISTRY[number] = m


def unregister(number: int) -> None:
    """Remove a registered plugin (the built-in methods stay)."""
    if int(number) in (METHOD_IRL, METHOD_OE):
        raise ValueError(f"IRL_METHOD {number} is built in")
    _REGISTRY.pop(int(number), None)


def load_plugin(spec: str) -> int:
    """Register the method that ``spec`` names (``package.module:attribute``; the attribute a
    method instance, a class or a factory, with an integer ``number``). Returns the number."""
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise ValueError(f"method plugin {spec!r}: expected 'package.module:attribute'")
    obj = getattr(importlib.import_module(module_name), attr)
    m = obj() if isinstance(obj, type) or not isinstance(obj, LearningMethod) else obj
    number = getattr(m, "number", None)
    if not isinstance(number, int):
        raise ValueError(f"method plugin {spec!r} has no integer 'number' (its IRL_METHOD)")
    register(number, m)
    return number


def load_entry_points(entry_points: Iterable | None = None) -> list[int]:
    """Register every ``hfa_sitl.learning_methods`` entry point; the numbers registered."""
    eps = metadata.entry_points(group=ENTRY_POINT_GROUP) if entry_points is None else entry_points
    return [load_plugin(ep.value) for ep in eps]


def parameter_definitions() -> tuple[ParamDef, ...]:
    """The parameter table with ``IRL_METHOD``'s range covering every registered method."""
    top = max(_REGISTRY)
    return tuple(dataclasses.replace(d, maximum=max(d.maximum, top)) if d.name == "IRL_METHOD"
                 else d for d in PARAMETERS)

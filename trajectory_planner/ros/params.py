"""Node parameters declared from one table per node, and the checks their values go through.

A node lists its parameters as :class:`Param` rows (name, default, description, range,
read-only, ...); :func:`declare` declares the table with matching ParameterDescriptors and
:func:`value` reads one back (None when declared without a value, numbers converted and
range-checked). :func:`as_number` and :func:`as_float_array` are the value checks the nodes'
on-set callbacks use; they raise PlanningError with the parameter's name.
"""

import math
from typing import NamedTuple

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException

from ..errors import PlanningError


class Param(NamedTuple):
    """One row of a node's parameter table.

    ``default``: the value, or an ``rclpy.parameter.Parameter.Type`` to declare the parameter
    without a value (it reads as None until set). ``range``: (lo, hi), an integer range for an
    integer default, else a floating-point range. ``number``: a float that also accepts integers
    (``rate:=100``; dynamic typing, converted and range-checked by :func:`value`/:func:`check`).
    ``dynamic``: any type (dynamic typing; the node checks the value). ``constraints``: the
    descriptor's additional_constraints text.
    """

    name: str
    default: object
    description: str
    read_only: bool = False
    range: tuple = None
    number: bool = False
    dynamic: bool = False
    constraints: str = ''


def descriptor(spec):
    """The ParameterDescriptor of a :class:`Param`."""
    d = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                            dynamic_typing=spec.number or spec.dynamic,
                            additional_constraints=spec.constraints)
    if spec.range is not None:
        lo, hi = spec.range
        if isinstance(spec.default, int) and not isinstance(spec.default, bool) \
                and not spec.number:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
        if spec.number:
            d.description = f'{spec.description} [{lo:g}, {hi:g}]'
    return d


def declare(node, table):
    """Declare every parameter of ``table`` (an iterable of :class:`Param`) on ``node``;
    returns ``{name: Param}``."""
    specs = {}
    for spec in table:
        node.declare_parameter(spec.name, spec.default, descriptor(spec))
        specs[spec.name] = spec
    return specs


def check(spec, value):
    """``value`` for the parameter ``spec`` as the node uses it: numbers (``spec.number``) as
    float within the range, else unchanged (also when ``spec`` is None: a parameter outside
    the node's table, such as ``use_sim_time``). Raises PlanningError."""
    if spec is not None and spec.number:
        lo, hi = spec.range if spec.range is not None else (-math.inf, math.inf)
        return as_number(spec.name, value, lo, hi)
    return value


def value(node, spec):
    """The current value of the parameter ``spec`` through :func:`check`; None when it is
    declared without a value."""
    try:
        v = node.get_parameter(spec.name).value
    except ParameterUninitializedException:
        return None
    return check(spec, v)


def as_number(name, value, lo=-math.inf, hi=math.inf):
    """A parameter value (int or float, not bool) as float within [lo, hi], else PlanningError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlanningError(f'{name}: expected a number, got {value!r}')
    v = float(value)
    if not (lo <= v <= hi):
        raise PlanningError(f'{name}: {v:g} is outside [{lo:g}, {hi:g}]')
    return v


def as_float_array(name, value):
    """A parameter value (number or array of numbers) as a 1-D float array, else PlanningError."""
    if isinstance(value, (bool, str, bytes)) or value is None:
        raise PlanningError(f'{name}: expected numbers, got {value!r}')
    try:
        a = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise PlanningError(f'{name}: expected numbers, got {value!r}') from None
    if any(isinstance(v, (bool, str)) for v in np.atleast_1d(np.asarray(value, dtype=object))):
        raise PlanningError(f'{name}: expected numbers, got {value!r}')
    return a

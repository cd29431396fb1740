"""The value of a UFL expression of literals, by UFL's own ``evaluate``, each subexpression once.

UFL's ``expr(())`` walks the expression as a tree: a subexpression shared by many terms (the
environment law's frame and contact pressure are) is evaluated once per path to it, and an index
sum evaluates its summand once per index value, so one component of the 3D environment law took
0.5 s. :func:`ufl_value` keeps each node's value for the same component and the same values of its
free indices during one evaluation: the same arithmetic, each once (tests/test_environment_laws.py
checks the answers against UFL's plain walk, to the bit).
"""
from __future__ import annotations

from contextlib import contextmanager

import ufl
from ufl.classes import all_ufl_classes
from ufl.core.multiindex import Index
from ufl.core.operator import Operator


def _memoized(method, cache):
    def evaluate(self, x, mapping, component, index_values, *args):
        key = (id(self), tuple(component), tuple(index_values[Index(count)] for count in self.ufl_free_indices),
               args)
        if key not in cache:
            cache[key] = (self, method(self, x, mapping, component, index_values, *args))
        return cache[key][1]
    return evaluate


@contextmanager
def _each_node_once():
    cache: dict = {}
    originals = {cls: cls.__dict__["evaluate"] for cls in all_ufl_classes     # operators: terminals are cheap
                 if "evaluate" in cls.__dict__ and issubclass(cls, Operator)}
    try:
        for cls, method in originals.items():
            cls.evaluate = _memoized(method, cache)
        yield
    finally:
        for cls, method in originals.items():
            cls.evaluate = method


def ufl_value(expression) -> float:
    """``float(expression(()))`` of a scalar UFL expression of literals, each subexpression evaluated once."""
    with _each_node_once():
        return float(ufl.as_ufl(expression)(()))

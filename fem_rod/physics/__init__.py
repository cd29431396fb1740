"""Constitutive and forcing laws shared by the solvers (docs/theory/rod.md#theory-constitutive, docs/theory/environment.md, docs/theory/actuation.md)."""

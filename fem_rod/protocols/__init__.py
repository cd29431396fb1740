"""Measurement protocols: one run of a scene measured as the scene says (docs/reproduction.md, "Protocols").

``finite``: from rest for ``run.periods``, measured over the last ``run.measure_periods``;
``steady``: the limit cycle itself, found by shooting on the period map (:mod:`fem_rod.protocols.steady`).
"""
from fem_rod.protocols.run import Measurement, measure_run

__all__ = ["Measurement", "measure_run"]

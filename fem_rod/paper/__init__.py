"""The paper's studies and their reproduction report: not part of the core library (nothing in it imports them).

:mod:`fem_rod.paper.studies` (the damping slice, the maps, the regions, the sensitivities),
:mod:`fem_rod.paper.reproduction` (``fem-rod reproduce``: every study from the committed code, with
a manifest) and :mod:`fem_rod.paper.report` (the page docs/reproduction.md from the data).
"""

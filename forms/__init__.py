"""Pure UFL weak forms of the rod (docs/theory/fem.md#theory-fem), installed as ``fem_rod.forms``: no mesh, no PETSc imports.

* :mod:`fem_rod.forms.planar_rod`, :mod:`fem_rod.forms.spatial_rod`: the residuals, each a sum of named terms;
* :mod:`fem_rod.forms.laws`: the constitutive and forcing laws (UFL twins of :mod:`fem_rod.physics`);
* :mod:`fem_rod.forms.quaternion`: quaternion algebra and the geodesic cell rotation;
* :mod:`fem_rod.forms.coefficients`: the typed coefficients the residuals read.
"""

"""The design problem's math, with no robot and no engine: the bottom of isocull's layers.

* :mod:`~isocull.model.expressions` — the study expression language, compiled to a small program;
* :mod:`~isocull.model.designspace` — design axes, derived parameters, constraints (designs are integers);
* :mod:`~isocull.model.workspace` — box grids and App. B's solid-angle samples, the search order;
* :mod:`~isocull.model.orientation` — the tilt-and-torsion rotation of (B.1);
* :mod:`~isocull.model.scaling` — the normalizations of §4.2 (S'_R, S'_T, S_J) and :class:`Normalization`;
* :mod:`~isocull.model.rules` — the search rules every search applies (index kinds, GII value, ties, extremes);
* :mod:`~isocull.model.hand` — the human hand's capabilities of chapter 6 as task scalings.
"""

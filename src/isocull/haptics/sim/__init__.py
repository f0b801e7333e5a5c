"""The simulated haptic pen (§8.2–§8.4): the MuJoCo model and the device together.

* :mod:`~isocull.haptics.sim.mjmodel`: the MJCF of a :class:`~isocull.haptics.pen.PenDesign`,
  its mass matrix (8.1)–(8.2) and holding torques;
* :mod:`~isocull.haptics.sim.device`: :class:`~isocull.haptics.sim.device.SimulatedPen`, the
  :class:`~isocull.haptics.protocol.Device` on that model;
* :mod:`~isocull.haptics.hand`: the simulated user's hand (no MuJoCo);
* :mod:`~isocull.haptics.sim.weight`: unbalanced weight, counterbalance, §8.4's gravity fit.

Only ``mjmodel``, ``device`` and ``weight`` import MuJoCo; this package's ``__init__`` imports nothing.
"""

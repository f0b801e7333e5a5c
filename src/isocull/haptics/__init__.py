"""Haptic-interface data and tools (thesis chapters 6 and 8).

* :mod:`isocull.model.hand`: the human hand's force, torque and velocity capabilities
  (Table 6.1, Fig 6.9, Table 2.1) and the task scalings chapter 7 builds from them;
* :mod:`isocull.haptics.pen`: the 5-DOF Twin-Pantograph pen as a device: design, fast kinematics;
* :mod:`isocull.haptics.datasheet`: Table 8.1 from a design (``isocull device datasheet``);
* :mod:`isocull.haptics.control`: the §8.4 controller (1 kHz PD+B, 200 Hz Jacobians, gravity
  compensation, safety rules) as pure compiled ``init``/``measure``/``actuate``/``step`` functions;
* :mod:`isocull.haptics.mjmodel`, :mod:`isocull.haptics.device`: the MuJoCo-simulated pen behind a
  ``Device`` protocol (read encoders, write torques) and a simulated hand;
* :mod:`isocull.haptics.session`: the closed loop device + controller + environment + hand;
* :mod:`isocull.haptics.corner`: §8.6's hard-contact stability test (``isocull haptics corner``);
* :mod:`isocull.haptics.environments`: §8.5's pencil, scalpel and excavator;
  :mod:`isocull.haptics.demo` runs them scripted, :mod:`isocull.haptics.viewer` in the browser.

MuJoCo is imported only by ``mjmodel``, ``device`` and the modules that run the simulation.
"""

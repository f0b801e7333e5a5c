"""Haptic-interface data and tools (thesis chapters 6 and 8).

:mod:`isocull.haptics.hand`: the human hand's force, torque and velocity capabilities
(Table 6.1, Fig 6.9, Table 2.1) and the task scalings chapter 7 builds from them.
"""

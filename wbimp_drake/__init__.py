"""wbimp-drake: whole-body impedance control of wheeled mobile manipulators in Drake.

Implements Dietrich et al., "Whole-body impedance control of wheeled mobile
manipulators: stability analysis and experiments on the humanoid robot Rollin'
Justin", Autonomous Robots (2016), as Drake systems wired into one Diagram.
"""

__version__ = "0.1.0"

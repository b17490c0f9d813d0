"""Platform models between the admittance and the plant: ideal, lag, type (1,2).

``registry.py`` lists the kinds (``registered_kinds``, ``kinds_with(trait)``) and holds
the scenario's ``platform:`` section; ``ports.py`` says what a kind is and adds, and
what the robot on its platform exports (BodyPorts, ``body.py`` for the plant).
"""

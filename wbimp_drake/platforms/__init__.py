"""Platform models between the admittance and the plant: ideal, lag, type (1,2).

``registry.py`` lists the kinds (``PLATFORM_KINDS``, ``LINEARIZABLE_KINDS``) and holds
the scenario's ``platform:`` section; ``ports.py`` says what a kind is and adds.
"""

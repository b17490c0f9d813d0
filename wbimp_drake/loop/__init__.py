"""The closed loop as one Diagram: building it, its rest state, simulating it."""

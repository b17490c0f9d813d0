"""The controllers of the paper: admittance (3), whole-body impedance (11)-(17), TCP commands."""

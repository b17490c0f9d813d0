"""Platform models between the admittance and the plant: ideal, lag, type (1,2)."""

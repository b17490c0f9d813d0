"""Scenario files: the dataclass schema, loading with Drake's yaml tools, overrides."""

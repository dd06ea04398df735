"""The registered methods: each module or package here registers itself in
harness.kernel.catalog.METHODS (found by discovery), as a "module:Class" string with its
settings dataclass, the single source of its defaults. Its `__init__` (or module) must stay
light: torch and the like are imported only by the implementation a run names."""

# Modules here that are code the methods share, not methods: discovery does not import them
# (standardise imports torch, which listing the methods must not).
HELPERS = ("settings", "standardise", "mlflow_models")

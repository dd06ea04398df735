"""Simulator adapters behind one contract (harness.kernel.sim.SimAdapter), one package per
simulator. Each package's `__init__` registers its adapter in harness.kernel.catalog.SIMS as
a "module:Class" string, with its engine settings dataclass, and imports no engine: the
harness finds the packages here by discovery and loads only the one a run names.
"""

"""The kernel: what every other layer stands on, and nothing else.

Types that cross module boundaries, rigid-body geometry, simulator-agnostic scene
descriptions, the simulator contract (`sim.SimAdapter`), the registries and the realism
profile. The kernel imports nothing from the layers above it; its registries name what it
does not import as "module:attribute" strings (see docs/design.md, "Layers").
"""

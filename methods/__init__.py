"""Registered methods. `reference` is the frozen contact-blind base policy alone."""

from harness.registry import Registry

METHODS = Registry("method", {
    "reference": "methods.reference:FrozenReference",
    "expert": "methods.reference:ScriptedExpert",
    "vitar": "methods.vitar.method:ViTaR",
})

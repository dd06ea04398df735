"""ViTaR (`method=vitar`): structured residual dictionary, restored-state branch groups, EGM
and RAM, frozen and deployed over the base (README.md beside this file)."""

from harness.kernel.catalog import METHODS

METHODS.register("vitar", "methods.vitar.method:ViTaR",
                 settings="methods.vitar.settings:ViTaRConfig")

"""Imitation baselines trained on the expert's demonstrations (harness.runtime.records.demos):
`method=act` (ACT, Zhao et al. 2023; `method.tactile=true` is "ACT + tactile encoder") and
`method=tactile_vla` (a Tactile-VLA-style fusion policy). README.md beside this file."""

from harness.kernel.catalog import METHODS

METHODS.register("act", "methods.imitation.method:ACT",
                 settings="methods.imitation.settings:ACTConfig")
METHODS.register("tactile_vla", "methods.imitation.method:TactileVLA",
                 settings="methods.imitation.settings:TactileVLAConfig")

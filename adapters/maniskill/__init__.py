"""SAPIEN 3 / ManiSkill3 adapter (`sim=maniskill`): CPU PhysX, ManiSkill3's Panda. Engine
notes in README.md beside this file."""

from harness.kernel.catalog import SIMS

SIMS.register("maniskill", "adapters.maniskill.adapter:ManiSkillAdapter",
              settings="adapters.maniskill.settings:ManiSkillSettings")

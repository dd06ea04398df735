"""robosuite 1.5 / MuJoCo adapter (`sim=robosuite`): robosuite's Panda, MuJoCo physics.
Engine notes in README.md beside this file."""

from harness.kernel.catalog import SIMS

SIMS.register("robosuite", "adapters.robosuite.adapter:RobosuiteAdapter",
              settings="adapters.robosuite.settings:RobosuiteSettings")

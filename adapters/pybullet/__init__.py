"""PyBullet adapter (`sim=pybullet`): the embedded default simulator. Engine notes in
README.md beside this file."""

from harness.kernel.catalog import SIMS

SIMS.register("pybullet", "adapters.pybullet.adapter:PyBulletAdapter",
              settings="adapters.pybullet.settings:PyBulletSettings")

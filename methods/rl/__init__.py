"""Direct RL over ViTaR's residual interface (`method=ppo_option`, `method=sac_residual`):
the paper's RL comparison, over the same frozen base, dictionary, bounds, decision points,
intervention length and safety stops (README.md beside this file). Light on purpose: SB3
and torch are imported only by methods.rl.method, when a run names one of them."""

from harness.kernel.catalog import METHODS

METHODS.register("ppo_option", "methods.rl.method:PPOOption",
                 settings="methods.rl.settings:PPOOptionConfig")
METHODS.register("sac_residual", "methods.rl.method:SACResidual",
                 settings="methods.rl.settings:SACResidualConfig")

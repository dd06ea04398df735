"""`base=openpi`: a frozen base behind openpi's websocket policy protocol (pi0, pi0.5 and
their fine-tunes are served this way), and `harness serve-base protocol=openpi`, which
serves the harness's own bases in it. `mapping` turns an observation into openpi's keys
and its actions back into a chunk, `client` is the base, `server` the stand-in."""

from harness.kernel.catalog import BASES

# by name: listing the bases imports neither openpi-client nor websockets
BASES.register("openpi", "harness.bases.openpi.client:OpenpiBase",
               "harness.bases.openpi.mapping:OpenpiSettings")

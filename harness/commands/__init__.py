"""The commands, on top of everything: `harness run|trials|parity|gallery|tactile|ablations|
list|config|ui` (cli.py dispatches; config.py composes every command's config with Hydra)."""

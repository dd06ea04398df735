"""ViTaR's own commands, found by name like harness/commands/: `harness stability`,
`harness multiscale` (the two diagnostic protocols of the paper's Supplementary, on a
finished run) and `harness ablations` (its ablations, each a tracked run)."""

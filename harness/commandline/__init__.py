"""The command line's plumbing, below every command: how a command is declared (`command`),
its overrides composed with Hydra (`compose`), the settings and checks commands share
(`settings`), stamped pages (`publish`) and finding the commands (`discovery`)."""

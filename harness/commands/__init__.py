"""The commands: each module here is `harness <its name>` (underscores as hyphens), found by
name (harness.commandline.discovery) and declaring COMMAND. A module here is a command;
what two commands share lives below them (harness.pipeline, harness.commandline)."""

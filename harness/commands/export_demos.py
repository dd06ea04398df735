"""`harness export-demos`: a demonstrations file (the robomimic-layout HDF5 a run records
in its dataset cache) written out in LeRobotDataset v3.0's layout, for LeRobot users.

    harness export-demos demos=runs/datasets/demos_lift_can_<hash>.hdf5 out=exports/lift_can
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.settings import CommandSettings


@dataclass
class ExportConfig(CommandSettings):
    demos: str = ""  # an .hdf5 file of harness.runtime.records.demos
    out: str = ""  # the LeRobot dataset folder to write (replaced if it exists)
    format: str = "lerobot"

    def validate(self) -> None:
        super().validate()
        self.check_choice("format", ("lerobot",))
        if not self.demos or not Path(self.demos).is_file():
            raise UsageError(f"demos must name a demonstrations file (.hdf5), got "
                             f"{self.demos!r}")
        if not self.out:
            raise UsageError("out must name the folder to write the dataset to")


def run_export(cfg: ExportConfig, echo=print) -> int:
    from harness.runtime.records.lerobot import export_lerobot

    root = export_lerobot(Path(cfg.demos), Path(cfg.out))
    echo(f"LeRobotDataset v3.0: {root}")
    return 0


COMMAND = Command("demonstrations in LeRobotDataset v3.0's layout\n"
                  "(demos=<file.hdf5> out=<folder>)", run_export, ExportConfig)

# The paper's physical-robot study, run in simulation under the physical realism profile
# (10 Hz control, 30 Hz sensing, actuation latency, sensor noise; suites/realism/physical.yaml)
# with the 20-trial protocol. `harness trials suite=physical methods=[...]` runs it the way
# a real robot would be run: methods interleaved in a seeded random order, a verdict and a
# note per trial, optionally entered by an operator.
name: physical
description: The three physical-robot tasks of the paper, 20-trial protocol, physical profile
kind: physical
episodes_per_task: 20
realism: physical
tasks: [insert_hole, lift_bottle_physical, wipe_board]

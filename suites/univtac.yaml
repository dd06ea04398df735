# The UniVTAC suite as ported to this harness (rigid-body CPU simulators; see
# ../shared/design/TASKS.md). The paper's seven tasks; the ones ported so far are listed.
name: univtac
description: Contact-rich visuo-tactile tasks of the UniVTAC benchmark, 100-episode protocol
kind: simulated
episodes_per_task: 100
tasks: [lift_can, insert_tube]

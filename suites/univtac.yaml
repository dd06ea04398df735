# The UniVTAC suite as ported to this harness (rigid-body CPU simulators; each task's
# docstring says how it departs from UniVTAC's): the paper's seven tasks, 100-episode
# protocol, the ideal (nominal) robot.
name: univtac
description: Contact-rich visuo-tactile tasks of the UniVTAC benchmark, 100-episode protocol
kind: simulated
episodes_per_task: 100
realism: nominal
tasks: [lift_bottle, pull_out_key, lift_can, put_bottle, insert_HDMI, insert_tube, grasp_classify]

# The nightly regression suite (`harness nightly`): three tasks whose reference depends most
# on its perception (insertion, placing, pulling), so a worse base shows in few episodes.
# 20 per task is what the paired test needs to call a reference with doubled perception
# noise REGRESSED (pooled exact McNemar on 60 matched starts); harness/conf/nightly.yaml
# gives the slower learned methods fewer, where an unchanged method is still caught
# exactly ("identical").
name: nightly
description: Nightly regression suite, three perception-sensitive tasks
kind: simulated
episodes_per_task: 20
realism: nominal
tasks: [insert_tube, put_bottle, pull_out_key]

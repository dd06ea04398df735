"""One episode and what it is made of: `rollout` (base chunk -> method -> clip -> execute ->
judge), the APIs it is given (`method_api`, `base_api`), the simulator it runs on
(`simulator`), what a policy perceives (`perception`), contact events (`events`),
restored-state branches (`branches`), the privileged expert (`expert`), suites and seeds
(`protocol`), and the fingerprint of the code all this is (`fingerprint`)."""

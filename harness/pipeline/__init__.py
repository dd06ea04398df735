"""A run in phases and what a command needs to make one: the validated plan (`plan`), the
run folder's state (`state`), the phases (`phases.Run`: prepare, train, evaluate, extras,
finish) and what they keep (`training`, `matched`, `videos`, `summary`), and finding a
finished run again (`lookup`)."""

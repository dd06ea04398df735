# A few episodes per task: keeps every suite tested end to end in seconds.
name: smoke
episodes: 3

# Local worker processes; null workers = one per core.
name: processes
workers: null

name: serial
workers: 1

# Every experiment in this process.
name: serial
workers: 1

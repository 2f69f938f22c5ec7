# A pool of worker processes; results are identical to serial for the same seed.
name: process
workers: 2

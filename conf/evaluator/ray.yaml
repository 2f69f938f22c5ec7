# Experiments on Ray actors (pip install -e ".[ray]"); results identical to serial for the same seed.
#   pgrc evaluator=ray                                  a private Ray instance on this machine
#   pgrc evaluator=ray evaluator.address=auto           the cluster started with `ray start --head`
#   pgrc evaluator=ray evaluator.address=ray://HOST:10001
# Options (pgrc.ray_evaluator.RayEvaluator.Options): address, num_cpus, workers, cpus_per_worker,
# timeout_s, retries, start_timeout_s. See docs/cluster.md.
name: ray

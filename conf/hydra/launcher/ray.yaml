# A Ray cluster: `python -m pipeline.sweep -m hydra/launcher=ray hydra.launcher.ray.init.address=HOST:PORT ...`
# (address null starts a local Ray instance). One CPU per job by default. Self-contained: this file
# shadows the plugin's own `ray` config, so it cannot list that one in its defaults.
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null
    # the plugin otherwise sets 75 MB, which ray.init rejects when joining a running cluster
    object_store_memory: null
  remote:
    num_cpus: 1

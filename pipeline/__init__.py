"""tremor-exo: IMU recordings -> reference trajectories -> simulated tremor + exoskeleton -> TD7 controller -> evaluation."""

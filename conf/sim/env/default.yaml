# The environment (pipeline/sim/env_config.py EnvConfig; layouts in pipeline/sim/observation.py,
# reward terms in pipeline/sim/reward.py, action modes in pipeline/sim/actions.py).
tremor_axes: EFE          # default tremor case: axes of [SFE, SAA, SEIR, EFE, FPS, WFE, WRUD] joined by '-'
assignment: random        # recordings → envs: random (training) | cyclic | fixed (evaluation)
max_deviation_deg: 360.0  # guard: a deviation beyond this (or non-finite) ends the episode (terminated)
slow_torque_hz: 1.0       # cutoff of the first-order low-pass of the exoskeleton torque (reward drift, obs slow_torque)
action: force             # force: one per cable (the paper's) | torque: joint torques on the tremor axes, allocated
allocation_iterations: 30  # projected-gradient iterations of that allocation (torque actions)
axis_balance: 1.0         # γ of every allocation (baselines, residual base, torque actions): tremor axis i's squared
                          # residual weighs (τ_ref/τ_max,i)^(2γ); 1: relative to its own tremor, 0: in N·m
residual: none            # none | classical (sensor obs.) | predictive (paper obs.) | baseline (the mode's): action = residual on it
residual_scale: 0.5       # ρ: the command is the baseline's action + ρ × the policy's (force actions, in [−1, 1])
residual_tremor_ref: 0.0  # N·m; > 0: ρ is per this much tremor, × the case's largest peak tremor torque (0: fixed ρ)
observation:
  mode: paper             # paper | sensor
  force_history: 3        # samples of delivered cable force
  tremor_history: 6       # samples of tremor torque (paper mode; the paper's 80-value layout uses 3)
  pose_history: 2         # poses of cable lengths and joint positions (paper mode)
  sensor_history: 4       # samples of measured joint angles and rates (sensor mode)
  angle_noise_deg: 0.5    # 1σ IMU joint-angle noise, deg
  rate_noise: 0.02        # 1σ IMU joint-rate noise, rad/s
  slow_torque: true       # observe the low-passed exoskeleton torque (as K⁻¹·s in deg): the drift term's state
  tremor_estimate: true   # sensor mode: the tremor torque the device estimates from its IMUs and load cells (history tremor_history)
reward:                   # pipeline/sim/reward.py
  form: relative          # relative: each case against its own tremor (ours) | paper: eq. 12–17, repaired
  relative:               # per step: suppression − drift − unwanted − force − smooth, each against the free twin
    w_suppression: 1.0    # mean over the tremor axes of 1 − y²/σ², y the tremor-band deviation, σ² the twin's
    suppression_clip: 3.0 # a step's suppression on an axis is at least −3 (amplification bounded)
    band_hz: [3.0, 13.0]  # the tremor band of y (the evaluation's)
    w_drift: 1.0          # Σ_j (v_j/d_0)², v the low-passed deviation (the evaluation's voluntary deviation)
    drift_scale_deg: 30.0 # d_0, deg
    w_unwanted: 0.0       # exo torque² on the other axes / the case's mean-square tremor torque
    w_force: 0.05         # mean force / F_max
    w_smooth: 0.05        # mean (second difference of force / 2 F_max)²
  paper:                  # eq. 12's terms; force/unwanted weights and s_u depart from the paper's
    w_axis: 0.5           # (0.05, 0.5, 2.5 N·m: experiment=paper), see pipeline/sim/reward_paper.py
    w_torque: 0.9
    w_force: 0.25
    w_smooth: 0.05
    w_unwanted: 1.0
    torque_eps: 0.05      # ε of r_torque, fraction of the axis's maximum tremor torque
    unwanted_scale: 0.25  # N·m of torque on non-tremor axes that costs (1 − 1/e) of w_unwanted
    w_drift: 1.0          # ours: slow (low-passed) exoskeleton torque as static deviation K⁻¹·s (0: experiment=paper)
    drift_scale_deg: 2.0  # d_0, deg of that deviation that costs (1 − 1/e) of w_drift
  drift: torque           # the paper form's drift: torque (K⁻¹ of the low-passed exo torque) | deviation (the low-passed deviation)

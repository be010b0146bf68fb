# Generated from conf/ by `python -m pipeline.config`; DVC rewrites it on `dvc exp run`.
data:
  subjects: [virtual_01, virtual_02, virtual_03]
ingest:
  target_rate_hz: null
  antialias: true
  validation:
    max_gap_s: 0.1
    rate_tolerance: 0.05
    min_samples: 20
    saturation: {min_run: 4, range_fraction: 0.999, min_acc_rail_m_s2: 19.0, min_gyr_rail_rad_s: 2.0}
    rest: {gyro_threshold_rad_s: 0.15, min_rest_s: 0.5, acc_tolerance_m_s2: 1.0}
    gyro_units: {max_rate_rad_s: 35.0, lowpass_hz: 2.0, min_path_deg: 10.0, ratio_limit: 7.6}
fusion: {use_magnetometer: true, correction_rate: 25.0, gyro_noise: 0.003, bias_walk: 2.0e-05, acc_lowpass_time: 3.0,
  acc_noise: 0.01, mag_noise: 0.1, mag_norm_gate: 0.1, mag_dip_gate_deg: 5.0, mag_undisturbed_time: 0.0,
  mag_innovation_gate_deg: 45.0, mag_reference_time: 1.0, rest_filter_time: 0.5, rest_gyro: 0.035, rest_acc: 0.5,
  rest_bias_max: 0.035, rest_time: 0.5, rest_noise: 0.012, tilt_init_std_deg: 5.0, heading_init_std_deg: 10.0,
  bias_init_std: 0.02, smoother: rts}
reference:
  rate_hz: 40.0
  source: auto
  heading: auto
  lowpass_hz: 8.0
  calibration: {static_max_s: 1.0, static_min_s: 0.2, static_gyro_rad_s: 0.2, functional: true, max_axial_deg: 30.0,
    outlier_deg: 10.0, drift_correction: true}
tremor:
  band_hz: [3.0, 13.0]
  min_duration_s: 3.0
  welch_segment_s: 4.0
  frequency_step_hz: 0.02
  fundamental_halfwidth_hz: 1.0
  harmonic_search_hz: 0.6
  active_fraction: 0.2
  active_erode_s: 0.5
  min_amplitude_deg: 0.4
  min_peak_ratio: 10.0
  spectrum_max_hz: 20.0
  envelope_step_s: 0.25
  wrist:
    window_s: 4.0
    rest_band_hz: [0.5, 3.0]
    rest_max_power_deg2_s2: 50.0
    gravity_lowpass_hz: 1.0
    rest_max_tilt_deg: 10.0
    edge_guard_hz: 1.0
    envelope_pad_s: 2.0
    modulation_min_s: 8.0
    modulation_band_hz: [0.05, 1.5]
sim:
  exo:
    name: cuff
    cables:
    - name: elbow_front
      anchor_body: upper_arm
      anchor: [0.085, -0.475, 1.05]
      attachment_body: forearm_cuff
      attachment: [0.0902, -0.475, 0.5999]
      f_max: 20.0
      via: []
    - name: elbow_back
      anchor_body: upper_arm
      anchor: [-0.065, -0.475, 1.05]
      attachment_body: forearm_cuff
      attachment: [-0.0598, -0.475, 0.5999]
      f_max: 40.0
      via:
      - body: upper_arm
        point: [-0.04, -0.475, 0.83]
      - body: forearm_cuff
        point: [-0.04, -0.475, 0.81]
    - name: shoulder_front_upper
      anchor_body: torso
      anchor: [0.15, -0.275, 1.2]
      attachment_body: upper_arm
      attachment: [0.085, -0.475, 1.1]
      f_max: 40.0
      via: []
    - name: shoulder_back_upper
      anchor_body: torso
      anchor: [-0.15, -0.275, 1.2]
      attachment_body: upper_arm
      attachment: [-0.065, -0.475, 1.1]
      f_max: 40.0
      via: []
    - name: shoulder_front_lower
      anchor_body: torso
      anchor: [0.15, -0.275, 1.0]
      attachment_body: upper_arm
      attachment: [0.085, -0.475, 1.0]
      f_max: 40.0
      via: []
    - name: shoulder_lateral
      anchor_body: torso
      anchor: [0.01, -0.7, 1.38]
      attachment_body: upper_arm
      attachment: [0.01, -0.55, 1.05]
      f_max: 40.0
      via: []
    - name: shoulder_back_lower
      anchor_body: torso
      anchor: [-0.15, -0.275, 1.0]
      attachment_body: upper_arm
      attachment: [-0.065, -0.475, 1.0]
      f_max: 40.0
      via: []
  env:
    tremor_axes: EFE
    assignment: random
    max_deviation_deg: 360.0
    slow_torque_hz: 1.0
    action: force
    allocation_iterations: 30
    axis_balance: 1.0
    residual: none
    residual_scale: 0.5
    residual_tremor_ref: 0.0
    observation: {mode: paper, force_history: 3, tremor_history: 6, pose_history: 2, sensor_history: 4,
      angle_noise_deg: 0.5, rate_noise: 0.02, slow_torque: true, tremor_estimate: true}
    reward:
      form: relative
      relative:
        w_suppression: 1.0
        suppression_clip: 3.0
        band_hz: [3.0, 13.0]
        w_drift: 1.0
        drift_scale_deg: 30.0
        w_unwanted: 0.0
        w_force: 0.05
        w_smooth: 0.05
      paper: {w_axis: 0.5, w_torque: 0.9, w_force: 0.25, w_smooth: 0.05, w_unwanted: 1.0, torque_eps: 0.05,
        unwanted_scale: 0.25, w_drift: 1.0, drift_scale_deg: 2.0}
      drift: torque
  dt: 0.025
  body: {mass: 81.5, hand_length: 0.19}
  anatomy:
    inertia:
    - [0.269, 0.0, 0.0, 0.076, 0.0, 0.0, -0.014]
    - [0.0, 0.196, 0.083, 0.0, -0.002, 0.009, 0.0]
    - [0.0, 0.083, 0.079, 0.0, 0.0, 0.011, 0.0]
    - [0.076, 0.0, 0.0, 0.076, 0.0, 0.0, -0.012]
    - [0.0, -0.002, 0.0, 0.0, 0.002, 0.0, 0.0]
    - [0.0, 0.009, 0.011, 0.0, 0.0, 0.003, 0.0]
    - [-0.014, 0.0, 0.0, -0.012, 0.0, 0.0, 0.003]
    damping:
    - [0.756, 0.184, 0.02, 0.187, 0.0, 0.0, 0.0]
    - [0.184, 0.383, 0.267, 0.0, 0.0, 0.0, 0.0]
    - [0.02, 0.267, 0.524, 0.0, 0.0, 0.0, 0.0]
    - [0.187, 0.0, 0.0, 0.607, 0.0, 0.0, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.021, 0.001, 0.008]
    - [0.0, 0.0, 0.0, 0.0, 0.001, 0.028, -0.003]
    - [0.0, 0.0, 0.0, 0.0, 0.008, -0.003, 0.082]
    stiffness:
    - [10.8, 2.626, 0.279, 2.67, 0.0, 0.0, 0.0]
    - [2.626, 5.468, 3.821, 0.0, 0.0, 0.0, 0.0]
    - [0.279, 3.821, 7.486, 0.0, 0.0, 0.0, 0.0]
    - [2.67, 0.0, 0.0, 8.67, 0.0, 0.0, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.756, 0.018, 0.291]
    - [0.0, 0.0, 0.0, 0.0, 0.018, 0.992, -0.099]
    - [0.0, 0.0, 0.0, 0.0, 0.291, -0.099, 2.92]
  tremor:
    max_torque: [10.0, 5.0, 2.5, 5.0, 5.0, 0.5, 0.5]
    noise_std: 0.1
    source: generic
    test_source: ''
    patient: ''
    patient_dir: processed/tremor
    patient_axes: ''
    patient_train:
      frequency_hz: 0.25
      amplitude: [0.8, 1.25]
      harmonic_db: 3.0
      modulation_depth: 0.1
      modulation_hz: 0.05
    patient_test:
      frequency_hz: 0.5
      amplitude: [0.6, 1.5]
      harmonic_db: 6.0
      modulation_depth: 0.2
      modulation_hz: 0.1
  randomisation:
    train:
      anatomy_scale: [0.9, 1.1]
      precision: [0.97, 1.03]
      shift: [0.0, 0.02]
      f1: [4.0, 6.0]
      f2: [8.0, 12.0]
      amplitude: [0.1, 1.0]
      a1_db: [-5.0, 0.0]
      a2_db: [-20.0, -10.0]
      modulation_depth: [0.0, 0.0]
      modulation_hz: [0.0, 0.0]
    test:
      anatomy_scale: [0.875, 1.125]
      precision: [0.96, 1.04]
      shift: [0.0, 0.025]
      f1: [3.75, 6.25]
      f2: [7.5, 12.5]
      amplitude: [0.05, 1.05]
      a1_db: [-5.0, 0.0]
      a2_db: [-20.0, -10.0]
      modulation_depth: [0.0, 0.0]
      modulation_hz: [0.0, 0.0]
    beyond:
      anatomy_scale: [0.85, 1.15]
      precision: [0.94, 1.06]
      shift: [0.0, 0.035]
      f1: [3.5, 6.5]
      f2: [7.0, 13.0]
      amplitude: [0.05, 1.2]
      a1_db: [-5.0, 0.0]
      a2_db: [-20.0, -10.0]
      modulation_depth: [0.0, 0.0]
      modulation_hz: [0.0, 0.0]
agent: {zs_dim: 32, encoder_hidden: 32, critic_hidden: 32, actor_hidden: 32, lr: 0.001, weight_decay: 0.0,
  discount: 0.5, target_update_interval: 250, policy_update_interval: 2, updates_per_transition: 0.25,
  lap_alpha: 0.4, lap_min_priority: 1.0, buffer_size: 1000000, batch_size: 128, per_group_replay: false,
  group_capacity: 250000, batch_per_group: 128, exploration_noise: 0.1, noise_type: gaussian, pink_beta: 1.0,
  target_policy_noise: 0.2, target_noise_clip: 0.5, noise_decay: false, start_steps: 4000, bc_weight: 3.0,
  bc_anneal_steps: 0, bc_floor: 0.0, demo_noise: 0.1, use_checkpoints: false, checkpoint_reset_weight: 0.9,
  steps_before_checkpointing: 750000, max_eps_early: 1, max_eps_late: 20}
train:
  seeds: [0, 1, 2]
  steps: 120000
  num_envs: 16
  checkpoint_every: 20000
  log_every: 4000
  threads: 1
  device: auto
  subjects: [virtual_01]
  fallback_subjects: [endrei2025, virtual_01]
  reference_dir: processed/reference
  ranges: train
  assignment: cyclic
  teacher: oracle
  teacher_drift_weight: 0.05
  generic_baseline: false
evaluate:
  episodes_per_recording: 2
  controllers: [td7, none, oracle, classical]
  seed: 10000
  ranges: test
  tremor_band_hz: [3.0, 13.0]
  voluntary_cutoff_hz: 2.0
  welch_segment: 128
  plot_episode: 0
  bootstrap_reps: 2000
  gif_frames: 80
  gif_width: 640
  gif_height: 480
  gif_fps: 20
study:
  observations: []
  cases: [SFE, SAA, SEIR, EFE, SFE-SAA, SFE-SEIR, SFE-EFE, SAA-SEIR, SAA-EFE, SEIR-EFE, SFE-SAA-SEIR,
    SFE-SAA-EFE, SFE-SEIR-EFE, SAA-SEIR-EFE, SFE-SAA-SEIR-EFE]
  workers: 2
  animate: false
  beyond: true
cases: [EFE]

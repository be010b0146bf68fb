defaults:
  # actuator layout (conf/sim/exo/): cuff, ours (the paper's with a guided 40 N extensor and the elbow
  # cables on a forearm cuff: docs/model.md §3.4); paper, the authors' (experiment=paper)
  - exo: cuff
  - env: default
  - _self_

# Physics of the arm-tremor-exoskeleton simulation (docs/model.md §1-4); typed: pipeline.sim.physics.
dt: 0.025  # s, control and simulation step (40 Hz)

body:
  mass: 81.5  # kg; segment masses are Plagenhoef's fractions of it (URDF only)
  hand_length: 0.19  # m, wrist to fingertip (assumed; not in the paper)

# I q'' + D q' + K q = tau (Davidson & Charles 2017), joints [SFE, SAA, SEIR, EFE, FPS, WFE, WRUD]
anatomy:
  inertia:  # kg m^2
    - [0.269, 0.0, 0.0, 0.076, 0.0, 0.0, -0.014]
    - [0.0, 0.196, 0.083, 0.0, -0.002, 0.009, 0.0]
    - [0.0, 0.083, 0.079, 0.0, 0.0, 0.011, 0.0]
    - [0.076, 0.0, 0.0, 0.076, 0.0, 0.0, -0.012]
    - [0.0, -0.002, 0.0, 0.0, 0.002, 0.0, 0.0]
    - [0.0, 0.009, 0.011, 0.0, 0.0, 0.003, 0.0]
    - [-0.014, 0.0, 0.0, -0.012, 0.0, 0.0, 0.003]
  damping:  # N m s/rad
    - [0.756, 0.184, 0.020, 0.187, 0.0, 0.0, 0.0]
    - [0.184, 0.383, 0.267, 0.0, 0.0, 0.0, 0.0]
    - [0.020, 0.267, 0.524, 0.0, 0.0, 0.0, 0.0]
    - [0.187, 0.0, 0.0, 0.607, 0.0, 0.0, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.021, 0.001, 0.008]
    - [0.0, 0.0, 0.0, 0.0, 0.001, 0.028, -0.003]
    - [0.0, 0.0, 0.0, 0.0, 0.008, -0.003, 0.082]
  stiffness:  # N m/rad
    - [10.80, 2.626, 0.279, 2.670, 0.0, 0.0, 0.0]
    - [2.626, 5.468, 3.821, 0.0, 0.0, 0.0, 0.0]
    - [0.279, 3.821, 7.486, 0.0, 0.0, 0.0, 0.0]
    - [2.670, 0.0, 0.0, 8.670, 0.0, 0.0, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.756, 0.018, 0.291]
    - [0.0, 0.0, 0.0, 0.0, 0.018, 0.992, -0.099]
    - [0.0, 0.0, 0.0, 0.0, 0.291, -0.099, 2.920]

tremor:
  max_torque: [10.0, 5.0, 2.5, 5.0, 5.0, 0.5, 0.5]  # N m per axis, the peak at amplitude 1
  noise_std: 0.1  # white noise std relative to the RMS of the two harmonics
  # generic: episodes drawn from the randomisation ranges below; patient: around the tremor the
  # tremor stage identified for `patient` (processed/tremor/<patient>.json, docs/tremor.md), each
  # axis's torque the patient's times `amplitude` (joint path: the identified peak torque; wrist
  # path: the fundamental's torque that gives the recorded wrist rate, docs/model.md §4.2); the case
  # `auto` is the patient's tremor axes
  source: generic
  test_source: ""  # the evaluation's (test ranges') source; empty: source
  patient: ""  # the subject whose tremor the patient source uses (experiment=patient: virtual_02)
  patient_dir: processed/tremor
  patient_axes: ""  # a wrist-only patient's tremor axes for case auto, e.g. EFE-FPS; empty: sim.env.tremor_axes
  # Hz, factor, dB; the amplitude modulation's depth and Hz (where the patient's tremor is modulated)
  patient_train: {frequency_hz: 0.25, amplitude: [0.8, 1.25], harmonic_db: 3.0, modulation_depth: 0.1, modulation_hz: 0.05}
  patient_test: {frequency_hz: 0.5, amplitude: [0.6, 1.5], harmonic_db: 6.0, modulation_depth: 0.2, modulation_hz: 0.1}

# Per-episode [low, high] ranges (docs/model.md §4); shift is |shift| per axis (m), random sign.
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
    modulation_depth: [0.0, 0.0]  # the tremor's amplitude modulation depth (0: none; a wrist patient's)
    modulation_hz: [0.0, 0.0]  # ... and its frequency, Hz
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
  # wider than test on every physical and tremor range: how a controller degrades beyond what it was
  # tested on (the study's "beyond the test ranges" evaluation, study.beyond)
  beyond:
    anatomy_scale: [0.8, 1.2]
    precision: [0.94, 1.06]
    shift: [0.0, 0.035]
    f1: [3.5, 6.5]
    f2: [7.0, 13.0]
    amplitude: [0.05, 1.2]
    a1_db: [-5.0, 0.0]
    a2_db: [-20.0, -10.0]
    modulation_depth: [0.0, 0.0]
    modulation_hz: [0.0, 0.0]

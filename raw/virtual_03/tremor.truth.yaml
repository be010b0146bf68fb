generator: python -m pipeline.imu.virtual_wrist --seed 3
frequency_hz: 5.0
harmonic_hz: 10.0
harmonic_ratio_angle: 0.15
harmonic_ratio_rate: 0.3
modulation_depth: 0.3
modulation_hz: 0.2
joint_peak_amplitude_deg: {EFE: 0.8, FPS: 2.0}
peak_amplitude_deg: 2.1541
amplitude_deg: 2.1369
amplitude_deg_s: 67.133
window_s: 4.0
recordings:
  rest_1:
    task: rest
    take: 1
    duration_s: 32.0
    amplitude_deg: 2.1461
    amplitude_deg_s: 67.421
    segments:
    - {start_s: 0.0, end_s: 16.0, activity: rest, tremor: true}
    - {start_s: 16.0, end_s: 24.0, activity: rest, tremor: false}
    - {start_s: 24.0, end_s: 32.0, activity: rest, tremor: true}
    windows:
      at_rest: [true, true, true, true, true, true, true, true]
      tremor: [true, true, true, true, false, false, true, true]
  rest_2:
    task: rest
    take: 2
    duration_s: 28.0
    amplitude_deg: 2.1599
    amplitude_deg_s: 67.855
    segments:
    - {start_s: 0.0, end_s: 8.0, activity: rest, tremor: false}
    - {start_s: 8.0, end_s: 28.0, activity: rest, tremor: true}
    windows:
      at_rest: [true, true, true, true, true, true, true]
      tremor: [false, false, true, true, true, true, true]
  posture:
    task: posture
    take: null
    duration_s: 36.0
    amplitude_deg: 2.1539
    amplitude_deg_s: 67.666
    segments:
    - {start_s: 0.0, end_s: 4.0, activity: rest, tremor: true}
    - {start_s: 4.0, end_s: 8.0, activity: move, tremor: false}
    - {start_s: 8.0, end_s: 28.0, activity: posture, tremor: true}
    - {start_s: 28.0, end_s: 32.0, activity: move, tremor: false}
    - {start_s: 32.0, end_s: 36.0, activity: rest, tremor: true}
    windows:
      at_rest: [true, false, true, true, true, true, true, false, true]
      tremor: [true, false, true, true, true, true, true, false, true]
  drinking:
    task: drinking
    take: null
    duration_s: 40.0
    amplitude_deg: 2.0776
    amplitude_deg_s: 65.269
    segments:
    - {start_s: 0.0, end_s: 8.0, activity: rest, tremor: true}
    - {start_s: 8.0, end_s: 20.0, activity: move, tremor: false}
    - {start_s: 20.0, end_s: 28.0, activity: rest, tremor: true}
    - {start_s: 28.0, end_s: 36.0, activity: move, tremor: false}
    - {start_s: 36.0, end_s: 40.0, activity: rest, tremor: true}
    windows:
      at_rest: [true, true, false, false, false, true, true, false, false, true]
      tremor: [true, true, false, false, false, true, true, false, false, true]

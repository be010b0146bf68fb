# Reference stage: fused orientations (or imported truth angles) -> joint-angle references at the
# simulation rate (pipeline/imu/reference.py: ReferenceConfig, its types and checks; the values live here).
rate_hz: 40.0          # output rate = simulation step rate, Hz
source: auto           # auto (subject.yaml's reference_source) | imu | truth
heading: auto          # auto: magnetometer if the filters used it and there is a torso sensor, else static_pose
lowpass_hz: 8.0        # zero-phase low-pass of IMU joint angles before resampling (<= rate_hz / 2); 0 = off
calibration:
  static_max_s: 1.0        # longest static window used at each end of a recording, s
  static_min_s: 0.2        # an end window shorter than this is not used (no drift correction), s
  static_gyro_rad_s: 0.2   # |gyro - bias| of every sensor below this counts as static, rad/s
  functional: true         # find "forward" from the plane of shoulder flexion
  max_axial_deg: 30.0      # the functional correction is kept within this, deg
  outlier_deg: 10.0        # a take whose mounting differs more from the others' mean is left out, deg
  drift_correction: true   # static_pose: interpolate each heading between start and end windows

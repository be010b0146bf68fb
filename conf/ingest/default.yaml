# Ingest: validation of raw recordings and resampling (pipeline/imu/ingest.py: IngestConfig).
target_rate_hz: null   # resample every subject to this rate (Hz); null keeps each subject's own rate
antialias: true        # zero-phase low-pass at 0.8 x the new Nyquist before downsampling
validation:
  max_gap_s: 0.1       # longest allowed interval between two samples, s
  rate_tolerance: 0.05 # allowed relative difference of the measured (median) and declared rate
  min_samples: 20      # shortest accepted recording, samples
  saturation:
    min_run: 4            # consecutive identical samples at a column's max or min = flat-topped rail
    range_fraction: 0.999 # |value| >= fraction x declared acc_range/gyr_range = saturated
    min_acc_rail_m_s2: 19.0  # no accelerometer rail below +-2 g: smaller repeated extremes are not clipping
    min_gyr_rail_rad_s: 2.0  # no gyro rail below +-125 deg/s
  rest:
    gyro_threshold_rad_s: 0.15 # samples turning slower than this count as rest
    min_rest_s: 0.5            # less rest than this: the whole recording's median |acc| is used
    acc_tolerance_m_s2: 1.0    # allowed |median |acc| at rest - 9.81|, m/s^2 (wrong units otherwise)
  gyro_units:
    max_rate_rad_s: 35.0 # 99.9th percentile of |gyro| above this is not a human arm (2000 deg/s)
    lowpass_hz: 2.0      # low-pass of acc and gyro before comparing how far each says the sensor turned
    min_path_deg: 10.0   # less rotation than this (either path): too little to tell
    ratio_limit: 7.6     # gyro path / gravity-direction path beyond this (or below 1/this) = deg/rad mix-up

# Orientation EKF (pipeline/imu/ekf.py, FusionConfig): ONE parameter set for every sensor and rate.
# gyro_noise, bias_walk and mag_noise are the pick on BROAD of bench/fusion.py's search (judged there
# leave-one-trial-out) for the smoothed output (smoother: rts); acc_lowpass_time and the rest
# thresholds are VQF's (Laidig & Seel 2023) but rest_time. Noise levels are densities; angles in rad unless named _deg.
use_magnetometer: true        # heading from the magnetometer where one is recorded
correction_rate: 25.0         # Kalman predict/update rate, Hz (gyro integrated every sample)
gyro_noise: 0.003             # gyro white noise density, rad/s/√Hz
bias_walk: 2.0e-05            # gyro bias random walk, rad/s/√s
acc_lowpass_time: 3.0         # earth-frame low-pass of the specific force, s
acc_noise: 0.01               # low-passed gravity direction noise density, rad/√Hz
mag_noise: 0.1                # heading noise density, rad/√Hz
mag_norm_gate: 0.1            # no heading update while |‖m‖ - m_ref| / m_ref exceeds this ...
mag_dip_gate_deg: 5.0         # ... or the dip departs from the reference by more, deg ...
mag_undisturbed_time: 0.0     # ... and until both have held again for this long, s ...
mag_innovation_gate_deg: 45.0 # ... or the heading innovation exceeds this, deg
mag_reference_time: 1.0       # start of the recording whose field norm and dip are the reference, s
rest_filter_time: 0.5         # rest detection: low-pass time constant of gyro and force, s
rest_gyro: 0.035              # rest: |ω - ω_lp| below this, rad/s ...
rest_acc: 0.5                 # ... and |a - a_lp| below this, m/s² ...
rest_bias_max: 0.035          # ... and every axis of ω_lp below this (the largest bias rest can show), rad/s ...
rest_time: 0.5                # ... for at least this long, s
rest_noise: 0.012             # rest measurement of the bias (allows for body sway), rad/s/√Hz
tilt_init_std_deg: 5.0        # initial 1σ of the inclination, deg
heading_init_std_deg: 10.0    # initial 1σ of the heading (with magnetometer), deg
bias_init_std: 0.02           # initial 1σ of the gyro bias, rad/s
smoother: rts                 # offline: rts (Rauch–Tung–Striebel pass over the filter) | none (causal)

"""IMU data: raw formats, validation, orientation fusion (EKF) and joint angles."""

# Actuator layout of Endrei et al. 2025 (docs/model.md §3); typed: pipeline.sim.exo.ExoLayoutConfig.
# Each cable pulls its attachment (on attachment_body) towards its anchor (on anchor_body), 0..f_max N.
# Points: m, torso frame (x anterior, y left, z up) at the zero pose (arm hanging). Bodies: torso,
# upper_arm, forearm, hand. With straight cables, SAA can be pushed essentially one way (adduction).
name: paper
cables:
  - {name: elbow_front, anchor_body: upper_arm, anchor: [0.085, -0.475, 1.05], attachment_body: forearm, attachment: [0.0902, -0.475, 0.5999], f_max: 20.0, via: []}
  - {name: elbow_back, anchor_body: upper_arm, anchor: [-0.065, -0.475, 1.05], attachment_body: forearm, attachment: [-0.0598, -0.475, 0.5999], f_max: 20.0, via: []}
  - {name: shoulder_front_upper, anchor_body: torso, anchor: [0.15, -0.275, 1.2], attachment_body: upper_arm, attachment: [0.085, -0.475, 1.1], f_max: 40.0, via: []}
  - {name: shoulder_back_upper, anchor_body: torso, anchor: [-0.15, -0.275, 1.2], attachment_body: upper_arm, attachment: [-0.065, -0.475, 1.1], f_max: 40.0, via: []}
  - {name: shoulder_front_lower, anchor_body: torso, anchor: [0.15, -0.275, 1.0], attachment_body: upper_arm, attachment: [0.085, -0.475, 1.0], f_max: 40.0, via: []}
  - {name: shoulder_top, anchor_body: torso, anchor: [0.01, -0.475, 1.39], attachment_body: upper_arm, attachment: [0.01, -0.55, 1.05], f_max: 40.0, via: []}
  - {name: shoulder_back_lower, anchor_body: torso, anchor: [-0.15, -0.275, 1.0], attachment_body: upper_arm, attachment: [-0.065, -0.475, 1.0], f_max: 40.0, via: []}

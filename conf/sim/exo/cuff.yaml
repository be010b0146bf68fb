# paper_plus (the top shoulder cable on a lateral outrigger; the back elbow cable guided over the
# olecranon) with two changes at the elbow.
# - A 40 N actuator for the back (extensor) cable, as the shoulder's: through the guides its lever
#   is 5.0 cm at EFE 0 and 2.8 cm at 90°, so with 20 N it extends ≈ 0.6 N·m against up to 5 N·m of
#   tremor while the front cable flexes several times more; large tremor is cancelled one-sidedly and
#   the exoskeleton's torque keeps a slow part that drags the elbow off its path.
# - Both elbow cables and the olecranon's distal guide on a forearm cuff: a ring on a
# bearing around the proximal forearm that follows elbow flexion but not pronation/supination
# (body forearm_cuff, pipeline/sim/kinematics.py). The cables then exert no FPS torque whatever the
# attachment shifts, where on the forearm itself they twist the very soft FPS (K = 0.756 N m/rad):
# the slow FPS deviation that bounds every controller's interference with voluntary motion on the
# paper's layout (docs/results.md, "Actuator layouts compared").
name: cuff
cables:
  - {name: elbow_front, anchor_body: upper_arm, anchor: [0.085, -0.475, 1.05], attachment_body: forearm_cuff, attachment: [0.0902, -0.475, 0.5999], f_max: 20.0, via: []}
  - name: elbow_back
    anchor_body: upper_arm
    anchor: [-0.065, -0.475, 1.05]
    attachment_body: forearm_cuff
    attachment: [-0.0598, -0.475, 0.5999]
    f_max: 40.0  # the shoulder actuators' 40 N: the guided extensor's lever is short (2.8 cm at EFE 90°)
    via:  # olecranon guides 5 cm behind the elbow centre, 1 cm above (humerus) and below (on the cuff)
      - {body: upper_arm, point: [-0.04, -0.475, 0.83]}
      - {body: forearm_cuff, point: [-0.04, -0.475, 0.81]}
  - {name: shoulder_front_upper, anchor_body: torso, anchor: [0.15, -0.275, 1.2], attachment_body: upper_arm, attachment: [0.085, -0.475, 1.1], f_max: 40.0, via: []}
  - {name: shoulder_back_upper, anchor_body: torso, anchor: [-0.15, -0.275, 1.2], attachment_body: upper_arm, attachment: [-0.065, -0.475, 1.1], f_max: 40.0, via: []}
  - {name: shoulder_front_lower, anchor_body: torso, anchor: [0.15, -0.275, 1.0], attachment_body: upper_arm, attachment: [0.085, -0.475, 1.0], f_max: 40.0, via: []}
  - {name: shoulder_lateral, anchor_body: torso, anchor: [0.01, -0.70, 1.38], attachment_body: upper_arm, attachment: [0.01, -0.55, 1.05], f_max: 40.0, via: []}
  - {name: shoulder_back_lower, anchor_body: torso, anchor: [-0.15, -0.275, 1.0], attachment_body: upper_arm, attachment: [-0.065, -0.475, 1.0], f_max: 40.0, via: []}

# The paper's layout (docs/model.md §3) with two changes, same 7 actuators:
# - the top shoulder cable's anchor moves onto a lateral outrigger of the shoulder frame, 0.225 m
#   outside the shoulder centre: it pulls the lateral upper arm up and out, so SAA can be driven both
#   ways (abduction -6.9 N m at rest, where the paper's top cable gives -0.8 N m against
#   +6.7..+11.4 N m of adduction from the four torso cables);
# - the back elbow cable runs through two guides over the olecranon, so it extends the elbow at
#   every flexion angle (lever 5.0 cm at EFE 0, 2.8 cm at 90 deg); straight, it flexes beyond ~35 deg.
name: paper_plus
cables:
  - {name: elbow_front, anchor_body: upper_arm, anchor: [0.085, -0.475, 1.05], attachment_body: forearm, attachment: [0.0902, -0.475, 0.5999], f_max: 20.0, via: []}
  - name: elbow_back
    anchor_body: upper_arm
    anchor: [-0.065, -0.475, 1.05]
    attachment_body: forearm
    attachment: [-0.0598, -0.475, 0.5999]
    f_max: 20.0
    via:  # olecranon guides 5 cm behind the elbow centre, 1 cm above (humerus) and below (ulna)
      - {body: upper_arm, point: [-0.04, -0.475, 0.83]}
      - {body: forearm, point: [-0.04, -0.475, 0.81]}
  - {name: shoulder_front_upper, anchor_body: torso, anchor: [0.15, -0.275, 1.2], attachment_body: upper_arm, attachment: [0.085, -0.475, 1.1], f_max: 40.0, via: []}
  - {name: shoulder_back_upper, anchor_body: torso, anchor: [-0.15, -0.275, 1.2], attachment_body: upper_arm, attachment: [-0.065, -0.475, 1.1], f_max: 40.0, via: []}
  - {name: shoulder_front_lower, anchor_body: torso, anchor: [0.15, -0.275, 1.0], attachment_body: upper_arm, attachment: [0.085, -0.475, 1.0], f_max: 40.0, via: []}
  - {name: shoulder_lateral, anchor_body: torso, anchor: [0.01, -0.70, 1.38], attachment_body: upper_arm, attachment: [0.01, -0.55, 1.05], f_max: 40.0, via: []}
  - {name: shoulder_back_lower, anchor_body: torso, anchor: [-0.15, -0.275, 1.0], attachment_body: upper_arm, attachment: [-0.065, -0.475, 1.0], f_max: 40.0, via: []}

# Rollin' Justin with the whole null-space stack at a rest state where the
# self-collision avoidance pushes: the right hand 5 cm from the chest (the desired
# pose and the null-space posture there), the tasks summed and projected once
# (hierarchy: single), and a posture stiffness on the arm joints beside the torso
# impedance. Without it no rest state has a pair inside d_0: the base has no
# stiffness, and moving the body away from the hand in the TCP's null space only
# lowers the avoidance's potential (docs/architecture.md, section 2).
#   wbimp polemap diagrams/justin_stack_active.yaml --out out/stack_active_map
extends: justin_stack.yaml
description: "Rollin' Justin, whole stack, at rest with the hand near the chest"
robot:
  # base x, y, theta | torso q1..q4 | right arm q1..q7, the hand-chest pair 0.05 m apart
  posture: [0, 0, 0, 0, -0.3, 0.8, -0.4978, -0.2525, -1.7551, 2.2052, -1.9928, -1.4031, -0.5098, 1.6322]
impedance:
  nullspace:
    hierarchy: single
    # the torso joints as justin.yaml, then the arm's posture stiffness (Nm/rad)
    torso_joints: [torso1_joint, torso2_joint, torso3_joint, right_arm1_joint, right_arm2_joint,
                   right_arm3_joint, right_arm4_joint, right_arm5_joint, right_arm6_joint,
                   right_arm7_joint]
    torso_stiffness: [50, 50, 50, 500, 500, 500, 500, 500, 500, 500]
    torso_damping: [20, 20, 20, 5, 5, 5, 5, 5, 5, 5]

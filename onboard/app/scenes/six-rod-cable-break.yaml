# A cable breaks before step 3: the robot must notice, recompute its policies onboard and go on.
robot: six-rod
goal: [3.0, 0.0]
steps: 8
ground: flat
faults:
  - {kind: cable_break, cable: "0-4", at_step: 3}

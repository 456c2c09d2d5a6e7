# A cable breaks before step 3 (at rest, after two steps): the robot must notice, recompute its
# policies onboard and go on. bench prints both moments: `step  3: injected before this step` and,
# when the robot notices, `step  n: fault detected`.
robot: six-rod
goal: [3.0, 0.0]
steps: 8
ground: flat
faults:
  - {kind: cable_break, cable: "0-4", at_step: 3}

# The twelve-rod cable-break scene of docs/results/robust-steps.md: cable 0-2 breaks at step 4 and
# the goal is off-axis; the robot must notice, recompute onboard and go on.
robot: twelve-rod
goal: [3.0, 1.0]
steps: 8
ground: flat
faults:
  - {kind: cable_break, cable: "0-2", at_step: 4}

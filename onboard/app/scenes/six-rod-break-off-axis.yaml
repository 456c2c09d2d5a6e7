# The looping finding (issue 13): a cable breaks at step 4 and the goal is off-axis; the onboard
# recompute then returns policies with less than 2 mm of margin (one failed step, then the robot
# rocked between two faces). The controller must not repeat a failing step.
robot: six-rod
goal: [2.0, 1.5]
steps: 10
ground: flat
faults:
  - {kind: cable_break, cable: "0-4", at_step: 4}

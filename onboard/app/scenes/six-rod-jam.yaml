# An actuator jams at step 2 and an IMU dropout hits step 4: the robot records both and keeps rolling.
robot: six-rod
goal: [3.0, 0.0]
steps: 6
ground: flat
faults:
  - {kind: jam, cable: "0-10", at_step: 2}
  - {kind: imu_dropout, at_step: 4, duration: 0.3}

# The default bench scene: the six-rod robot rolls toward a goal 3 m ahead on flat ground.
robot: six-rod
goal: [3.0, 0.0]          # m, world frame; the robot starts at the origin
steps: 10
ground: flat
imu_noise: {accel: 0.05, gyro: 0.005}   # m/s², rad/s (1 sigma)
faults: []

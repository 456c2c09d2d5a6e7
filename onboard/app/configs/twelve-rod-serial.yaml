# twelve-rod on serial: one spool board and the IMU, each on its own port. As shipped it drives
# `tensegrity emulate --config twelve-rod-serial`, whose ptys appear at the two paths below
# ({runtime}: this user's own folder, resolved when the config is loaded; see
# onboard/app/runtime_dir.py). On the robot, copy this file and name the real ports
# (e.g. /dev/ttyACM0, /dev/ttyUSB0).
robot: twelve-rod
goal: [3.0, 0.0]
steps: 10
hal:
  kind: serial
  port: "{runtime}/twelve-rod-serial/board"
  baudrate: 921600
imu: {port: "{runtime}/twelve-rod-serial/imu", baudrate: 921600}
rate_hz: 50
log: runs/

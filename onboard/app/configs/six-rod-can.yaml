# six-rod on CAN: 8 actuator boards on the bus, the IMU on its own serial port. As shipped it
# drives `tensegrity emulate --config six-rod-can` over python-can's udp_multicast (between
# processes on one machine; needs the `can-udp` extra). On the robot: interface socketcan,
# channel can0, no options, and the IMU's real port. {runtime}: this user's own folder, resolved
# when the config is loaded (onboard/app/runtime_dir.py).
robot: six-rod
goal: [3.0, 0.0]
steps: 10
hal:
  kind: can
  interface: udp_multicast
  channel: 239.74.163.1
  options: {port: 43161}
  bitrate: 1000000
imu: {port: "{runtime}/six-rod-can/imu", baudrate: 921600}
rate_hz: 50
log: runs/

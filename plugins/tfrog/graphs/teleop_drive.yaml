# Drive a T-Frog robot from the keyboard, printing its odometry: the robot half of the teach step.
# Needs a running ypspur-coordinator (see plugins/tfrog/README.md):
#   dichflow run plugins/tfrog/graphs/teleop_drive.yaml
#   dichflow run plugins/tfrog/graphs/teleop_drive.yaml --set library=$PWD/build/ypspur-standin   # stand-in (absolute: paths are relative to this file)
dichflow: 1
name: teleop_drive
description: Keyboard -> T-Frog drive; odometry printed at 5 Hz. Esc or Ctrl-D stops the robot and the graph.
variables:
  library: ""        # "" = libypspur.so.14 / libypspur.so from the linker's search path
  msq_key: 28741     # ypspur-coordinator --msq-key (decimal); 28741 = 0x7045, the coordinator's default
resources:
  robot:
    type: tfrog.robot
    params: {library: "${library}", msq_key: "${msq_key}", max_v: 0.5, max_omega: 1.0, command_timeout: 0.5}
stages:
  keys:
    type: teleop.keyboard
    params: {v: 0.3, omega: 0.3, spin_omega: 0.5, rate: 10}
  drive:
    type: tfrog.drive
    params: {robot: robot}
  odometry:
    type: tfrog.odometry
    params: {robot: robot, rate: 5}
  show:
    type: test.print
connections:
  - keys.command -> drive.command
  - odometry.odometry -> show.in

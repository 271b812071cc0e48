# Teach run on a ROS robot driven from this terminal's keyboard (teleop.keyboard, as graphs/teach.yaml) through
# cmd_topic, with ros.twist's safety (zero on every stop path and when the keyboard source stalls).
#
#   build/bin/dichflow run graphs/ros/teach_keyboard.yaml --set record=records/route1
dichflow: 1
name: ros-teach-keyboard
description: keyboard -> cmd_topic; ROS image topic + commands + odometry -> teach record
variables:
  record: ../../records/teach
  overwrite: false
  storage: raw                   # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
  image_topic: /camera/image_raw
  transport: raw
  cmd_topic: /cmd_vel
  odom_topic: /odom
  max_v: 0.5
  max_omega: 1.0
  fps: 30
  display: auto
stages:
  camera:
    type: ros.image
    params: {topic: "${image_topic}", transport: "${transport}"}
  keys:
    type: teleop.keyboard
    keep_alive: false            # the camera keeps the run; Esc ends it
    params: {mode: terminal}
  drive:
    type: ros.twist
    params: {topic: "${cmd_topic}", max_v: "${max_v}", max_omega: "${max_omega}"}
  odometry:
    type: ros.odometry
    params: {topic: "${odom_topic}"}
  recorder:
    type: record.writer
    params: {path: "${record}", overwrite: "${overwrite}", only_while_moving: true, camera: "${image_topic}", fps: "${fps}", storage: "${storage}"}
  teach_cache:
    type: dich.teach_cache
    params: {record: "${record}"}
  display:
    type: io.display
    params: {enabled: "${display}", window: teach}
connections:
  - keys.command -> drive.command
  - camera.image -> recorder.image
  - keys.command -> recorder.command
  - odometry.odometry -> recorder.odometry
  - recorder.recorded -> teach_cache.image
  - {from: camera.image, to: display.image, queue: latest, capacity: 1}

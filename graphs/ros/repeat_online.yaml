# Online repeat on a ROS robot: image topic (newest frame kept) -> DICH perception (the shared subgraph) ->
# steering -> cmd_topic, with ros.twist's safety: zero when images stop (command_timeout), on Ctrl-C, on any
# error and at the end of the route. ROS tools see it work: the difference image (rqt_image_view), the
# status, pairing, progress, shift and confidence under /dich (rostopic echo /dich/status). The run is recorded.
#
#   export ROS_MASTER_URI=http://ROBOT:11311
#   build/bin/dichflow run graphs/ros/repeat_online.yaml --set teach=records/route1 --stats
dichflow: 1
name: ros-repeat-online
description: ROS image topic -> difference images -> aROIs -> pairing -> shift -> steering -> cmd_topic
variables:
  teach: ../../records/teach       # teach record (graphs/ros/teach.yaml)
  record: ../../records/repeat     # this run, recorded
  overwrite: false
  storage: raw                   # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
  output: ../../out/ros-repeat-online
  image_topic: /camera/image_raw
  transport: raw
  cmd_topic: /cmd_vel
  cmd_stamped: false               # TwistStamped (header.stamp = the camera frame's) instead of Twist
  odom_topic: /odom
  max_v: 0.5
  max_omega: 1.0
  command_timeout: 0.5             # s without a command (images stopped, a stuck stage): zero published
  status_ns: /dich
  difference_topic: /dich/difference_image
  fps: 30
  initial: start_of_route          # or global_search (kidnapped robot)
  preset: default
  display: auto
resources:
  teach_memory:
    type: dich.teach_memory
    params: {record: "${teach}"}
include:
  - file: ../dich/perception.yaml
    as: dich
    with: {initial: "${initial}", preset: "${preset}"}
stages:
  camera:
    type: ros.image
    params: {topic: "${image_topic}", transport: "${transport}"}
  steering:
    type: steering.dich
  drive:                         # it and every stage it waits for run ahead of the rest (docs/architecture.md)
    control_path: true
    type: ros.twist
    params: {topic: "${cmd_topic}", stamped: "${cmd_stamped}", max_v: "${max_v}", max_omega: "${max_omega}", command_timeout: "${command_timeout}"}
  odometry:                        # auxiliary: the run ends when the camera ends
    type: ros.odometry
    params: {topic: "${odom_topic}"}
  recorder:
    type: record.writer
    params: {path: "${record}", overwrite: "${overwrite}", camera: "${image_topic}", fps: "${fps}", storage: "${storage}"}
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", title: ros-repeat-online}
  localization:
    type: ros.localization
    params: {ns: "${status_ns}"}
  difference_view:
    type: dich.difference_view
  difference_topic:
    type: ros.image_publisher
    params: {topic: "${difference_topic}"}
  display:
    type: io.display
    params: {enabled: "${display}", window: repeat}
connections:
  - {from: camera.image, to: dich.image, queue: latest, capacity: 1}
  - dich.estimate -> steering.estimate
  - steering.command -> drive.command
  # Side branches behind bounded queues: overloaded, they drop their oldest frames (counted in --stats) instead
  # of holding frame slots that the camera, and so the motor commands, wait for.
  - {from: camera.image, to: recorder.image, queue: latest, capacity: 8}
  - {from: steering.command, to: recorder.command, queue: latest, capacity: 8}
  - odometry.odometry -> recorder.odometry
  - {from: dich.pairing, to: report.pairing, queue: latest, capacity: 8}
  - {from: dich.shift, to: report.shift, queue: latest, capacity: 8}
  - dich.estimate -> localization.estimate
  - {from: dich.difference, to: difference_view.difference, queue: latest, capacity: 1}
  - {from: difference_view.image, to: difference_topic.image, queue: latest, capacity: 1}
  - {from: camera.image, to: display.image, queue: latest, capacity: 1}

# Teach run on a ROS robot: drive it with any ROS teleop (teleop_twist_keyboard, a joystick) publishing on
# cmd_topic; dichflow records the camera images, the commands in force and the odometry as a teach record. Frames
# are kept only while the robot moves. When the run ends (Ctrl-C, or end_after seconds without images), the
# teach difference images are left beside the record, so the repeat starts at once.
# Size: raw frames are 0.92 MB each at 640x480 colour, 27.6 MB/s at 30 fps (a 20 s drive: 553 MB); add
# --set storage=zstd to store them compressed (docs/record-format.md has its cost).
#
#   export ROS_MASTER_URI=http://ROBOT:11311        # the robot's roscore (docs/ros.md)
#   build/bin/dichflow run graphs/ros/teach.yaml --set record=records/route1
#   (the keyboard of this terminal instead of a teleop node: graphs/ros/teach_keyboard.yaml)
dichflow: 1
name: ros-teach
description: ROS image topic + commands on cmd_topic + odometry -> teach record
variables:
  record: ../../records/teach      # output teach record (refused if it exists, unless overwrite=true)
  overwrite: false
  storage: raw                   # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
  image_topic: /camera/image_raw
  transport: raw                   # or compressed (image_topic/compressed)
  cmd_topic: /cmd_vel              # where the teleop publishes (recorded, not driven from here)
  odom_topic: /odom
  fps: 30                          # the camera's nominal rate, stored in record.yaml
  end_after: 0                     # s without images that end the run (e.g. after `rosbag play`); 0 = Ctrl-C ends it
  display: auto
stages:
  camera:
    type: ros.image
    params: {topic: "${image_topic}", transport: "${transport}", end_after: "${end_after}"}
  commands:
    type: ros.command
    params: {topic: "${cmd_topic}"}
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
  - camera.image -> recorder.image
  - commands.command -> recorder.command
  - odometry.odometry -> recorder.odometry
  - recorder.recorded -> teach_cache.image
  - {from: camera.image, to: display.image, queue: latest, capacity: 1}
